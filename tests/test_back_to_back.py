"""Back-to-back trials: the carried trial map against LAPACK and against the simulation (clean table).

The simulation runs a run's trials one after another, each starting where the last ended. The
map of `design.carried` (the loop's state carried across the trial boundary) predicts that:

- its spectral radius and its transient growth against dense LAPACK computations on the same
  map (eigvals; the 2-norm of explicit matrix powers), to 1e-6 relative (ARPACK tol 1e-8);
- the DFT-basis form of Eq. 18's map and the time-domain form agree (the same map, two ways);
- iterated from the simulation's own initial condition (trial 0 without learning from rest: the
  baseline M1's first trial and its periodic last one), the per-trial contraction
  e_RMS(k+1)/e_RMS(k) of M3 on track1-none in the clean configuration (no noise, median window 1,
  no mismatch, the design model: `report.convergence.clean_config`, ``force_map=False``) matches
  the simulated one within 2 % of the rate (the target; the clean simulated loop is the analysed
  one, so what remains is rounding), for Eq. 18 and the norm-optimal law, on the default and the
  tuned design;
- the slower rate after the first trials: for the tuned law the first three trials contract at
  about 0.25 and the later ones at the spectral radius (≈ 0.54), which the from-rest lifted σ̄
  (≈ 0.50) understates; the simulated geometric-mean rate over trials 4–16 is within 2 % of
  ρ(A_c) (the dominant pair's modulus, the other modes decayed by then).
"""

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design import lifted_norm, synthesize_learning
from mlrt_design.design.carried import carried_loop, carried_map, carried_trial_errors, eq18_carried_map
from mlrt_design.design.family import NOMINAL, plant_family
from mlrt_design.design.laws import carried_figures, get_law, predicted_trial_errors
from mlrt_design.design.lifted_laws import lifted_loop
from mlrt_design.report.convergence import clean_config
from mlrt_design.sim import simulate

TRIALS = 16


@pytest.fixture(scope="module")
def tuned_ilc():
    ilc = synthesize_learning(Config()).config.ilc
    return {"k_p": ilc.k_p, "k_d": ilc.k_d, "lead": ilc.lead, "q_cutoff_hz": ilc.q_cutoff_hz}


def _cfg(law: str, ilc: dict | None = None) -> Config:
    return clean_config(Config()).replace(ilc={**(ilc or {}), "law": law}, simulation={"n_trials": TRIALS})


def _rms(x):
    return np.sqrt(np.mean(np.asarray(x) ** 2, axis=-1))


def _member(cfg, observer=False):
    return next(
        m
        for m in plant_family(cfg, "z")
        if m.theta_scale == 1.0 and m.extra_delay == 0 and m.observer == observer
    )


@pytest.mark.parametrize("law", ["pd", "norm-optimal"])
@pytest.mark.parametrize("observer", [False, True])
def test_spectral_radius_and_growth_against_dense_lapack(law, observer):
    cfg = _cfg(law)
    n = 400
    member = _member(cfg, observer)
    entry = get_law(law)
    cmap = entry.carried_trial_map(cfg, "z", n, member)
    loop = carried_loop(cfg, "z", n, observer=observer)
    time_domain = carried_map(
        loop, entry.trial_map(cfg, "z", n, member), entry.axis_update(cfg, "z", n, observer=observer)
    )
    dense = time_domain.operator.matmat(np.eye(n + loop.r))
    rho = np.max(np.abs(np.linalg.eigvals(dense)))
    assert cmap.spectral_radius == pytest.approx(rho, rel=1e-6)
    growth, at, exact = cmap.transient
    assert exact
    norms, power = [], np.eye(dense.shape[0])
    while not norms or norms[-1] >= 1.0:  # up to the first ‖A^j‖ < 1: the maximum over all k
        power = power @ dense
        norms.append(np.linalg.norm(power, 2))
    assert growth == pytest.approx(max(norms), rel=1e-6)
    assert at == 1 + int(np.argmax(norms))
    if law == "pd":  # the DFT-basis form is the same map
        assert eq18_carried_map(cfg, loop).spectral_radius == pytest.approx(rho, rel=1e-6)


def test_iterated_map_is_the_whole_run_convolution():
    """Without a start transient, iterating the carried map is the whole-run lifted convolution
    (`design.laws.predicted_trial_errors`), to rounding."""
    cfg = _cfg("pd")
    n = 400
    e0 = 1e-4 * np.sin(2 * np.pi * np.arange(n) / n) + 3e-5 * np.cos(6 * np.pi * np.arange(n) / n)
    loop = carried_loop(cfg, "z", n)
    a = carried_trial_errors(
        loop, lifted_loop(cfg, "z", n), get_law("pd").axis_update(cfg, "z", n), e0, e0, 8
    )
    b = predicted_trial_errors(cfg, "z", e0, 8)
    np.testing.assert_allclose(a, b, rtol=0, atol=1e-12 * np.max(np.abs(e0)))


def _simulated_and_predicted(cfg, law):
    base = simulate(cfg, "M1", "track1-none", force_map=False)
    run = simulate(cfg, "M3", "track1-none", force_map=False)
    n = run.samples_per_trial
    pred = carried_trial_errors(
        carried_loop(cfg, "z", n),
        lifted_loop(cfg, "z", n),
        get_law(law).axis_update(cfg, "z", n),
        base.error[-n:],
        base.error[:n],
        len(run.trial_e_rms) - 1,
    )
    sim = np.array(run.trial_e_rms)
    return sim[1:] / sim[:-1], _rms(pred)[1:] / _rms(pred)[:-1], n


@pytest.mark.parametrize(("law", "design"), [("pd", "default"), ("norm-optimal", "default"), ("pd", "tuned")])
def test_simulated_contraction_is_the_carried_prediction(law, design, request):
    ilc = request.getfixturevalue("tuned_ilc") if design == "tuned" else None
    cfg = _cfg(law, ilc)
    simulated, predicted, n = _simulated_and_predicted(cfg, law)
    assert simulated.size == TRIALS - 1
    np.testing.assert_allclose(simulated, predicted, rtol=0.02)
    rho = next(c.spectral_radius for c in carried_figures(cfg, "z") if c.loop == "PID" and c.samples == n)
    assert rho < 1.0
    if design == "tuned":
        # first trials fast, then the carried map's spectral radius; the from-rest σ̄ is below it
        assert np.all(simulated[:3] < 0.3)
        later = float(np.exp(np.mean(np.log(simulated[3:]))))
        assert later == pytest.approx(rho, rel=0.02)
        assert lifted_norm(cfg, "z", n) < 0.95 * rho
    if law == "pd" and design == "default":
        # the slow low-frequency learning (1 − k_p): every later trial contracts at ρ
        np.testing.assert_allclose(simulated[3:], rho, rtol=0.02)


def test_nominal_member_name_is_the_nominal_loop():
    assert _member(Config()).name == NOMINAL


def test_transient_growth_is_gated_on_its_limit():
    """The gate holds the worst transient growth of the back-to-back maps below
    checks.ilc_transient_growth_max: the same figure the carried maps report, failing when the
    limit is set below it."""
    from mlrt_design.design import run_checks

    figures = carried_figures(Config(), "z")
    worst = max(f.transient_growth for f in figures)
    assert all(f.exact for f in figures) and 1.0 <= worst < 2.0
    check = next(c for c in run_checks(Config()).checks if c.name == "z.ilc.carried.transient_growth")
    assert check.passed and check.value == pytest.approx(worst, rel=1e-12) and check.limit == 2.0
    strict = Config().replace(checks={"ilc_transient_growth_max": 1.0 + 0.5 * (worst - 1.0)})
    failed = next(c for c in run_checks(strict).checks if c.name == "z.ilc.carried.transient_growth")
    assert not failed.passed

"""Robust plant family, PD/phase-lead learning-law synthesis and the check gate of the ILC law."""

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.config.experiments import LEARNING_BAND_HZ
from mlrt_design.design import g_ilc_response, ilc_update, learning_factor, q_response, run_checks
from mlrt_design.design.convergence import ilc_error_ratio
from mlrt_design.design.family import NOMINAL, plant_family
from mlrt_design.design.ilc_synthesis import synthesize_learning
from mlrt_design.design.pd_law import METRIC_KEYS, learning_band_hz, pd_metrics, significant_band_hz
from mlrt_design.errors import MlrtInputError
from mlrt_design.sim import simulate


def test_family_spans_theta_delay_and_observer(default_config):
    fam = plant_family(default_config, "z")
    assert len(fam) == 12
    assert fam[0].name == NOMINAL and fam[0].theta_scale == 1.0 and not fam[0].observer
    r = default_config.ilc.plant_range
    combos = {(m.theta_scale, m.extra_delay, m.observer) for m in fam}
    assert combos == {(s, d, o) for s in (1 - r, 1.0, 1 + r) for d in (0, 1) for o in (False, True)}
    base = default_config.actuation.computation_delay_samples
    for m in fam:
        assert m.config.actuation.computation_delay_samples == base + m.extra_delay
    assert len({m.name for m in fam}) == 12


def test_family_member_response_is_its_loop(default_config):
    """A member with one more sample of delay has the phase of N_r lag by more (the extra
    sample costs ωT rad of loop phase, so the closed loop lags more near crossover)."""
    fam = plant_family(default_config, "x")
    f = np.array([20.0])
    nominal = fam[0].reference_response("x", f)
    delayed = next(m for m in fam if m.extra_delay == 1 and m.theta_scale == 1.0 and not m.observer)
    assert np.angle(delayed.reference_response("x", f))[0] < np.angle(nominal)[0]


def test_family_rejects_unknown_axis(default_config):
    with pytest.raises(MlrtInputError, match="`axis` must be"):
        plant_family(default_config, "w")


def test_family_follows_plant_range():
    fam = plant_family(Config().replace(ilc={"plant_range": 0.1}), "z")
    assert sorted({m.theta_scale for m in fam}) == pytest.approx([0.9, 1.0, 1.1])


# -- the lead in the learning operator -----------------------------------------------------------


def test_lead_is_a_circular_advance_of_the_stored_error(default_config):
    """With k_d = 0, L = k_p·z^ℓ: ilc_update(0, e) equals the lead-free update of e advanced by ℓ
    samples (the stored trial is one period: np.roll). Exact up to FFT rounding."""
    e = np.random.default_rng(1).standard_normal(400)
    with_lead = default_config.replace(ilc={"lead": 3})
    shifted = ilc_update(np.zeros(400), e, with_lead)
    reference = ilc_update(np.zeros(400), np.roll(e, -3), default_config)
    assert np.allclose(shifted, reference, atol=1e-12)


def test_lead_response_is_a_phase_advance(default_config):
    """g_ilc_response gains the factor e^{jωℓT} and keeps its magnitude; at the trial bins it is
    the gain the update applies (a cosine at bin 7 comes out scaled and advanced by it)."""
    f = np.array([0.5, 20.0, 100.0])
    cfg = default_config.replace(ilc={"lead": 4})
    ts = default_config.actuation.sample_time
    g0, g4 = g_ilc_response(default_config, f), g_ilc_response(cfg, f)
    assert np.allclose(g4, g0 * np.exp(2j * np.pi * f * 4 * ts), rtol=1e-12)
    n, k = 400, 7
    x = np.cos(2 * np.pi * k * np.arange(n) / n)
    out = ilc_update(np.zeros(n), x, cfg)
    qg = q_response(cfg, [k / (n * ts)])[0] * g_ilc_response(cfg, [k / (n * ts)])[0]
    assert np.allclose(out, np.real(qg * np.exp(2j * np.pi * k * np.arange(n) / n)), atol=1e-12)


def test_ilc_law_keys_are_validated():
    with pytest.raises(MlrtInputError, match="`ilc.law` must be one of"):
        Config().replace(ilc={"law": "fast"})
    with pytest.raises(MlrtInputError, match="`ilc.lead` must be an integer >= 0"):
        Config().replace(ilc={"lead": -1})
    with pytest.raises(MlrtInputError, match="`ilc.synthesis_margin` must be in"):
        Config().replace(ilc={"synthesis_margin": 1.0})
    with pytest.raises(MlrtInputError, match="`ilc.band_hz` must be below the Nyquist"):
        Config().replace(ilc={"band_hz": 600.0})
    assert Config().ilc.law == "pd" and Config().ilc.lead == 0  # the publication's Eq. 18


# -- the learning band -----------------------------------------------------------------------------


def test_learning_band_is_the_experiments_significant_harmonics(default_config):
    """LEARNING_BAND_HZ re-derived from the simulation's own references and complex disturbances,
    evaluated along the reference over one trial (module docstring of config.experiments)."""
    from mlrt_design.sim import scenarios as sc

    fs = default_config.actuation.sample_rate
    signals, periods = {}, {}
    for name in ("track1-complex", "track2-complex", "circle"):
        s = sc.get_scenario(name)
        t = np.arange(round(s.period * fs)) / fs
        pose = sc.reference(s, t, default_config)
        if name == "track1-complex":
            x = [float(sc._complex_force(z, tt)) for z, tt in zip(pose[2], t, strict=True)]
        elif name == "track2-complex":
            x = [float(sc._complex_torque(g, tt)) for g, tt in zip(pose[5], t, strict=True)]
        else:
            x = pose[0]
        signals[name], periods[name] = np.asarray(x), s.period
        signals[name + " reference"] = (
            pose[2] if s.track == "track1" else pose[5] if s.track == "track2" else pose[1]
        )
        periods[name + " reference"] = s.period
    assert significant_band_hz(signals, periods) == pytest.approx(LEARNING_BAND_HZ, abs=1e-9)
    # a tenfold larger fraction (−40 dB) would cut the band to 3.5 Hz: the choice matters
    assert significant_band_hz(signals, periods, fraction=1e-2) < LEARNING_BAND_HZ
    assert learning_band_hz(default_config) == LEARNING_BAND_HZ
    assert learning_band_hz(default_config.replace(ilc={"band_hz": 2.0})) == 2.0


# -- the synthesis ------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def progress_calls():
    return []


@pytest.fixture(scope="module")
def synthesis(progress_calls):
    return synthesize_learning(Config(), progress=lambda *a: progress_calls.append(a))


def test_synthesis_result_shows_itself(synthesis, progress_calls):
    """JSON-safe to_dict, an HTML view with the parameters, a progress bar that ends at total."""
    import json

    data = json.loads(json.dumps(synthesis.to_dict()))
    assert data["parameters"]["lead"] == synthesis.config.ilc.lead
    assert "k_p" in synthesis._repr_html_() and "binding" in synthesis._repr_html_().lower()
    done, total, _ = progress_calls[-1]
    assert done == total and len(progress_calls) > 3


def test_synthesis_rejects_a_bad_band():
    with pytest.raises(MlrtInputError, match="`band_hz` must be > 0"):
        synthesize_learning(Config(), band_hz=-1.0)
    with pytest.raises(MlrtInputError, match="`band_hz` must be below the Nyquist"):
        synthesize_learning(Config(), band_hz=500.0)


def test_synthesis_meets_the_targets(synthesis):
    """The tuned PD law: learning factor ≤ 0.2 in the default band (issue target), sampled
    ∞-norm and lifted σ̄ over the whole family ≤ 1 − synthesis_margin = 0.9, noise gain and
    converged error within their bounds. The figures are `pd_metrics` on the check's own grid
    (3000 points, refined peak), not the optimiser's coarser one."""
    ilc = Config().ilc
    after = synthesis.after_metrics
    assert synthesis.feasible
    assert after.learning_factor_band_family <= 0.2
    assert after.sampled_norm_family <= 1.0 - ilc.synthesis_margin
    assert after.lifted_norm_family <= 1.0 - ilc.synthesis_margin
    assert after.noise_gain <= ilc.noise_gain_max
    assert after.converged_error_band <= ilc.converged_error_max * (1 + 1e-6)
    assert after.trials_to_10x <= 3
    assert set(synthesis.before) == set(synthesis.after) == set(METRIC_KEYS)
    assert synthesis.binding and synthesis.method.startswith("scipy.optimize.differential_evolution")
    assert synthesis.config.ilc.law == "pd"


def test_synthesis_before_is_the_publication_law(synthesis):
    """Before: the publication's G_ILC = 0.05 + 0.001 s, learning factor 1 − k_ip = 0.95 at low
    frequency (±1e-4: N_r(0) = 1, |Q|² = 1 there), 45 trials to a tenfold reduction
    (ln 0.1 / ln 0.95 = 44.9)."""
    assert synthesis.before["learning_factor_band"] == pytest.approx(0.95, abs=1e-4)
    assert synthesis.before["trials_to_10x"] == 45


def test_tuned_law_passes_the_check_gate(synthesis):
    """`check` on the tuned configuration: every check passes, among them the family's sampled ∞-norm."""
    report = run_checks(synthesis.config)
    assert report.ok, [c.name for c in report.failed]
    fam = {c.name: c for c in report.checks}["z.ilc.family.sampled_norm"]
    assert fam.value == pytest.approx(synthesis.after["sampled_norm_family"], rel=1e-9)


def test_synthesis_is_not_beaten_by_a_grid_search(synthesis):
    """An independent exhaustive grid over (k_ip, k_id, Q cut-off, lead 0–3) on the same problem
    finds no feasible law learning faster than the synthesis (slack 1e-3 for the grid's coarseness
    against the optimiser's continuous optimum)."""
    from mlrt_design.design import ilc_synthesis as s
    from mlrt_design.design.pd_law import family_responses

    cfg = Config()
    grid = family_responses(cfg, LEARNING_BAND_HZ)
    ilc = cfg.ilc
    kp, kd, fq = np.meshgrid(
        np.linspace(0.3, 1.2, 19), np.linspace(-3e-3, 3e-3, 7), np.log10(np.geomspace(8, 60, 9))
    )
    x = np.vstack([kp.ravel(), kd.ravel(), fq.ravel()])
    best = np.inf
    for lead in range(4):
        band, norm, noise, rho = s._evaluate(grid, x, lead)
        ok = (
            (norm <= 1 - ilc.synthesis_margin)
            & (noise <= ilc.noise_gain_max)
            & (rho <= ilc.converged_error_max)
        )
        if ok.any():
            best = min(best, float(band[ok].min()))
    assert np.isfinite(best)
    assert synthesis.after_metrics.learning_factor_band_family <= best + 1e-3


def test_synthesis_reports_an_infeasible_problem():
    """Bounds no law can meet: at 0 Hz (N_r = Q = 1) λ = 1 − k_ip and the noise gain is
    √(2/(2 − k_ip)), so the sampled bound 0.9 needs k_ip ≥ 0.1 and then a noise gain ≥
    √(2/1.9) = 1.026 > 1.02. Infeasible; the input configuration returned; one of the two
    conflicting bounds named."""
    cfg = Config().replace(ilc={"noise_gain_max": 1.02})
    result = synthesize_learning(cfg)
    assert not result.feasible
    assert result.config is cfg
    assert "noise gain" in result.binding or "sampled ∞-norm" in result.binding


# -- evidence in simulation ------------------------------------------------------------------------

IDEAL = {
    "noise": {"position": 0.0, "angle": 0.0, "median_window": 1},
    "mismatch": {"remanence": 0.0, "polarization_angle": 0.0, "turns": 0.0, "mass": 0.0, "inertia": 0.0},
}


def _bin(result, k: int) -> np.ndarray:
    """DFT bin k of each trial's tracking error (complex, one per trial)."""
    e = np.asarray(result.error).reshape(-1, result.samples_per_trial)
    return np.fft.rfft(e, axis=1)[:, k]


def test_tuned_law_contracts_as_predicted_in_the_clean_configuration(synthesis):
    """M3 with the tuned law, clean configuration (design-model plant, no noise, no median lag,
    no mismatch): the 0.5 Hz component of each trial's error against the design's prediction
    e_k/e_0 = ρ∞ + λᵏ(1 − ρ∞) (`ilc_error_ratio`), e_0 from M1's last trial.

    Tolerance: the prediction is the periodic steady state; trial 0 starts from rest and the
    ILC input changes at each trial boundary, and both transients are learned like an error.
    The start transient δ0 = |e_0,M3/e_0 − 1| (3.4 %) is the largest of them, so every later
    trial is asserted within δ0 of the prediction; trial 1, λ = 0.19, is then told apart from
    a law of λ ≥ 0.23 or ≤ 0.16, and the publication's law (λ = 0.95) is far outside.
    """
    law = {k: getattr(synthesis.config.ilc, k) for k in ("k_p", "k_d", "lead", "q_cutoff_hz")}
    cfg = Config().replace(simulation=IDEAL, ilc=law)
    m1 = simulate(cfg, "M1", "track1-none", force_map=False)
    m3 = simulate(cfg, "M3", "track1-none", force_map=False)
    ratio = _bin(m3, 1) / _bin(m1, 1)[-1]
    predicted = np.array([ilc_error_ratio(cfg, "z", [0.5], k)[0] for k in range(ratio.size)])
    delta0 = abs(ratio[0] - 1.0)
    assert delta0 < 0.05
    assert np.all(np.abs(ratio[1:] - predicted[1:]) <= delta0)
    assert abs(learning_factor(cfg, "z", [0.5])[0]) < 0.2
    assert abs(ratio[4]) < 0.01  # four trials take the error below 1 % (publication's law: 81 %)


def test_a_law_the_synthesis_rejects_diverges_in_simulation():
    """A PD law convergent on the nominal loop (sampled ∞-norm 0.79 in the clean configuration)
    but not on the family member with one more sample of delay (1.24 at 119 Hz): `check` fails
    it on the family norm only, and on the delayed plant M3's error grows trial after trial at
    the rate the member's learning factor predicts, while on the nominal plant it converges.

    Growth rate: the largest |λ| over the trial's DFT bins, which the error's fastest-growing
    component approaches from below as it comes to dominate (asserted within 5 % of it after 25
    trials: the next bins grow nearly as fast and still contribute)."""
    law = {"k_p": 0.5, "k_d": 0.005, "q_cutoff_hz": 200.0}
    cfg = Config().replace(simulation={**IDEAL, "n_trials": 25}, ilc=law)
    metrics = pd_metrics(cfg, lifted=False)
    delayed_name = next(
        m.name for m in plant_family(cfg, "z") if m.extra_delay and m.theta_scale == 1 and not m.observer
    )
    assert metrics.members[NOMINAL] < 0.8 and metrics.members[delayed_name] > 1.2
    checks = {c.name: c for c in run_checks(cfg).checks}
    assert checks["z.ilc.sampled.convergence_norm"].passed
    assert not checks["z.ilc.family.sampled_norm"].passed

    nominal = simulate(cfg, "M3", "track1-none", force_map=False)
    delayed_cfg = cfg.replace(actuation={"computation_delay_samples": 1})
    delayed = simulate(delayed_cfg, "M3", "track1-none", force_map=False, raise_on_divergence=False)
    e_nom, e_del = np.array(nominal.trial_e_rms), np.array(delayed.trial_e_rms)
    assert e_nom[-1] < 1e-2 * e_nom[0]
    assert e_del[-1] > 3.0 * e_del.min()
    n = delayed.samples_per_trial
    f_bins = np.fft.rfftfreq(n, d=cfg.actuation.sample_time)
    lam_max = float(np.max(learning_factor(delayed_cfg, "z", f_bins)))
    growth = e_del[-1] / e_del[-2]
    assert 0.95 * lam_max <= growth <= lam_max * 1.001


def test_gate_uses_the_lifted_check_for_lifted_laws(monkeypatch):
    """law = "norm-optimal": the ILC checks are the lifted law's σ̄ over the family
    (`lifted_law_norms`, here a stub holding one failing member) and no Eq. 18 check."""
    from mlrt_design.design import lifted_laws
    from mlrt_design.design.lifted_laws import LiftedLawNorms

    def stub(config, axis):
        return LiftedLawNorms(axis, config.ilc.law, {("nominal", 400): 0.5, ("θ×1.30, PID", 2000): 1.2}, 1.0)

    monkeypatch.setattr(lifted_laws, "lifted_law_norms", stub)
    report = run_checks(Config().replace(ilc={"law": "norm-optimal"}))
    names = {c.name: c for c in report.checks if c.name.startswith("z.ilc") and ".carried" not in c.name}
    assert set(names) == {
        "z.ilc.lifted_law.family",
        "z.ilc.lifted_law.family.N400",
        "z.ilc.lifted_law.family.N2000",
    }
    assert names["z.ilc.lifted_law.family"].value == 1.2 and not names["z.ilc.lifted_law.family"].passed
    assert names["z.ilc.lifted_law.family.N400"].passed
    assert not report.ok


def test_noise_gain_is_the_stationary_error_amplification(synthesis):
    """`noise_gain` against a trial-domain Monte Carlo with the operator the simulation applies:
    e_k = n_k − N_r·u_k (n_k white, independent between trials; N_r the nominal sampled loop as a
    circular convolution, its periodic steady state), u_{k+1} = ilc_update(u_k, e_k). The
    per-bin stationary variance of e over 3000 trials (the first 50 dropped) against
    noise_gain² at the bin: relative standard error of each estimate 1/√2950 ≈ 1.8 %, asserted
    within 10 % per bin and 2 % on the mean over bins."""
    from mlrt_design.design.pd_law import FamilyResponses, noise_gain, pd_factors

    cfg = synthesis.config
    n, ts = 400, cfg.actuation.sample_time
    f = np.fft.rfftfreq(n, d=ts)
    nr = plant_family(cfg, "z")[0].reference_response("z", f)
    ilc = cfg.ilc
    grid = FamilyResponses(
        ("nominal",), f, nr[None], f.size, ts, ilc.q_damping, ilc.filtering == "zero-phase"
    )
    lam, qlnr, _ = pd_factors(grid, np.array([[ilc.k_p], [ilc.k_d], [np.log10(ilc.q_cutoff_hz)]]), ilc.lead)
    predicted = noise_gain(lam, qlnr)[0, 0] ** 2
    rng = np.random.default_rng(7)
    u = np.zeros(n)
    power = np.zeros(f.size)
    trials, skip = 3000, 50
    for k in range(trials):
        noise = rng.standard_normal(n)
        e = noise - np.fft.irfft(nr * np.fft.rfft(u), n)
        if k >= skip:
            power += np.abs(np.fft.rfft(e)) ** 2 / n
        u = ilc_update(u, e, cfg)
    measured = power / (trials - skip)
    inner = slice(1, -1)  # DC and Nyquist bins are real: a χ² of one degree, twice the spread
    assert np.allclose(measured[inner], predicted[inner], rtol=0.10)
    assert np.mean(measured[inner]) == pytest.approx(np.mean(predicted[inner]), rel=0.02)
    assert predicted.max() > 1.5  # the learning does amplify noise here: the test can see it


def test_pd_metrics_agree_with_the_check(default_config):
    """pd_metrics and the check's analysis use one ∞-norm: the nominal and the observer members
    are exactly the analysis' sampled and sampled-with-DOB norms, the θ members its family
    norms, and the publication's learning factor in the band is 1 − k_ip at 0 Hz."""
    from mlrt_design.design.analysis import analyse_ilc

    m = pd_metrics(default_config, lifted=False)
    a = analyse_ilc(default_config, "z")
    assert m.members[NOMINAL] == a.sampled.norm
    assert m.members["θ×1.00, DOB"] == a.sampled_with_dob.norm
    assert (m.members["θ×0.70, PID"], m.members["θ×1.30, PID"]) == a.family_sampled
    assert m.members == a.family_members
    assert np.isnan(m.lifted_norm_family)
    assert m.learning_factor_band == pytest.approx(1 - default_config.ilc.k_p, abs=1e-4)

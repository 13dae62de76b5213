"""A learning law defined here only, registered with one call, runs through check, simulate and report.

The test law is the plain P-type law u_{k+1} = Q·(u_k + γ·e_k) (Eq. 18 with k_id = 0, no lead,
and its own gain γ), a `design.laws.LiftedLaw` with a matrix-free trial map and its adjoint. No
module of the package is edited for it: the gate (`design.run_checks`), the simulation
(`sim.simulate` with M3) and the report's convergence comparison
(`report.convergence.convergence_comparisons`) find it through the registry.

Reference values: the family σ̄ against a dense SVD of Q·(I − γ·N_m) built here from the lifted
loop matrix (LAPACK; ARPACK's tolerance 1e-6 in `lifted_law_norms`, asserted to 1e-5); the
simulated per-trial e_RMS against the back-to-back lifted prediction to 1e-7 relative, the
tolerance of tests/test_sim_learning_laws.py for the built-in laws (rounding only: the clean
simulated loop is the analysed one).
"""

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from mlrt_design.config import Config
from mlrt_design.design import lifted_loop_matrix, run_checks
from mlrt_design.design.family import NOMINAL, plant_family
from mlrt_design.design.ilc import eq18_bins
from mlrt_design.design.laws import LiftedLaw, get_law, register_law, registered_laws, unregister_law
from mlrt_design.design.lifted_laws import lifted_loop
from mlrt_design.errors import ConfigError
from mlrt_design.report.convergence import clean_config, convergence_comparisons
from mlrt_design.sim import simulate
from mlrt_design.sim.results import PaperResult

GAIN = 0.5  # γ: |1 − γ·N_r| ≤ 0.5 where the loop tracks (N_r ≈ 1)


class PTypeLaw(LiftedLaw):
    """u_{k+1} = Q·(u_k + γ·e_k), Q config.ilc's filter on the periodic trial (as Eq. 18)."""

    name = "p-type-test"
    summary = "P-type, u_(k+1) = Q·(u_k + γ·e_k)"

    def axis_update(self, config, axis, n, *, observer=False):
        q = eq18_bins(config, n)[0]

        def update(u, e):
            return np.fft.irfft(q * np.fft.rfft(np.asarray(u) + GAIN * np.asarray(e)), n)

        return update

    def trial_map(self, config, axis, n, member):
        q = eq18_bins(config, n)[0]
        plant = lifted_loop(member.config, axis, n, observer=member.observer, theta_scale=member.theta_scale)

        def filt(x, adjoint=False):
            return np.fft.irfft((np.conj(q) if adjoint else q) * np.fft.rfft(x), n)

        def matvec(x):
            x = np.ravel(x)
            return filt(x - GAIN * plant.apply(x))

        def rmatvec(y):
            qy = filt(np.ravel(y), adjoint=True)
            return qy - GAIN * plant.apply_t(qy)

        return spla.LinearOperator((n, n), matvec=matvec, rmatvec=rmatvec, dtype=float)


@pytest.fixture(scope="module")
def law():
    entry = register_law(PTypeLaw())
    yield entry
    unregister_law(entry.name)


@pytest.fixture(scope="module")
def cfg(law):
    return clean_config(Config()).replace(ilc={"law": law.name})


def test_config_accepts_registered_names_and_lists_them(law):
    assert law.name in registered_laws()
    assert get_law(law.name) is law
    with pytest.raises(ConfigError) as err:
        Config().replace(ilc={"law": "no-such-law"})
    for name in ("pd", "norm-optimal", "constrained", law.name):
        assert repr(name) in str(err.value)


def test_unregistered_name_is_refused_again():
    entry = register_law(type("Tmp", (PTypeLaw,), {"name": "tmp-test-law"})())
    Config().replace(ilc={"law": entry.name})
    unregister_law(entry.name)
    with pytest.raises(ConfigError, match="ilc.law"):
        Config().replace(ilc={"law": entry.name})


def test_check_gates_the_new_law_by_its_lifted_family_norm(cfg, law):
    report = run_checks(cfg)
    z = {c.name: c for c in report.checks if c.name.startswith("z.ilc")}
    assert {
        "z.ilc.lifted_law.family",
        "z.ilc.lifted_law.family.N400",
        "z.ilc.lifted_law.family.N2000",
    } <= set(z)
    assert not any(name.startswith("z.ilc.family.sampled_norm") for name in z)  # not Eq. 18's gate
    norms = report.axes["z"].ilc.lifted_law.norms
    # independent: dense SVD of Q·(I − γ·N_m) on the nominal member, 400-sample trials
    member = next(m for m in plant_family(cfg, "z") if m.name == NOMINAL)
    n_r = lifted_loop_matrix(member.config, "z", 400)
    q = eq18_bins(cfg, 400)[0]
    m = np.fft.irfft(q[:, None] * np.fft.rfft(np.eye(400) - GAIN * n_r, axis=0), 400, axis=0)
    assert norms[(NOMINAL, 400)] == pytest.approx(np.linalg.svd(m, compute_uv=False)[0], rel=1e-5)
    assert z["z.ilc.lifted_law.family"].value == pytest.approx(max(norms.values()))
    assert z["z.ilc.lifted_law.family"].passed == (max(norms.values()) < cfg.checks.ilc_norm_max)


def test_simulate_runs_the_new_law_and_the_report_predicts_it(cfg, law):
    base = simulate(cfg, "M1", "track1-none", force_map=False)
    run = simulate(cfg, "M3", "track1-none", force_map=False)
    e = np.array(run.trial_e_rms)
    assert e[-1] < 0.5 * e[0]  # it learns
    paper = PaperResult((base, run))
    (comparison,) = convergence_comparisons(cfg, paper, clean=False)
    assert comparison.controller == "M3" and comparison.scenario == "track1-none"
    np.testing.assert_allclose(comparison.simulated, e)
    # the clean table is the analysed loop: the back-to-back prediction is exact up to rounding
    np.testing.assert_allclose(comparison.predicted, e, rtol=1e-7)

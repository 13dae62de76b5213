"""ILC convergence (Eq. 18–25) against computations built another way: python-control loops,
scipy filters on a periodic tiling, a dense lifted matrix and its full SVD."""

import control as ct
import numpy as np
import pytest
import scipy.linalg as sla
import scipy.signal as ss
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from mlrt_design.config import Config
from mlrt_design.config.experiments import TRIAL_PERIODS
from mlrt_design.design import (
    analyse_ilc,
    axis_pid,
    discrete_pid,
    ilc_error_ratio,
    lifted_ilc_matrix,
    lifted_loop_matrix,
    lifted_norm,
    measurement_lag,
    q_filter_discrete,
    sampled_plant,
    trial_samples,
)
from mlrt_design.design.ilc import ilc_update, trial_lengths
from mlrt_design.dynamics import axis_plant
from mlrt_design.errors import MlrtInputError
from mlrt_design.sim.learning import Eq18Learning
from mlrt_design.sim.scenarios import SCENARIOS


def _nr_sampled(cfg: Config, theta_scale: float = 1.0) -> ct.TransferFunction:
    """N_r = CG/(1 + CG) of the sampled PID loop, built with python-control (not design.loops):
    the ZOH plant measured through the median filter's lag, as the simulation measures it."""
    ts = cfg.actuation.sample_time
    plant = axis_plant(cfg, "z") * (1.0 / theta_scale)
    loop = ct.series(
        discrete_pid(axis_pid(cfg, "z"), ts, cfg.pid.discretization),
        sampled_plant(plant, ts, cfg.actuation.computation_delay_samples, measurement_lag(cfg)),
    )
    return ct.feedback(loop, 1)


def _factor_sampled(cfg: Config, f: np.ndarray, theta_scale: float = 1.0) -> np.ndarray:
    """|Q(1 − N_r G_ILC)| on f [Hz] from closed forms: Q_d by python-control, G_ILC by its difference."""
    ts = cfg.actuation.sample_time
    z = np.exp(2j * np.pi * f * ts)
    qd = q_filter_discrete(cfg)
    q = np.polyval(qd.num[0][0], z) / np.polyval(qd.den[0][0], z)
    nr_tf = ct.tf(_nr_sampled(cfg, theta_scale))
    nr = np.polyval(nr_tf.num[0][0], z) / np.polyval(nr_tf.den[0][0], z)
    ilc = cfg.ilc
    if ilc.filtering == "zero-phase":
        q = np.abs(q) ** 2
        g = ilc.k_p + ilc.k_d * (z - 1 / z) / (2 * ts)  # central difference
    else:
        g = ilc.k_p + ilc.k_d * (1 - 1 / z) / ts  # backward difference
    return np.abs(q * (1 - nr * g))


@pytest.fixture(scope="module")
def ilc_z():
    return analyse_ilc(Config(), "z")


def test_sampled_norm_matches_dense_sweep(ilc_z):
    cfg = Config()
    f = np.geomspace(1e-3, 499.999, 200_000)
    lam = _factor_sampled(cfg, f)
    i = int(np.argmax(lam))
    # 200 000 points over 5.7 decades: the maximum is flat (curvature ~1e-5 per %), so 1e-7 relative
    assert ilc_z.sampled.norm == pytest.approx(lam[i], rel=1e-7)
    assert ilc_z.sampled.peak_hz == pytest.approx(f[i], rel=0.05)
    # the low-frequency limit is 1 − k_p (Q → 1, N_r → 1): slow but monotone learning
    assert lam[0] == pytest.approx(1 - cfg.ilc.k_p, abs=1e-6)
    assert ilc_z.sampled.norm < 1.0


def test_plant_family_norms(ilc_z):
    cfg = Config()
    f = np.geomspace(1e-3, 499.999, 50_000)
    for scale, norm in zip(ilc_z.family_scales, ilc_z.family_sampled, strict=True):
        assert norm == pytest.approx(np.max(_factor_sampled(cfg, f, scale)), rel=1e-6)
    assert ilc_z.family_scales == pytest.approx((0.7, 1.3))


def _circulant_from_tiling(filt, n: int, periods: int = 6) -> np.ndarray:
    """N×N periodic operator of a filter: apply `filt` to a unit impulse repeated in each of
    `periods` trials and keep the response over a middle trial (the end transients die out)."""
    tiled = np.zeros(n * periods)
    tiled[::n] = 1.0
    mid = (periods // 2) * n
    return sla.circulant(filt(tiled)[mid : mid + n])  # first column: the periodic impulse response


def test_trial_lengths_are_the_simulated_ones():
    """The design check's trial lengths are the periods of the simulated scenarios (one source:
    config.experiments), N = 2000 for Track1/Track2 and 400 for the circle at 1 kHz (Sect. 4)."""
    cfg = Config()
    assert trial_lengths(cfg) == {"track": 2000, "circle": 400}
    assert {s.period for s in SCENARIOS.values()} == set(TRIAL_PERIODS.values())
    assert trial_lengths(Config().replace(actuation={"sample_rate": 2000.0})) == {
        "track": 4000,
        "circle": 800,
    }


def test_lifted_norm_covers_every_trial_length(ilc_z):
    cfg = Config()
    by_trial = {x.trial: x for x in ilc_z.lifted}
    assert {k: x.samples for k, x in by_trial.items()} == {"track": 2000, "circle": 400}
    for x in ilc_z.lifted:
        assert x.period_s == TRIAL_PERIODS[x.trial]
        assert x.norm == lifted_norm(cfg, "z", x.samples)
        assert x.norm < 1.0
    assert ilc_z.lifted_norm == max(x.norm for x in ilc_z.lifted)
    d = ilc_z.to_dict()
    assert d["lifted_norm"] == ilc_z.lifted_norm
    assert d["lifted"]["circle"]["samples"] == 400


def test_ilc_update_rejects_bad_shapes():
    cfg = Config()
    with pytest.raises(MlrtInputError, match="u_prev"):
        ilc_update(np.zeros(400), np.zeros(2000), cfg)
    with pytest.raises(MlrtInputError, match="u_prev"):
        ilc_update(np.zeros(1), np.zeros(1), cfg)
    with pytest.raises(MlrtInputError, match="n"):
        lifted_norm(cfg, "z", 1)


@pytest.mark.parametrize("trial", ["circle", "track"])
def test_lifted_map_built_another_way(trial):
    """M = Q(I − G_ILC·N_r) from scipy's filtfilt on a periodic tiling (Q), a sparse circulant
    central difference (G_ILC) and python-control's impulse response (N_r); its largest singular
    value by a full dense SVD (circle, N = 400) or ARPACK on the dense matrix (track, N = 2000,
    where a full SVD costs tens of seconds on a loaded 2-core machine)."""
    cfg = Config()
    period = TRIAL_PERIODS[trial]
    n = trial_samples(cfg, period)
    assert n == round(period * 1000)
    ts = cfg.actuation.sample_time
    qd = q_filter_discrete(cfg)
    b, a = qd.num[0][0], qd.den[0][0]
    q_mat = _circulant_from_tiling(lambda x: ss.filtfilt(b, a, x, padtype=None), n)
    shift = sp.csr_matrix(np.roll(np.eye(n), 1, axis=0))  # (shift @ e)[k] = e[k − 1], periodic
    g_mat = cfg.ilc.k_p * sp.identity(n, format="csr") + cfg.ilc.k_d * (shift.T - shift) / (2 * ts)
    _, h = ct.impulse_response(_nr_sampled(cfg), T=np.arange(n) * ts)
    # python-control's discrete impulse response is that of a pulse of area 1 (height 1/T):
    # times T it is the Markov sequence h[k] of a unit pulse
    nr_mat = sla.toeplitz(np.ravel(h) * ts, np.zeros(n))
    m_ref = q_mat @ (np.eye(n) - g_mat @ nr_mat)
    m = lifted_ilc_matrix(cfg, "z", n)
    # both are exact linear algebra on the same operator; filtfilt's periodic steady state over
    # 3 trials of a 60 Hz filter has decayed below 1e-12
    np.testing.assert_allclose(m, m_ref, atol=1e-9 * np.abs(m_ref).max())
    if n <= 500:
        s_ref = np.linalg.svd(m_ref, compute_uv=False)[0]
    else:
        s_ref = spla.svds(m_ref, k=1, return_singular_vectors=False, tol=1e-10)[0]
    assert lifted_norm(cfg, "z", n) == pytest.approx(s_ref, rel=1e-6)  # ARPACK tol 1e-8
    assert s_ref < 1.0


def test_simulation_uses_the_checked_filtering():
    """The simulation's ILC step (sim.learning.Eq18Learning) applies exactly the analysed operator."""
    for filtering in ("zero-phase", "causal"):
        cfg = Config().replace(ilc={"filtering": filtering})
        for period in TRIAL_PERIODS.values():
            n = trial_samples(cfg, period)
            u = np.random.default_rng(3).standard_normal(n)
            m = lifted_ilc_matrix(cfg, "z", n)
            # the lifted map is Q(u − G N_r u); the update is Q(u + G e): compare on e = −N_r u
            e = -lifted_loop_matrix(cfg, "z", n) @ u
            step = Eq18Learning.from_config(cfg, n).update(u[None, :], e[None, :])[0]
            np.testing.assert_allclose(step, m @ u, rtol=1e-10, atol=1e-12)


def test_causal_filtering_norm_matches_sweep():
    cfg = Config().replace(ilc={"filtering": "causal"})
    a = analyse_ilc(cfg, "z")
    f = np.geomspace(1e-3, 499.999, 100_000)
    assert a.sampled.norm == pytest.approx(np.max(_factor_sampled(cfg, f)), rel=1e-6)


def test_predicted_error_ratio_against_iteration():
    """e_K/e_0 from the closed form ρ∞ + λ^K(1 − ρ∞) against K explicit trial updates of the
    periodic steady state at the trial frequency (u_{k+1} = Q(u_k + G e_k), e_k = (1 − N_r)r − N_r u_k)."""
    cfg = Config()
    f0 = np.array([0.5])
    ts = cfg.actuation.sample_time
    z = np.exp(2j * np.pi * f0 * ts)
    qd = q_filter_discrete(cfg)
    q = np.abs(np.polyval(qd.num[0][0], z) / np.polyval(qd.den[0][0], z)) ** 2
    g = cfg.ilc.k_p + cfg.ilc.k_d * (z - 1 / z) / (2 * ts)
    nr_tf = ct.tf(_nr_sampled(cfg))
    nr = np.polyval(nr_tf.num[0][0], z) / np.polyval(nr_tf.den[0][0], z)
    u, e0 = 0.0, 1.0 - nr  # unit reference phasor
    e = e0
    for k in range(12):
        assert complex(ilc_error_ratio(cfg, "z", f0, k)[0]) == pytest.approx(complex((e / e0)[0]), rel=1e-9)
        u = q * (u + g * e)
        e = (1.0 - nr) - nr * u


def test_lifted_checks_name_each_trial_length():
    """`<axis>.ilc.lifted_norm` stays the worst over the trial lengths (read by other code); one
    check per trial length tells them apart."""
    from mlrt_design.design.analysis import design_axis
    from mlrt_design.design.checks import _axis_checks

    cfg = Config()
    d = design_axis(cfg, "z")
    checks = {c.name: c for c in _axis_checks(cfg, d)}
    track, circle = checks["z.ilc.lifted_norm.track"], checks["z.ilc.lifted_norm.circle"]
    assert "N = 2000" in track.description and "N = 400" in circle.description
    assert checks["z.ilc.lifted_norm"].value == max(track.value, circle.value)
    assert all(c.passed for c in (track, circle, checks["z.ilc.lifted_norm"]))

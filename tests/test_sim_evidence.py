"""The two halves of the toolkit agree: time-domain runs against the frequency-domain design.

All runs here use the design model as the plant (`force_map=False`: θ·Ẍ = u + f_d, ideal
decoupling) without sensor noise, median filter or mass mismatch, so that the sampled-data
loop simulated is exactly the one the design package analyses (ZOH plant, discretised PID,
discrete observer, ILC operator). Differences then come only from the start of a run (the
table starts on the reference with the controllers at rest, not in their periodic steady
state) and from rounding.
"""

import control as ct
import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design.convergence import ilc_error_ratio, learning_factor, reference_response
from mlrt_design.sim import simulate
from mlrt_design.sim.controllers import DiscreteLti

IDEAL = {
    "noise": {"position": 0.0, "angle": 0.0, "median_window": 1},
    "mismatch": {"remanence": 0.0, "polarization_angle": 0.0, "turns": 0.0, "mass": 0.0, "inertia": 0.0},
}
TRACKS = [("z", "track1", 0.5e-3), ("gamma", "track2", 0.1)]  # axis, track, reference amplitude


def ideal_config(**simulation) -> Config:
    return Config().replace(simulation={**IDEAL, **simulation})


def test_stepped_controllers_are_the_design_objects():
    """DiscreteLti.step reproduces python-control's simulation of the design's discrete systems."""
    from mlrt_design.design import axis_pid, discrete_observer, discrete_pid

    cfg = Config()
    ts = cfg.actuation.sample_time
    rng = np.random.default_rng(3)
    for sys in (discrete_pid(axis_pid(cfg, "z"), ts, cfg.pid.discretization), discrete_observer(cfg, "z")):
        lti = DiscreteLti.from_statespace(sys, ts, "sys")
        u = rng.standard_normal((sys.ninputs, 300))
        ref = ct.forced_response(sys, U=u, squeeze=False).outputs[0]
        x, out = np.zeros(lti.n_states), []
        for k in range(u.shape[1]):
            y, x = lti.step(x, u[:, k])
            out.append(float(np.asarray(y).ravel()[0]))
            x = np.asarray(x, dtype=float).ravel()
        assert np.allclose(out, ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))


@pytest.mark.parametrize(("axis", "track", "amplitude"), TRACKS)
def test_pid_tracking_error_is_the_sensitivity_prediction(axis, track, amplitude):
    """M1's steady tracking error amplitude equals |1 − N_r(j·0.5 Hz)|·A of the sampled loop.

    The reference is one sinusoid at 0.5 Hz, so in periodic steady state the error is
    (1 − N_r)·r exactly; tolerance 1e-5 relative covers the start transient left after 11
    trials (it decays with the closed-loop poles, far below that).
    """
    cfg = ideal_config()
    run = simulate(cfg, "M1", f"{track}-none", force_map=False)
    n_r = reference_response(cfg, axis, [0.5], observer=False)[0]
    assert run.e_max == pytest.approx(abs(1.0 - n_r) * amplitude, rel=1e-5)


@pytest.mark.parametrize(("axis", "track", "amplitude"), TRACKS)
def test_observer_leaves_the_undisturbed_trajectory_unchanged(axis, track, amplitude):
    """M1 and M2 track the same trajectory without disturbance and mismatch.

    The observer is not a perfect inverse (its velocity estimate lags by the filtered backward
    difference), so the two differ by exactly (N_r,M1 − N_r,M2)·r, which the design's sampled
    loop analysis predicts: asserted to 1e-4 relative. Both trajectories are the same to
    2e-4 of the stroke (the difference is 1.3e-4 of the amplitude at the defaults).
    """
    cfg = ideal_config()
    m1 = simulate(cfg, "M1", f"{track}-none", force_map=False)
    m2 = simulate(cfg, "M2", f"{track}-none", force_map=False)
    last = slice(-m1.samples_per_trial, None)
    diff = np.max(np.abs(m1.position[last] - m2.position[last]))
    assert diff < 2e-4 * amplitude
    n1 = reference_response(cfg, axis, [0.5], observer=False)[0]
    n2 = reference_response(cfg, axis, [0.5], observer=True)[0]
    assert diff == pytest.approx(abs(n1 - n2) * amplitude, rel=1e-4)


@pytest.mark.parametrize("filtering", ["zero-phase", "causal"])
def test_ilc_convergence_matches_the_learning_factor(filtering):
    """M3's per-trial e_RMS follows the design's prediction e_k = |ρ∞ + λᵏ(1 − ρ∞)|·e_0.

    λ = Q(1 − N_r·G_ILC) at 0.5 Hz (`learning_factor`) and ρ∞ from `ilc_error_ratio`; e_0 is
    the PID's steady error (M1's last trial). Tolerance 1 %: trial 0 starts with the
    controllers at rest and is 1.1 % off its periodic steady state; that part is learned
    too and leaves < 0.3 % in later trials (asserted margin ~3×).
    """
    cfg = ideal_config().replace(ilc={"filtering": filtering})
    m1 = simulate(cfg, "M1", "track1-none", force_map=False)
    m3 = simulate(cfg, "M3", "track1-none", force_map=False)
    e0 = m1.trial_e_rms[-1]
    lam = learning_factor(cfg, "z", [0.5])[0]
    assert 0.9 < lam < 1.0  # slow learning at the publication's gains: the test can see the rate
    predicted = np.array([abs(ilc_error_ratio(cfg, "z", [0.5], k)[0]) * e0 for k in range(1, 12)])
    assert np.allclose(np.array(m3.trial_e_rms[1:]), predicted, rtol=0.01)
    # and the error does fall trial by trial (not a flat curve matched by a flat prediction)
    assert m3.trial_e_rms[-1] < 0.7 * m3.trial_e_rms[0]


@pytest.mark.parametrize("track", ["track1", "track2"])
def test_step_disturbance_rejected_faster_with_the_observer(track):
    """The deviation caused by the step (step run minus undisturbed run) is smaller and shorter with DC.

    Band: 5 % of the PID-only peak deviation. The observer estimates a constant disturbance
    with a lag 1/σ = 1 ms, so with it the deviation never leaves the band, while the PID
    alone needs its integral action (hundreds of ms) to get back into it.
    """
    cfg = ideal_config(n_trials=4)
    dev = {}
    for c in ("M1", "M2"):
        step = simulate(cfg, c, f"{track}-step", force_map=False)
        none = simulate(cfg, c, f"{track}-none", force_map=False)
        dev[c] = step.position - none.position
    t = step.time
    band = 0.05 * np.max(np.abs(dev["M1"]))

    def recovery(d):
        inside = (t >= 5.0) & (t < 6.0)
        out = np.flatnonzero(np.abs(d[inside]) > band)
        return 0.0 if out.size == 0 else t[inside][out[-1]] - 5.0

    assert np.max(np.abs(dev["M2"])) < 0.1 * np.max(np.abs(dev["M1"]))
    assert recovery(dev["M1"]) > 0.1
    assert recovery(dev["M2"]) < 0.2 * recovery(dev["M1"])

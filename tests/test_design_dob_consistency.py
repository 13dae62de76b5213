"""The design's sampled loop with the observer is the loop the SISO simulation implements.

The simulation (`sim.siso`) steps the true plant by RK4 with the input held (exact for the
design model θ·q̈ = u + f_d), the running median of the raw sensor samples, the discretised
PID, the discrete observer and the computation delay. The design (`design.loops`) models the
same loop linearly: ZOH plant, the median as the measurement lag τ = (W − 1)/2 raw samples
(`measurement_lag`), PID, observer, delay. All runs here: design-model plant (force_map None or
False), no mass mismatch.
"""

import casadi as ca
import control as ct
import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.design import max_sigma
from mlrt_design.design.loops import closed_loop, loop_parts, measurement_lag
from mlrt_design.sim import simulate
from mlrt_design.sim._kernels import new_raw_samples, trial_function
from mlrt_design.sim.controllers import axis_controller, get_controller
from mlrt_design.sim.siso import INPUT_NAMES, siso_initial_state, siso_step_function

Q0 = 3.0e-3  # operating point [m] (Track1's centre)
STEP = 1.0  # disturbance force [N]
N, K0 = 600, 20  # samples simulated, sample at which the step starts


def _config(sigma: float, delay: int, median_window: int) -> Config:
    return Config().replace(
        observer={"sigma": sigma},
        actuation={"computation_delay_samples": delay},
        simulation={
            "noise": {"position": 0.0, "angle": 0.0, "median_window": median_window},
            "mismatch": {"mass": 0.0, "inertia": 0.0},
        },
    )


def _step_function(cfg: Config):
    ctrl = axis_controller(cfg, "z")
    fn, layout = siso_step_function(cfg, "z", ctrl, None)
    return ctrl, fn, layout


def _simulated_step(cfg: Config) -> np.ndarray:
    """Sim outputs (measured position − Q0, u_net, u_d) for a STEP force from sample K0, M2 at rest."""
    ctrl, fn, _ = _step_function(cfg)
    x0 = siso_initial_state(cfg, "z", get_controller("M2"), ctrl, Q0, 0.0)
    noise = cfg.simulation.noise
    w = np.zeros((len(INPUT_NAMES) + new_raw_samples(noise.median_window, noise.oversampling), N))
    w[INPUT_NAMES.index("reference")] = Q0
    w[INPUT_NAMES.index("time")] = np.arange(N) * cfg.actuation.sample_time
    w[INPUT_NAMES.index("held"), K0:] = STEP
    w[INPUT_NAMES.index("dc_on")] = 1.0
    out = trial_function(fn, N)(x0, w)[1].full()
    return np.vstack([out[1] - Q0, out[2], out[4]])


def _design_step(cfg: Config) -> np.ndarray:
    """python-control's simulation of the design's closed loop: outputs (y, u, u_d) for d = STEP from K0."""
    cl = closed_loop(loop_parts(cfg, "z", sampled=True, observer=True, lag=measurement_lag(cfg)))
    u = np.zeros((3, N))
    u[1, K0:] = STEP
    return ct.forced_response(cl, U=u).outputs[:3]


@pytest.mark.parametrize("delay", [0, 1])
@pytest.mark.parametrize("sigma", [1000.0, 3000.0])
def test_disturbance_step_sample_by_sample(sigma, delay):
    """Median off (W = 1): the two loops are the same linear system, so they agree to round-off.

    Tolerance: the simulation carries the absolute position (3 mm), whose rounding, eps·3 mm ≈ 7e-19 m,
    is 2e-13 of the ~3–6 µm response; the observer's differencing and 600 steps grow it to ~5e-12
    (measured). 1e-10 of the peak is 20× that and far below any modelling difference: the 0.2 ms
    median lag alone changes the response by ~2e-4 of its peak. Forces likewise, relative to STEP.
    """
    cfg = _config(sigma, delay, 1)
    sim, des = _simulated_step(cfg), _design_step(cfg)
    peak = np.max(np.abs(des[0]))
    assert peak > 1e-6  # a real response to compare
    assert np.max(np.abs(sim[0] - des[0])) < 1e-10 * peak
    assert np.max(np.abs(sim[1:] - des[1:])) < 1e-10 * STEP
    assert des[2, -1] == pytest.approx(STEP, rel=1e-3)  # the observer has estimated the force


@pytest.mark.parametrize("delay", [0, 1])
@pytest.mark.parametrize("sigma", [1000.0, 3000.0])
def test_eigenvalues_with_the_median_filter(sigma, delay):
    """Default median (5 raw samples at 10 kHz): the Jacobian of the simulation's step function at a
    state whose raw-sample window is increasing (the median is then the middle sample, the linear
    regime) has the design loop's eigenvalues, with the 0.2 ms lag, plus zeros (sensor-buffer states).

    Tolerance 1e-9: both are the same matrices up to the order of operations, and the compared
    eigenvalues (|λ| > 1e-3, all simple) move by ~cond·eps ≈ 1e-13 (measured 5e-14)."""
    cfg = _config(sigma, delay, 5)
    assert measurement_lag(cfg) == pytest.approx(0.2e-3, rel=1e-12)
    _, fn, layout = _step_function(cfg)
    x = ca.SX.sym("x", layout.size)
    w = ca.SX.sym("w", fn.size1_in(1))
    jac = ca.Function("step_jacobian", [x, w], [ca.jacobian(fn(x, w)[0], x)])
    x0 = np.zeros(layout.size)
    x0[layout.slices()["median"]] = 1e-6 * np.arange(cfg.simulation.noise.median_window)
    w0 = np.zeros(fn.size1_in(1))
    w0[INPUT_NAMES.index("dc_on")] = 1.0
    ev_sim = np.linalg.eigvals(np.array(jac(x0, w0)))
    cl = closed_loop(loop_parts(cfg, "z", sampled=True, observer=True, lag=measurement_lag(cfg)))
    ev_des = np.linalg.eigvals(cl.A)
    ev_sim, ev_des = ev_sim[np.abs(ev_sim) > 1e-3], ev_des[np.abs(ev_des) > 1e-3]
    assert ev_sim.size == ev_des.size
    for lam in ev_des:
        assert np.min(np.abs(ev_sim - lam)) < 1e-9
    if sigma == 3000.0 and delay == 1:  # the configuration the simulation found unstable
        assert np.max(np.abs(ev_des)) > 1.0
    if sigma == 1000.0:
        assert np.max(np.abs(ev_des)) < 1.0


@pytest.fixture(scope="module")
def sigma_limit():
    """The design's largest σ [rad/s] for a stable sampled loop, one sample of delay, default median."""
    cfg = Config().replace(actuation={"computation_delay_samples": 1})
    return max_sigma(cfg, "z", delay_samples=1, min_phase_margin_deg=0.0)


def _run(sigma: float, delay: int, noise: bool):
    over = {"n_trials": 1, "mismatch": {"mass": 0.0, "inertia": 0.0}}
    if not noise:
        over["noise"] = {"position": 0.0, "angle": 0.0}
    cfg = Config().replace(
        observer={"sigma": sigma}, actuation={"computation_delay_samples": delay}, simulation=over
    )
    return simulate(cfg, "M2", "track1-none", force_map=False, raise_on_divergence=False)


@pytest.mark.parametrize("noise", [False, True])
def test_sigma_limit_is_where_the_simulation_diverges(sigma_limit, noise):
    """σ_max(delay 1) is finite and the nonlinear simulation (median of the raw samples, with and
    without sensor noise) is stable at 0.8·σ_max and diverges at 1.25·σ_max within one 2 s trial.
    With no computation delay the design finds no stability limit: stable at 1.25·σ_max there too."""
    assert 1e3 < sigma_limit < 1e4
    below, above = _run(0.8 * sigma_limit, 1, noise), _run(1.25 * sigma_limit, 1, noise)
    assert not below.diverged and below.e_max < 1e-5  # tracking at the µm level
    assert above.diverged and above.diverged_at < 2.0
    cfg0 = Config()
    assert max_sigma(cfg0, "z", delay_samples=0, min_phase_margin_deg=0.0) == np.inf
    assert not _run(1.25 * sigma_limit, 0, noise).diverged

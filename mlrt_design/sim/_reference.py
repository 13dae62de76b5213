"""A straightforward per-sample implementation of the M1 SISO loop with python-control.

The same sampled-data loop as `siso.siso_step_function` for the PID-only controller and the
scenarios without state-dependent disturbances (none, step), written the obvious way: a
discrete `ct.NonlinearIOSystem` whose update function does one controller sample in numpy
(median of the raw-sample window, the design's discrete PID, the allocation with the current
limit, RK4 of the plant), run by `ct.input_output_response`. It is the independent check of
the CasADi loop in tests/test_sim_reference.py and the speed baseline of benchmarks/bench_sim.py.
On z only: it holds the weight as the z loop does (the γ loop's holding currents are left out).
"""

from __future__ import annotations

import control as ct
import numpy as np

from mlrt_design.config import Config
from mlrt_design.dynamics import axis_inertia
from mlrt_design.errors import MlrtInputError
from mlrt_design.sim._kernels import hermite, new_raw_samples
from mlrt_design.sim.controllers import axis_controller
from mlrt_design.sim.plant import AxisForceMap
from mlrt_design.sim.truth import true_config


def _limit(i_hold: np.ndarray, i_cmd: np.ndarray, limit: float) -> tuple[float, np.ndarray]:
    """Largest s ∈ [0, 1] with |i_hold + s·i_cmd| ≤ limit per phase, and the currents."""
    s = 1.0
    for h, c in zip(i_hold, i_cmd, strict=True):
        if c > 0:
            s = min(s, (limit - h) / c)
        elif c < 0:
            s = min(s, (-limit - h) / c)
    s = max(s, 0.0)
    return s, np.clip(i_hold + s * i_cmd, -limit, limit)


def m1_reference_system(config: Config, axis: str, force_map: AxisForceMap | None) -> ct.NonlinearIOSystem:
    """The M1 loop on `axis` as a discrete python-control system (dt = sample time).

    Inputs: reference, held disturbance, then the raw-sample noise (the "reference", "held" and
    "noise" signals of the single-axis loop); outputs: true and measured position. States: q, q̇,
    the raw-sample window, the PID states (the first states of the loop's, `loop.state_layout`).
    """
    if axis != "z":
        raise MlrtInputError(
            f"`axis` must be 'z' (the reference loop holds the weight as on z); got {axis!r}"
        )
    sim = config.simulation
    h = config.actuation.sample_time
    pid = axis_controller(config, axis).pid
    n_w, m = sim.noise.median_window, sim.noise.oversampling
    n_new = new_raw_samples(n_w, m)
    truth = true_config(config)
    theta = axis_inertia(truth, axis)
    weight = truth.mass.mass * truth.mass.gravity if axis == "z" else 0.0
    hold = config.mass.mass * config.mass.gravity if axis == "z" and sim.gravity_feedforward else 0.0
    n_sub = sim.rk4_substeps
    realised = force_map.realised if force_map is not None else None

    def update(t, x, u, params):
        q, v = x[0], x[1]
        window = x[2 : 2 + n_w]
        xc = x[2 + n_w :]
        y = float(np.median(window))
        e = u[0] - y
        u_pid = float((pid.c @ xc)[0] + pid.d[0, 0] * e)
        xc_next = pid.a @ xc + pid.b[:, 0] * e
        if force_map is None:

            def force(qq):
                return u_pid + hold
        else:
            p_a, p_z = (np.asarray(c, dtype=float).ravel() for c in force_map.allocation_columns(y))
            s, currents = _limit(p_z * hold, p_a * u_pid, config.actuation.current_limit)

            def force(qq):
                return float(realised(qq) @ currents)

        def rhs(state):
            return np.array([state[1], (force(state[0]) - weight + u[1]) / theta])

        state, dt = np.array([q, v]), h / n_sub
        for _ in range(n_sub):
            k1 = rhs(state)
            k2 = rhs(state + 0.5 * dt * k1)
            k3 = rhs(state + 0.5 * dt * k2)
            k4 = rhs(state + dt * k3)
            state = state + dt / 6.0 * (k1 + 2 * k2 + 2 * k3 + k4)
        fresh = [
            hermite(q, v, state[0], state[1], h, j / m) + u[2 + i]
            for i, j in enumerate(range(m - n_new + 1, m + 1))
        ]
        window_next = np.concatenate([window, fresh])[-n_w:]
        return np.concatenate([state, window_next, xc_next])

    def output(t, x, u, params):
        return np.array([x[0], np.median(x[2 : 2 + n_w])])

    return ct.nlsys(
        update,
        output,
        inputs=2 + n_new,
        outputs=2,
        states=2 + n_w + pid.n_states,
        dt=h,
        name=f"m1_{axis}_reference",
    )

"""The per-sample closed loop of a SISO experiment (Track1 on z, Track2 on γ) as a CasADi Function.

One call of the step function advances the loop by one controller sample h:

1. measure: the sensors sample the true position `oversampling` times per controller sample,
   each raw sample with its own noise; y = median of the last `median_window` raw samples
   (the newest taken at t_k);
2. control (M1–M4 switch the DC and ILC terms): e = (r_k + u_ILC,k) − y,
   u_PID from the discretised PID, u_d from the discretised observer, u_net = u_PID − u_d (Eq. 17);
3. actuate: u_net delayed by config.actuation.computation_delay_samples; minimum-norm currents
   I = P_z·m·g + s·P_a·u (the allocation; on z the weight is held by feed-forward when
   config.simulation.gravity_feedforward, on γ the holding currents are always there) with s ∈ [0, 1] the largest factor keeping every phase
   within ±current_limit (direction-preserving limit); the observer is fed the applied s·u;
4. plant: the currents are held (ZOH) over [t_k, t_k + h] and θ_true·q̈ = Γ_true(p(q))[a, :]·I
   − m_true·g·[a = z] + f_d(q, q̇, t) is integrated by `rk4_substeps` classical RK4 steps,
   the disturbance evaluated at each stage (state- and time-dependent).

With `force_map=None` the plant is the design model itself (θ·q̈ = u + f_d, ideal decoupling, no
current limit): used for the evidence tests that compare the two halves of the toolkit.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from mlrt_design.config import Config
from mlrt_design.dynamics import axis_inertia
from mlrt_design.sim._kernels import limit_currents, median, new_raw_samples, rk4, sensor_buffer_next
from mlrt_design.sim.controllers import AxisController, ControllerSpec
from mlrt_design.sim.plant import AxisForceMap, true_config
from mlrt_design.sim.scenarios import external_force

__all__ = ["LoopLayout", "INPUT_NAMES", "OUTPUT_NAMES", "siso_step_function", "siso_initial_state"]

#: per-sample inputs of the SISO step function
#: (followed by one noise value per new raw sample that reaches the median window). The three
#: switches (0/1) select the DC term and the state-dependent disturbances, so that one compiled
#: function serves every controller and scenario of an axis.
INPUT_NAMES: tuple[str, ...] = (
    "reference",
    "ilc",
    "time",
    "held",
    "foam_start",
    "foam_end",
    "dc_on",
    "complex_on",
    "foam_on",
)
#: per-sample outputs (values at t_k, before the step)
OUTPUT_NAMES: tuple[str, ...] = ("position", "measured", "u_net", "u_applied", "u_d", "limit_factor")


@dataclass(frozen=True)
class LoopLayout:
    """Where each part of the closed-loop state sits in the state vector."""

    n_median: int
    n_pid: int
    n_observer: int
    n_delay: int

    @property
    def size(self) -> int:
        return 2 + self.n_median + self.n_pid + self.n_observer + self.n_delay

    def slices(self) -> dict[str, slice]:
        out, start = {}, 0
        for name, n in (
            ("plant", 2),
            ("median", self.n_median),
            ("pid", self.n_pid),
            ("observer", self.n_observer),
            ("delay", self.n_delay),
        ):
            out[name] = slice(start, start + n)
            start += n
        return out


def _hold_force(config: Config, axis: str) -> float:
    """The weight (model mass) [N] that the allocation holds with the currents P_z·m·g.

    On z: the gravity feed-forward (0 without it: the z loop's u then carries the weight). On the
    other axes the weight is always held with those currents (by the feed-forward or by the z
    loop's integrator) and Γ_true[a, :]·P_z·m·g enters the realised force: the cross-coupling of
    the holding currents into the axis (a torque about z when the allocation's measured γ̂ lags γ).
    """
    if axis == "z" and not config.simulation.gravity_feedforward:
        return 0.0
    return config.mass.mass * config.mass.gravity


def siso_step_function(
    config: Config, axis: str, controller: AxisController, force_map: AxisForceMap | None
) -> tuple[ca.Function, LoopLayout]:
    """The closed-loop step x[k+1], out[k] = F(x[k], w[k]) of a SISO experiment on `axis` ("z", "gamma").

    Inputs: "state" (layout.size), "w" (`INPUT_NAMES` then the raw-sample noise); outputs
    "state_next", "out" (6: `OUTPUT_NAMES`). Units SI on the axis (m, N or rad, N·m).
    The observer always runs; the switch dc_on decides whether its u_d enters u_net (M2, M4).
    """
    sim = config.simulation
    h = config.actuation.sample_time
    layout = LoopLayout(
        n_median=sim.noise.median_window,
        n_pid=controller.pid.n_states,
        n_observer=controller.observer.n_states,
        n_delay=config.actuation.computation_delay_samples,
    )
    sl = layout.slices()
    n_noise = new_raw_samples(sim.noise.median_window, sim.noise.oversampling)
    x = ca.SX.sym("state", layout.size)
    w = ca.SX.sym("w", len(INPUT_NAMES) + n_noise)
    r, v_ilc, t, held, foam0, foam1, dc_on, complex_on, foam_on = (w[i] for i in range(len(INPUT_NAMES)))
    noise = [w[len(INPUT_NAMES) + i] for i in range(n_noise)]

    # 1. measurement: median of the raw-sample window
    q = x[0]
    window = [x[i] for i in range(sl["median"].start, sl["median"].stop)]
    y = median(window) if len(window) > 1 else window[0]

    # 2. controller
    e = r + v_ilc - y
    u_pid, pid_next = controller.pid.step(x[sl["pid"]], e)
    x_obs = x[sl["observer"]]
    u_d = dc_on * (ca.mtimes(ca.DM(controller.observer.c), x_obs) + controller.observer.d[0, 0] * y)
    u_net = u_pid - u_d

    # 3. delay and allocation with the current limit
    if layout.n_delay:
        delay = x[sl["delay"]]
        u_cmd = delay[0]
        delay_next = [delay[i] for i in range(1, layout.n_delay)] + [u_net]
    else:
        u_cmd, delay_next = u_net, []
    hold = _hold_force(config, axis)
    if force_map is None:
        s = ca.SX(1.0)
        u_app = u_cmd

        def magnetic(_q):
            return u_app + (hold if axis == "z" else 0.0)
    else:
        p_a, p_z = force_map.allocation_columns(y)
        s, currents = limit_currents(p_z * hold, p_a * u_cmd, config.actuation.current_limit)
        u_app = s * u_cmd
        magnetic = force_map.realised_force(currents)
    obs_next = ca.mtimes(ca.DM(controller.observer.a), x_obs) + ca.mtimes(
        ca.DM(controller.observer.b), ca.vertcat(y, u_app)
    )

    # 4. plant over the sample, inputs held
    truth = true_config(config)
    theta = axis_inertia(truth, axis)
    weight = truth.mass.mass * truth.mass.gravity if axis == "z" else 0.0
    t0 = t

    def rhs(state, ti):
        foam = foam0 + (foam1 - foam0) * (ti - t0) / h
        f_d = external_force(axis, config, state[0], state[1], ti, held, foam, complex_on, foam_on)
        force = magnetic(state[0]) - weight + f_d
        return ca.vertcat(state[1], force / theta)

    plant_next = rk4(rhs, x[sl["plant"]], t, h, sim.rk4_substeps)
    median_next = sensor_buffer_next(
        window, x[0], x[1], plant_next[0], plant_next[1], h, sim.noise.oversampling, noise
    )

    x_next = ca.vertcat(plant_next, *median_next, pid_next, obs_next, *delay_next)
    out = ca.vertcat(q, y, u_net, u_app, u_d, s)
    fn = ca.Function("siso_step", [x, w], [x_next, out], ["state", "w"], ["state_next", "out"])
    return fn, layout


def siso_initial_state(
    config: Config, axis: str, spec: ControllerSpec, controller: AxisController, q0: float, v0: float
) -> np.ndarray:
    """The loop at q0 [m or rad] moving at v0 [m/s or rad/s]: sensor window q0, PID at rest (e = 0),
    observer as after a long ramp at v0 (its estimate D̂ = 0).

    Without gravity feed-forward the weight on z is carried by the observer's estimate (DC on)
    or by the PID's integrator (DC off): the net input at rest is then u = m·g.
    """
    delay = config.actuation.computation_delay_samples
    noise = config.simulation.noise
    dt_raw = config.actuation.sample_time / noise.oversampling
    window = q0 + v0 * dt_raw * np.arange(1 - noise.median_window, 1)  # raw samples up to t = 0
    parts = [np.array([q0, v0]), window]
    pid = controller.pid
    u0 = 0.0
    if axis == "z" and not config.simulation.gravity_feedforward:
        u0 = config.mass.mass * config.mass.gravity
    if u0 and not spec.dc:
        parts.append(_rest_state_with_output(pid.a, pid.c, u0))
    else:
        parts.append(np.zeros(pid.n_states))
    parts.append(controller.observer.ramp_state(q0, v0, config.actuation.sample_time, u0))
    parts.append(np.full(delay, u0))
    return np.concatenate(parts)


def _rest_state_with_output(a: np.ndarray, c: np.ndarray, target: float) -> np.ndarray:
    """A state with x = A·x (rest under zero input) and C·x = target (the integrator's direction)."""
    n = a.shape[0]
    lhs = np.vstack([np.eye(n) - a, c])
    rhs = np.concatenate([np.zeros(n), [target]])
    return np.linalg.lstsq(lhs, rhs, rcond=None)[0]

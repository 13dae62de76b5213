"""The plant part of a single-axis experiment (Track1 on z, Track2 on γ; Sect. 4) for `loop.step_function`.

Per sample, after the loop's measurement and controller (`loop`):

- allocate (the controller's part): minimum-norm currents I = P_z·m·g + s·P_a·u (the allocation of Eq. 6 along the axis,
  `plant.AxisForceMap`; on z the weight is held by feed-forward when
  config.simulation.gravity_feedforward, on γ the holding currents are always there) with
  s ∈ [0, 1] the largest factor keeping every phase within ±current_limit (direction-preserving
  limit);
- plant: the currents are held (ZOH) over [t_k, t_k + h] and θ_true·q̈ = Γ_true(p(q))[a, :]·I
  − m_true·g·[a = z] + f_d(q, q̇, t) (Eq. 7) is integrated by RK4, the disturbance evaluated at
  each stage (state- and time-dependent).

Without a force map the plant is the design model itself (θ·q̈ = u + f_d, ideal decoupling, no
current limit): used for the evidence tests that compare the two halves of the toolkit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import casadi as ca
import numpy as np

from mlrt_design.config import N_PHASES, Config
from mlrt_design.config.simulation import Polyfoam
from mlrt_design.dynamics import axis_inertia
from mlrt_design.sim._kernels import limit_currents
from mlrt_design.sim.controllers import AxisController, ControllerSpec
from mlrt_design.sim.loop import SCALAR_SIGNALS, Layout, LoopSettings, initial_state, step_function
from mlrt_design.sim.plant import AxisForceMap
from mlrt_design.sim.scenarios import external_force
from mlrt_design.sim.truth import SimulatedTable, true_config

__all__ = [
    "AxisPlant",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "siso_step_function",
    "siso_initial_state",
    "rest_input",
]

#: the scalar per-sample signals of a single-axis step function, in their order in w (then the
#: raw-sample noise, `loop.LoopSettings.n_noise` values)
INPUT_NAMES: tuple[str, ...] = ("reference", "ilc", *SCALAR_SIGNALS)
#: per-sample outputs of a single-axis step function (values at t_k, before the step)
OUTPUT_NAMES: tuple[str, ...] = ("position", "measured", "u_net", "u_applied", "u_d", "limit_factor")


def hold_force(config: Config, axis: str) -> float:
    """The weight (model mass) [N] that the allocation holds with the currents P_z·m·g.

    On z: the gravity feed-forward (0 without it: the z loop's u then carries the weight). On the
    other axes the weight is always held with those currents (by the feed-forward or by the z
    loop's integrator) and Γ_true[a, :]·P_z·m·g enters the realised force: the cross-coupling of
    the holding currents into the axis (a torque about z when the allocation's measured γ̂ lags γ).
    """
    if axis == "z" and not config.simulation.gravity_feedforward:
        return 0.0
    return config.mass.mass * config.mass.gravity


def rest_input(config: Config, axes: tuple[str, ...]) -> np.ndarray:
    """Net controller input at rest per axis [N, N·m]: the weight m·g on z without gravity
    feed-forward (the loop then carries it), zero elsewhere."""
    weight = 0.0 if config.simulation.gravity_feedforward else config.mass.mass * config.mass.gravity
    return np.array([weight if a == "z" else 0.0 for a in axes])


@dataclass(frozen=True, eq=False)
class AxisPlant:
    """Plant part of one axis: the force map (None: the design model), the true mover and f_d.

    hold [N]: the weight held by the allocation (`hold_force`); theta [kg or kg·m²], weight [N]:
    the simulated table's θ and, on z, m_true·g; current_limit [A]; polyfoam: the foam block's
    parameters (config.simulation.polyfoam).
    """

    axis: str
    force_map: AxisForceMap | None
    hold: float
    theta: float
    weight: float
    current_limit: float
    sample_time: float
    polyfoam: Polyfoam

    n_axes: ClassVar[int] = 1
    symbol: ClassVar[type] = ca.SX
    name: ClassVar[str] = "siso_step"
    extra_signals: ClassVar[tuple[tuple[str, int], ...]] = ()
    extra_outputs: ClassVar[tuple[tuple[str, int], ...]] = ()

    @classmethod
    def build(cls, config: Config, axis: str, force_map: AxisForceMap | None, table: SimulatedTable | None):
        """The plant part of `axis` from `config`, with the mass properties of `table` (default:
        the configuration's mismatched ones)."""
        truth = table.mass_config(config) if table is not None else true_config(config)
        weight = truth.mass.mass * truth.mass.gravity if axis == "z" else 0.0
        return cls(
            axis,
            force_map,
            hold_force(config, axis),
            axis_inertia(truth, axis),
            weight,
            config.actuation.current_limit,
            config.actuation.sample_time,
            config.simulation.polyfoam,
        )

    @property
    def drive_size(self) -> int:
        """Rows the allocation hands the mover: 8 phase currents, or the command (design model)."""
        return 1 if self.force_map is None else N_PHASES

    def allocate(self, y, u_cmd):
        """(s, applied command s·u, drive): the minimum-norm currents at the measured coordinate
        with the current limit (drive: the 8 currents [A]), or u itself for the design model."""
        if self.force_map is None:
            return ca.SX(1.0), u_cmd, u_cmd
        p_a, p_z = self.force_map.allocation_columns(y)
        s, currents = limit_currents(p_z * self.hold, p_a * u_cmd, self.current_limit)
        return s, s * u_cmd, currents

    def mover(self, drive, w, signals: dict[str, slice]):
        """(right-hand side f(state, t) of (q, q̇), extra outputs) under `drive` held over the sample."""
        h, axis, hold = self.sample_time, self.axis, self.hold
        if self.force_map is None:

            def magnetic(_q):
                return drive + (hold if axis == "z" else 0.0)
        else:
            magnetic = self.force_map.realised_force(drive)
        t0, held = w[signals["time"]], w[signals["held"]]
        foam0, foam1 = w[signals["foam_start"]], w[signals["foam_end"]]
        complex_on, foam_on = w[signals["complex_on"]], w[signals["foam_on"]]

        def rhs(state, ti):
            foam = foam0 + (foam1 - foam0) * (ti - t0) / h
            f_d = external_force(axis, self.polyfoam, state[0], state[1], ti, held, foam, complex_on, foam_on)
            force = magnetic(state[0]) - self.weight + f_d
            return ca.vertcat(state[1], force / self.theta)

        return rhs, []


def siso_step_function(
    config: Config, axis: str, controller: AxisController, force_map: AxisForceMap | None
) -> tuple[ca.Function, Layout]:
    """The closed-loop step x[k+1], out[k] = F(x[k], w[k]) of a single-axis experiment on `axis`.

    Inputs: "state" (layout.size), "w" (`INPUT_NAMES` then the raw-sample noise); outputs
    "state_next", "out" (`OUTPUT_NAMES`). Units SI on the axis (m, N or rad, N·m). The mass
    properties are the configuration's simulated table's (`truth.true_config`).
    """
    plant = AxisPlant.build(config, axis, force_map, None)
    step = step_function(LoopSettings.from_config(config), (controller,), plant)
    return step.function, step.state


def siso_initial_state(
    config: Config, axis: str, spec: ControllerSpec, controller: AxisController, q0: float, v0: float
) -> np.ndarray:
    """The loop at q0 [m or rad] moving at v0 [m/s or rad/s] (`loop.initial_state`)."""
    return initial_state(
        LoopSettings.from_config(config), (controller,), [q0], [v0], rest_input(config, (axis,)), spec.dc
    )

"""The plant part of the coupled 6-DOF loop for `loop.step_function`: allocation and the true mover.

Used for the circle (cross-axis coupling is what it tests, Sect. 4) and to check the single-axis
reduction (any Track1/Track2 experiment can run here too). Per sample, after the six axis
controllers of `loop` have commanded the wrench u (stator frame, torques about the pose origin):

1. allocation at the measured pose (Eq. 6): I = Γ_model(p̂)⁺·(u + m·g·e_z), the gravity hold
   first and the command scaled by s ∈ [0, 1] so every phase stays within ±current_limit;
2. the true mover (`dynamics.rigid_body_function` with the exact rigid-body rotation and the
   simulated table's mass properties, Eq. 5) driven by Γ_true(p)·I, currents held over the
   sample, plus the experiment's external wrench, Γ_true evaluated at every RK4 stage.

Γ_model and Γ_true enter as `tables.PoseTable` interpolants of the quadrature Γ (Chebyshev in the
coordinates the experiment moves, affine in the regulated ones; checked against Γ when built,
~2e-5 of Γ at the corners of the box, < 1e-6 at the µm/µrad excursions the loops reach) and are
*called* from an MX graph, never inlined: the step is ~25 µs in C instead of the several ms (and GB
of SX) of the quadrature Γ pasted into it. `force_map="exact"` calls the quadrature Γ itself (a
check, ~10× slower).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import casadi as ca

from mlrt_design._validate import one_of
from mlrt_design.config import Config
from mlrt_design.config.simulation import Polyfoam
from mlrt_design.dynamics import rigid_body_function
from mlrt_design.sim._kernels import limit_currents
from mlrt_design.sim.scenarios import external_force
from mlrt_design.sim.tables import pose_table
from mlrt_design.sim.truth import SimulatedTable

__all__ = ["CoupledPlant", "coupled_gamma_functions", "coupled_table_info", "FORCE_MAPS"]

#: how a coupled run evaluates Γ: "table" (pose-table interpolants) or "exact" (quadrature Γ)
FORCE_MAPS: tuple[str, ...] = ("table", "exact")


def coupled_gamma_functions(
    config: Config, moving: tuple[str, ...], force_map: str, table: SimulatedTable
) -> tuple[ca.Function, ca.Function]:
    """(Γ_model, Γ_true) Functions of `table` for a coupled run that moves the coordinates `moving`.

    force_map "table": the `tables.PoseTable` interpolants (error_estimate in `coupled_table_info`);
    "exact": `table`'s Γ functions themselves (the quadrature Γ: several ms per sample).
    """
    one_of("force_map", force_map, FORCE_MAPS)
    if force_map == "exact":
        return table.gamma("model"), table.gamma("true")
    return (
        pose_table(config, "model", moving, table).function("gamma_model"),
        pose_table(config, "true", moving, table).function("gamma_true"),
    )


def coupled_table_info(config: Config, moving: tuple[str, ...], table: SimulatedTable) -> dict:
    """Degree, range and checked error of the two `PoseTable`s a coupled run uses."""
    return {w: pose_table(config, w, moving, table).to_dict() for w in ("model", "true")}


@dataclass(frozen=True, eq=False)
class CoupledPlant:
    """Plant part of the 6-DOF table (see the module docstring).

    model_gamma, true_gamma: "pose" → 6×8 Functions; body: the true mover's rigid-body Function
    (state, currents, external wrench → state rate); hold [N]: the weight held by the allocation
    (m·g with gravity feed-forward, else 0); current_limit [A]; sample_time [s]; polyfoam: the
    foam block's parameters (config.simulation.polyfoam).
    """

    model_gamma: ca.Function
    true_gamma: ca.Function
    body: ca.Function
    hold: float
    current_limit: float
    sample_time: float
    polyfoam: Polyfoam

    n_axes: ClassVar[int] = 6
    symbol: ClassVar[type] = ca.MX
    name: ClassVar[str] = "coupled_step"
    #: which axis the experiment's disturbance acts on (0/1 switches), and the x–y force-map error
    #: K row by row (`config.simulation.LateralForceMap`, [N/m]: held over the run)
    extra_signals: ClassVar[tuple[tuple[str, int], ...]] = (
        ("on_z", 1),
        ("on_gamma", 1),
        ("lateral_stiffness", 4),
    )
    extra_outputs: ClassVar[tuple[tuple[str, int], ...]] = (("currents", 8),)

    @classmethod
    def build(cls, config: Config, model_gamma: ca.Function, true_gamma: ca.Function, table: SimulatedTable):
        """The plant part with Γ_model, Γ_true as given and the mass properties of `table`."""
        hold = config.mass.mass * config.mass.gravity if config.simulation.gravity_feedforward else 0.0
        body = rigid_body_function(table.mass_config(config), true_gamma)
        return cls(
            model_gamma,
            true_gamma,
            body,
            hold,
            config.actuation.current_limit,
            config.actuation.sample_time,
            config.simulation.polyfoam,
        )

    def _allocation(self) -> ca.Function:
        g_a = ca.SX.sym("gamma", 6, 8)
        u_s = ca.SX.sym("u", 6)
        hold = ca.DM([0, 0, self.hold, 0, 0, 0])
        # Γ⁺ = Γᵀ(ΓΓᵀ)⁻¹, the minimum-norm allocation of Eq. 6 (Γ has full row rank 6)
        gram = ca.mtimes(g_a, g_a.T)
        i_hold = ca.mtimes(g_a.T, ca.solve(gram, hold))
        i_cmd = ca.mtimes(g_a.T, ca.solve(gram, u_s))
        s, currents = limit_currents(i_hold, i_cmd, self.current_limit)
        return ca.Function(
            "coupled_allocation",
            [u_s, g_a],
            [s, currents, s * u_s],
            ["u", "gamma"],
            ["s", "currents", "u_applied"],
        )

    def _external(self, n_w: int, signals: dict[str, slice]) -> ca.Function:
        """The experiment's external wrench at a stage state and time: the disturbance on z or γ,
        and on x, y the force-map error K·(x, y) (`config.simulation.LateralForceMap`)."""
        w = ca.SX.sym("w", n_w)
        st = ca.SX.sym("plant", 12)
        ti = ca.SX.sym("t")
        t0, held, foam0, foam1, complex_on, foam_on, on_z, on_gamma = (
            w[signals[name]]
            for name in (
                "time",
                "held",
                "foam_start",
                "foam_end",
                "complex_on",
                "foam_on",
                "on_z",
                "on_gamma",
            )
        )
        foam = foam0 + (foam1 - foam0) * (ti - t0) / self.sample_time
        cfg = self.polyfoam
        # the x–y force-map error at the stage's true position: f_xy = K·(x, y)
        k = w[signals["lateral_stiffness"]]
        ext = ca.vertcat(
            k[0] * st[0] + k[1] * st[1],
            k[2] * st[0] + k[3] * st[1],
            on_z * external_force("z", cfg, st[2], st[8], ti, held, foam, complex_on, foam_on),
            0,
            0,
            on_gamma * external_force("gamma", cfg, st[5], st[11], ti, held, foam, complex_on, 0.0),
        )
        return ca.Function("coupled_external", [st, ti, w], [ext], ["plant", "t", "w"], ["wrench"])

    drive_size: ClassVar[int] = 8

    def allocate(self, y, u_cmd):
        """(s, applied command s·u, the 8 phase currents [A]) at the measured pose (Eq. 6)."""
        s, currents, u_app = self._allocation()(u_cmd, self.model_gamma(y))
        return s, u_app, currents

    def mover(self, drive, w, signals: dict[str, slice]):
        """(right-hand side f(state, t) of the 12 pose states, [currents]) under the currents `drive`."""
        external = self._external(w.shape[0], signals)

        def rhs(state, t_stage):
            return self.body(state, drive, external(state, t_stage, w))

        return rhs, [drive]

"""Plant parts of a sampled table whose numbers are a run's input: one loop per configuration.

A Monte-Carlo sample's table (`truth.SimulatedTable` with ``force_maps``,
`sample_tables.SampleForceMaps`) has Γ_true tables of the configuration's structure and its own
mass properties. The loops of `plan` compile a table's numbers in, so every sample would compile
its loops again (~1 s each). These plant parts read them from the signal `TABLE_SIGNAL` instead
(a column held over the run, as the observers' matrices, `loop.OBSERVER_SIGNAL`), so that the
loops of a configuration are built and compiled once and a sample only supplies numbers:

- `SampledAxisPlant` (single axis): the realised force map's Chebyshev coefficients
  Γ_true(p(q))[a, :] (`plant.AxisForceMap.realised`, column-major), then θ_true and, on z,
  m_true·g; the allocation (Γ_model, the design model) stays compiled in;
- `SampledCoupledPlant` (6-DOF): Γ_true's `tables.PoseTable` coefficients and affine part (row
  by row), then m_true, I_x, I_y, I_z; the allocation's Γ_model table stays compiled in.

The right-hand sides are those of `siso.AxisPlant` and `coupled.CoupledPlant` (Eq. 5, 7), with
these numbers as symbols.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import casadi as ca
import numpy as np

from mlrt_design.config import Config
from mlrt_design.dynamics.rigid_body import state_derivative
from mlrt_design.sim.coupled import CoupledPlant
from mlrt_design.sim.plant import AxisForceMap, axis_force_map
from mlrt_design.sim.siso import AxisPlant
from mlrt_design.sim.tables import PoseTable, pose_table
from mlrt_design.sim.truth import SimulatedTable, default_table

__all__ = [
    "TABLE_SIGNAL",
    "SampledAxisPlant",
    "SampledCoupledPlant",
    "axis_values",
    "coupled_values",
]

#: the signal (a column held over the run) with a sampled table's numbers (module docstring)
TABLE_SIGNAL = "table_values"


class _SymbolicRealised:
    """`plant.AxisForceMap.realised_force` with the coefficients (degree + 1, 8) a symbol."""

    def __init__(self, force_map: AxisForceMap, coefficients):
        self.realised = force_map.realised
        self.coefficients = coefficients

    def realised_force(self, currents):
        coef = ca.mtimes(self.coefficients, currents)  # (degree + 1,)

        def force(q):
            return ca.dot(ca.vertcat(*self.realised.basis(q)), coef)

        return force


@dataclasses.dataclass(frozen=True, eq=False)
class SampledAxisPlant(AxisPlant):
    """`siso.AxisPlant` whose realised force map and θ_true, m_true·g are `TABLE_SIGNAL`
    (`axis_values`); `force_map` is the configuration's own (its allocation and degree)."""

    @classmethod
    def build(cls, config: Config, axis: str, force_map: AxisForceMap, table=None):
        plant = AxisPlant.build(config, axis, force_map, default_table(config))
        return cls(**{f.name: getattr(plant, f.name) for f in dataclasses.fields(AxisPlant)})

    @property
    def n_values(self) -> int:
        return self.force_map.realised.coefficients.size + 2

    @property
    def extra_signals(self) -> tuple[tuple[str, int], ...]:
        return ((TABLE_SIGNAL, self.n_values),)

    def mover(self, drive, w, signals: dict[str, slice]):
        """`AxisPlant.mover` with the realised coefficients, θ_true and m_true·g from `TABLE_SIGNAL`."""
        values = w[signals[TABLE_SIGNAL]]
        size = self.force_map.realised.coefficients.size
        rows = self.force_map.realised.coefficients.shape[0]
        coef = ca.reshape(values[:size], rows, size // rows)
        symbolic = dataclasses.replace(
            self,
            force_map=_SymbolicRealised(self.force_map, coef),
            theta=values[size],
            weight=values[size + 1],
        )
        return AxisPlant.mover(symbolic, drive, w, signals)


def axis_values(config: Config, axis: str, table: SimulatedTable) -> np.ndarray:
    """The `TABLE_SIGNAL` column of `SampledAxisPlant` for `table` on `axis`: its realised map's
    coefficients (column-major), θ_true [kg or kg·m²] and, on z, m_true·g [N] (else 0)."""
    plant = AxisPlant.build(config, axis, axis_force_map(config, axis, table), table)
    coef = plant.force_map.realised.coefficients
    return np.concatenate([coef.reshape(-1, order="F"), [plant.theta, plant.weight]])


@dataclasses.dataclass(frozen=True, eq=False)
class SampledCoupledPlant(CoupledPlant):
    """`coupled.CoupledPlant` whose Γ_true table and mass properties are `TABLE_SIGNAL`
    (`coupled_values`); `true_table` is the configuration's Γ_true table (its structure)."""

    true_table: PoseTable | None = None
    gravity: float = 9.81

    @classmethod
    def build_sampled(cls, config: Config, moving: tuple[str, ...]):
        nominal = default_table(config)
        model = pose_table(config, "model", moving, nominal).function("gamma_model")
        true_table = pose_table(config, "true", moving, nominal)
        plant = CoupledPlant.build(config, model, true_table.function("gamma_true"), nominal)
        fields = {f.name: getattr(plant, f.name) for f in dataclasses.fields(CoupledPlant)}
        return cls(**fields, true_table=true_table, gravity=config.mass.gravity)

    @property
    def n_values(self) -> int:
        return self.true_table.coefficients.size + self.true_table.affine.size + 4

    @property
    def extra_signals(self) -> tuple[tuple[str, int], ...]:
        return (*CoupledPlant.extra_signals, (TABLE_SIGNAL, self.n_values))

    def _body(self) -> ca.Function:
        """`dynamics.rigid_body_function` (exact rigid body, Eq. 5) with Γ_true's table numbers and
        m, I_x, I_y, I_z an input ("values")."""
        gamma = self.true_table.values_function("gamma_true_values")
        n_table = self.n_values - 4
        state = ca.MX.sym("state", 12)
        currents = ca.MX.sym("currents", 8)
        wrench_ext = ca.MX.sym("wrench_ext", 6)
        values = ca.MX.sym("values", self.n_values)
        m, ix, iy, iz = (values[n_table + i] for i in range(4))
        mass = SimpleNamespace(mass=m, gravity=self.gravity, inertia_x=ix, inertia_y=iy, inertia_z=iz)
        wrench = ca.mtimes(gamma(state[0:6], values[:n_table]), currents) + wrench_ext
        state_dot = state_derivative(mass, state, wrench, "rigid")
        return ca.Function(
            "rigid_body_sampled",
            [state, currents, wrench_ext, values],
            [state_dot],
            ["state", "currents", "wrench_ext", "values"],
            ["state_dot"],
        )

    def mover(self, drive, w, signals: dict[str, slice]):
        """`CoupledPlant.mover` with the body of `_body`."""
        external = self._external(w.shape[0], signals)
        body = self._body()
        values = w[signals[TABLE_SIGNAL]]

        def rhs(state, t_stage):
            return body(state, drive, external(state, t_stage, w), values)

        return rhs, [drive]


def coupled_values(config: Config, moving: tuple[str, ...], table: SimulatedTable) -> np.ndarray:
    """The `TABLE_SIGNAL` column of `SampledCoupledPlant` for `table`: its Γ_true `PoseTable`'s
    coefficients and affine part (row by row), m [kg], I_x, I_y, I_z [kg·m²]."""
    pt = pose_table(config, "true", moving, table)
    return np.concatenate([pt.coefficients.reshape(-1), pt.affine.reshape(-1), [table.mass, *table.inertia]])

"""The single-axis view of the simulated table: its force map along one axis, and the sensor noise.

For the single-axis experiments (Track1 on z, Track2 on γ, Sect. 4) the mismatch between the
allocation's Γ_model and the table's Γ_true (`truth.SimulatedTable`) is mapped onto the tracked
axis a along the trajectory p(q) (only q moves; the other coordinates sit at the nominal pose):
the allocation's minimum-norm currents (Eq. 6) I = Γ_model⁺(p̂)[:, a]·u + Γ_model⁺(p̂)[:, z]·m·g,
and the force the table feels along a, Γ_true(p)[a, :]·I. Both are smooth functions of one
coordinate, stored as Chebyshev interpolants (converged to 1e-7 relative: force errors of µN,
far below the ripple) so the per-sample loop evaluates them as short polynomials.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from mlrt_design.config import N_PHASES, Config
from mlrt_design.dynamics import AXES
from mlrt_design.sim._kernels import ChebyshevTable, chebyshev_table_batched, new_raw_samples
from mlrt_design.sim.tables import axis_pose, cached_arrays, coordinate_range, gamma_batch
from mlrt_design.sim.truth import SimulatedTable

__all__ = ["AxisForceMap", "axis_force_map", "sensor_noise"]


@dataclass(frozen=True)
class AxisForceMap:
    """The SISO view of the force map along one axis's trajectory.

    allocation: Chebyshev table of Γ_model⁺(p(q̂))[:, a] then, for a ≠ z, Γ_model⁺(p(q̂))[:, z]
    (8 or 16 outputs) [A/N or A/(N·m)]; realised: table of Γ_true(p(q))[a, :] [N/A or N·m/A].
    """

    axis: str
    allocation: ChebyshevTable
    realised: ChebyshevTable

    def allocation_columns(self, q_measured):
        """(P_a, P_z): SX columns (8,) of the allocation at the measured coordinate."""
        values = self.allocation(q_measured)
        p_a = values[:N_PHASES]
        return p_a, (values[N_PHASES:] if values.shape[0] > N_PHASES else p_a)

    def realised_force(self, currents):
        """Function q ↦ Γ_true(p(q))[a, :]·currents (SX), folding the currents into the series once."""
        coef = ca.mtimes(ca.DM(self.realised.coefficients), currents)  # (degree + 1,)

        def force(q):
            basis = self.realised.basis(q)
            return ca.dot(ca.vertcat(*basis), coef)

        return force

    def to_dict(self) -> dict:
        return {
            "axis": self.axis,
            "range": [self.realised.low, self.realised.high],
            "degree": [self.allocation.degree, self.realised.degree],
            "error_estimate": [self.allocation.error_estimate, self.realised.error_estimate],
        }


@functools.lru_cache(maxsize=16)
def axis_force_map(config: Config, axis: str, table: SimulatedTable) -> AxisForceMap:
    """Tables of the allocation (`table.model_gamma`) and the realised force (`table.true_gamma`)
    along `axis`, with the other coordinates at the nominal pose of `config` (cached in memory, and
    on disk when `table.stored_for(config)`: `tables.cached_arrays`); Γ evaluated batched in compiled C.
    A table with ``force_maps`` (a sampled table, `sample_tables.SampleForceMaps`) has its own."""
    if table.force_maps is not None:
        return table.force_maps.axis_force_map(config, axis)
    a = AXES.index(axis)
    low, high = coordinate_range(config, axis)

    def poses(q: np.ndarray) -> np.ndarray:
        return np.stack([axis_pose(config, axis, float(x)) for x in q])

    def alloc(q: np.ndarray) -> np.ndarray:
        pinv = np.linalg.pinv(gamma_batch(table.gamma("model"), poses(q)))  # (n, 8, 6)
        return pinv[:, :, a] if a == 2 else np.concatenate([pinv[:, :, a], pinv[:, :, 2]], axis=1)

    def realised(q: np.ndarray) -> np.ndarray:
        return gamma_batch(table.gamma("true"), poses(q))[:, a, :]

    def build() -> dict[str, np.ndarray]:
        out = {}
        for name, fn in (("allocation", alloc), ("realised", realised)):
            table = chebyshev_table_batched(fn, low, high)
            out[name] = table.coefficients
            out[name + "_error"] = np.array(table.error_estimate)
        return out

    arrays = cached_arrays(f"axis_{axis}", config, build, use_disk=table.stored_for(config))
    tables = [
        ChebyshevTable(float(low), float(high), arrays[name], float(arrays[name + "_error"]))
        for name in ("allocation", "realised")
    ]
    return AxisForceMap(axis, *tables)


def sensor_noise(
    config: Config, n_samples: int, rng: np.random.Generator, axes: tuple[str, ...]
) -> np.ndarray:
    """Seeded white noise of the raw sensor samples, (len(axes), n_new, n_samples) [m, rad].

    n_new raw samples per controller sample reach the median window (`_kernels.new_raw_samples`);
    1σ from config.simulation.noise (position on x, y, z, angle on α, β, γ).
    """
    noise = config.simulation.noise
    n_new = new_raw_samples(noise.median_window, noise.oversampling)
    sigma = np.array([noise.position if a in ("x", "y", "z") else noise.angle for a in axes])
    return sigma[:, None, None] * rng.standard_normal((len(axes), n_new, n_samples))

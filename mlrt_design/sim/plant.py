"""The "true" table of a validation run (BRIEF §5): its force map, mass properties, noise.

The allocation uses the design model Γ_model(p) = `magnetics.wrench_matrix_function(config)`;
the true table realises Γ_true(p) = the same model with seeded magnetisation and winding
errors (`magnetics.Imperfections`, magnitudes config.simulation.mismatch), drawn once per
configuration: one physical table, the same in every run, so its ripple repeats every trial.

For the SISO experiments the mismatch is mapped onto the tracked axis a along the
trajectory p(q) (only q moves; the other coordinates sit at the nominal pose): the
allocation's minimum-norm currents I = Γ_model⁺(p̂)[:, a]·u + Γ_model⁺(p̂)[:, z]·m·g, and
the force the table feels along a, Γ_true(p)[a, :]·I. Both are smooth functions of one
coordinate, stored as Chebyshev interpolants (converged to 1e-7 relative: force errors of µN, far below the ripple) so the
per-sample loop evaluates them as short polynomials.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from mlrt_design.config import N_PHASES, Config
from mlrt_design.dynamics import AXES, axis_inertia
from mlrt_design.sim._kernels import ChebyshevTable, chebyshev_table_batched, new_raw_samples
from mlrt_design.sim.tables import cached_arrays, gamma_batch, magnetic_config

__all__ = [
    "AxisForceMap",
    "axis_force_map",
    "axis_pose",
    "coordinate_range",
    "model_wrench_function",
    "true_wrench_function",
    "true_config",
    "true_inertia",
    "sensor_noise",
]


def true_config(config: Config) -> Config:
    """`config` with the true mover's mass properties (config.simulation.mismatch.mass, .inertia)."""
    mm = config.simulation.mismatch
    mass = config.mass
    return config.replace(
        mass={
            "mass": mass.mass * (1.0 + mm.mass),
            "inertia_x": mass.inertia_x * (1.0 + mm.inertia),
            "inertia_y": mass.inertia_y * (1.0 + mm.inertia),
            "inertia_z": mass.inertia_z * (1.0 + mm.inertia),
        }
    )


def true_inertia(config: Config, axis: str) -> float:
    """θ of the true table's `axis` [kg or kg·m²] (the design's θ times 1 + mismatch)."""
    return axis_inertia(true_config(config), axis)


def model_wrench_function(config: Config) -> ca.Function:
    """Γ_model(pose): the allocation's force map (the design model), "pose" → "gamma" (6×8)."""
    return _model_gamma(magnetic_config(config))


@functools.lru_cache(maxsize=4)
def _model_gamma(config: Config) -> ca.Function:
    from mlrt_design.magnetics import wrench_matrix_function

    return wrench_matrix_function(config)


def _mismatch_is_zero(config: Config) -> bool:
    mm = config.simulation.mismatch
    return mm.remanence == 0.0 and mm.polarization_angle == 0.0 and mm.turns == 0.0


def true_wrench_function(config: Config) -> ca.Function:
    """Γ_true(pose): the force map of the simulated table, with the seeded imperfections."""
    return _true_gamma(magnetic_config(config))


def uses_default_gamma() -> bool:
    """Whether `model_wrench_function`/`true_wrench_function` are this module's own (tests may put
    a synthetic Γ in their place; tables built from those are not stored on disk)."""
    return model_wrench_function is _DEFAULT_FUNCTIONS[0] and true_wrench_function is _DEFAULT_FUNCTIONS[1]


@functools.lru_cache(maxsize=4)
def _true_gamma(config: Config) -> ca.Function:
    if _mismatch_is_zero(config):
        return _model_gamma(config)
    from mlrt_design.magnetics import Imperfections, wrench_matrix_function

    mm = config.simulation.mismatch
    rng = np.random.default_rng(np.random.SeedSequence([config.simulation.seed, 1]))
    imperfections = Imperfections.sample(
        config,
        rng,
        remanence=mm.remanence,
        polarization_angle=mm.polarization_angle,
        turns=mm.turns,
    )
    return wrench_matrix_function(config, imperfections=imperfections)


_DEFAULT_FUNCTIONS = (model_wrench_function, true_wrench_function)


def axis_pose(config: Config, axis: str, q: float) -> np.ndarray:
    """The pose (6,) of a SISO experiment on `axis` at coordinate q: nominal elsewhere."""
    pose = np.zeros(6)
    pose[2] = config.working_range.nominal_gap
    pose[AXES.index(axis)] = q
    return pose


def coordinate_range(config: Config, axis: str) -> tuple[float, float]:
    """Range of the force-map tables of `axis`: the working range plus half its width again."""
    wr = config.working_range
    if axis == "z":
        half = 0.5 * (wr.gap_max - wr.gap_min)
        return wr.gap_min - half, wr.gap_max + half
    if axis == "gamma":
        return -1.5 * wr.turn_max, 1.5 * wr.turn_max
    if axis in ("x", "y"):
        return -1.5 * wr.xy_max, 1.5 * wr.xy_max
    return -1.5 * wr.tilt_max, 1.5 * wr.tilt_max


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
def axis_force_map(config: Config, axis: str) -> AxisForceMap:
    """Tables of the allocation and the realised force along `axis` (cached per configuration, in
    memory and on disk: `tables.cached_arrays`); Γ evaluated batched in compiled C."""
    a = AXES.index(axis)
    low, high = coordinate_range(config, axis)

    def poses(q: np.ndarray) -> np.ndarray:
        return np.stack([axis_pose(config, axis, float(x)) for x in q])

    def alloc(q: np.ndarray) -> np.ndarray:
        pinv = np.linalg.pinv(gamma_batch(model_wrench_function(config), poses(q)))  # (n, 8, 6)
        return pinv[:, :, a] if a == 2 else np.concatenate([pinv[:, :, a], pinv[:, :, 2]], axis=1)

    def realised(q: np.ndarray) -> np.ndarray:
        return gamma_batch(true_wrench_function(config), poses(q))[:, a, :]

    def build() -> dict[str, np.ndarray]:
        out = {}
        for name, fn in (("allocation", alloc), ("realised", realised)):
            table = chebyshev_table_batched(fn, low, high)
            out[name] = table.coefficients
            out[name + "_error"] = np.array(table.error_estimate)
        return out

    arrays = cached_arrays(f"axis_{axis}", config, build, use_disk=uses_default_gamma())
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

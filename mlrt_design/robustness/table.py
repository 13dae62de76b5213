"""One built ("true") table of a Monte-Carlo study: its draw from `[tolerances]` and its Γ.

A sample draws, from its own generator and in a fixed order (so a row depends on the seed and
the index alone): the magnet and coil errors (`magnetics.Imperfections.sample`), the relative
errors of the mass and of I_x, I_y, I_z, the air-gap offset, the sensor-noise factor and the
extra computation latency. Γ_true is the field model of that ring (fitted from the geometry's
cached exact kernel: no new Magpylib solve) evaluated at a fixed set of poses.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from mlrt_design.config import Config
from mlrt_design.magnetics import Imperfections

__all__ = ["TableSample", "draw_table", "true_gamma_at"]


@dataclass(frozen=True)
class TableSample:
    """The sampled quantities of one built table (SI; relative errors dimensionless)."""

    imperfections: Imperfections
    """per-segment remanence factors and polarisation tilts [rad], per-coil turn errors [turns]"""
    mass_error: float
    """relative error of the mass [-]: m_true = m·(1 + mass_error)"""
    inertia_error: tuple[float, float, float]
    """relative errors of I_x, I_y, I_z [-]"""
    gap_offset: float
    """true air gap minus the measured one [m]"""
    noise_factor: float
    """factor on simulation.noise (position and angle) [-]"""
    latency: float
    """extra computation latency beyond the configured delay [s]"""

    def values(self) -> dict[str, float]:
        """The row's ``tol.*`` columns: the scalars, and RMS summaries of the per-part errors."""
        imp = self.imperfections
        return {
            "tol.remanence_rms": float(np.sqrt(np.mean((np.asarray(imp.remanence_factor) - 1.0) ** 2))),
            "tol.polarization_tilt_rms": float(np.sqrt(np.mean(np.asarray(imp.polarization_tilt) ** 2))),
            "tol.turns_rms": float(np.sqrt(np.mean(np.asarray(imp.turns) ** 2))),
            "tol.coil_offset_rms": float(
                0.0 if imp.coil_offset is None else np.sqrt(np.mean(np.asarray(imp.coil_offset) ** 2))
            ),
            "tol.mass": self.mass_error,
            "tol.inertia_x": self.inertia_error[0],
            "tol.inertia_y": self.inertia_error[1],
            "tol.inertia_z": self.inertia_error[2],
            "tol.gap_offset": self.gap_offset,
            "tol.sensor_noise": self.noise_factor,
            "tol.latency": self.latency,
        }

    def true_mass(self, config: Config) -> tuple[float, tuple[float, float, float]]:
        """(mass [kg], (I_x, I_y, I_z) [kg·m²]) of this table."""
        m = config.mass
        ix, iy, iz = self.inertia_error
        return m.mass * (1.0 + self.mass_error), (
            m.inertia_x * (1.0 + ix),
            m.inertia_y * (1.0 + iy),
            m.inertia_z * (1.0 + iz),
        )


def draw_table(config: Config, rng: np.random.Generator) -> TableSample:
    """Draw one built table from ``config.tolerances`` with `rng` (the sample's generator).

    Parameters
    ----------
    config : Config
        The nominal configuration; its ``tolerances`` give the spreads.
    rng : numpy.random.Generator
        The sample's own generator (`mlrt_design.study.Sample.rng`).

    Returns
    -------
    TableSample
    """
    tol = config.tolerances
    imperfections = Imperfections.sample(
        config,
        rng,
        remanence=tol.remanence,
        polarization_angle=tol.polarization_angle,
        turns=tol.turns,
        position=tol.coil_position,
    )
    mass = float(tol.mass * rng.standard_normal())
    inertia = tuple(float(x) for x in tol.inertia * rng.standard_normal(3))
    gap = float(tol.gap_offset * rng.standard_normal())
    noise = float(np.exp(tol.sensor_noise * rng.standard_normal()))
    latency = float(tol.latency_max * rng.random())
    # a relative error below −100 % is not a table; 10σ at the largest allowed spread (0.2) is −2
    mass, inertia = max(mass, -0.9), tuple(max(x, -0.9) for x in inertia)
    return TableSample(imperfections, mass, inertia, gap, noise, latency)


def true_gamma_at(config: Config, sample: TableSample, poses: np.ndarray, *, basis=None) -> np.ndarray:
    """Γ_true (N, 6, 8) [N/A, N·m/A] of the table `sample` at the measured `poses` (N, 6) [m, rad].

    The true pose is the measured one raised by ``sample.gap_offset``. With `basis` (a
    `magnetics.perturbation.GammaBasis` at these poses) by superposition, in about a
    millisecond; without, by the field model of that ring fitted from the geometry's cached
    kernel and its quadrature Γ (`magnetics.wrench_matrix_function`, seconds; the reference).
    """
    if basis is not None:
        from mlrt_design.magnetics.geometry import ideal_polarization_local

        return basis.gamma(
            sample.imperfections, ideal_polarization_local(config), (0.0, 0.0, sample.gap_offset)
        )
    from mlrt_design.magnetics import field, wrench
    from mlrt_design.magnetics.conditioning import evaluate_gamma

    true_poses = np.asarray(poses, dtype=float) + np.array([0.0, 0.0, sample.gap_offset, 0.0, 0.0, 0.0])
    # bypass the caches, so that a study does not hold every sample's Function and field model
    fn = wrench.wrench_matrix_function.__wrapped__(config, sample.imperfections)
    out = evaluate_gamma(fn, true_poses)
    field.field_model.cache_clear()
    return out

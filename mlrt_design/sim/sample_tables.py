"""Force-map tables of one sampled table (a Monte-Carlo sample), at the nominal tables' structure.

A sampled table's Γ_true differs from the configuration's by its own imperfections (~1 % of Γ).
Its tables are built at the structure of the configuration's own tables (`tables.pose_table`,
`plant.axis_force_map` of `truth.default_table`: moving axes, ranges, Chebyshev degree, affine
degree) instead of adaptively, so that every sample's tables have one shape (the loops take them
as numbers, `plan`), and from fewer evaluations of Γ_true:

- the realised force Γ_true(p(q))[a, :] of a single-axis map: at the nominal degree's Chebyshev
  points; error estimate the series' tail, as `_kernels.chebyshev_table_batched`;
- a pose table: the series at the nominal degree's tensor grid; the affine part (∂Γ/∂p_k of the
  regulated coordinates, central differences) at the Chebyshev points of the affine degree itself,
  where the reference computes it on the full grid and truncates it: the two differ by the
  aliasing of the truncated tail, of the size of that tail (`tables.AFFINE_TOLERANCE` of the
  affine part, ~1e-6 of Γ at the box's corners); error estimate at random poses of the box
  against Γ_true, as the reference's.

The allocation's tables (Γ_model, the nominal design model) are the configuration's own.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from mlrt_design.config import Config
from mlrt_design.dynamics import AXES
from mlrt_design.sim._kernels import chebyshev_at_degree
from mlrt_design.sim.plant import AxisForceMap, axis_force_map
from mlrt_design.sim.tables import (
    REGULATED_HALF_WIDTH,
    PoseTable,
    axis_pose,
    chebyshev_series,
    error_estimate,
    grid_poses,
    pose_table,
)
from mlrt_design.sim.truth import default_table

__all__ = ["SampleForceMaps", "pose_table_at"]


def pose_table_at(
    gamma_at: Callable[[np.ndarray], np.ndarray], nominal: PoseTable, rng: np.random.Generator
) -> PoseTable:
    """The `PoseTable` of Γ (`gamma_at`: poses (n, 6) → (n, 6, 8)) with the structure of `nominal`
    (module docstring)."""
    moving, regulated = nominal.moving, nominal.regulated
    m = len(moving)

    def vec(poses):
        return gamma_at(poses).transpose(0, 2, 1).reshape(-1, 48)  # column-major vec(Γ)

    base = grid_poses(moving, nominal.low, nominal.high, nominal.nominal, nominal.degree)
    low = grid_poses(moving, nominal.low, nominal.high, nominal.nominal, nominal.affine_degree)
    shifted = []
    for k in regulated:
        for sign in (1.0, -1.0):
            p = low.copy()
            p[:, k] += sign * REGULATED_HALF_WIDTH[k]
            shifted.append(p)
    values = vec(np.concatenate([base, *shifted]))
    n_base, n_low = len(base), len(low)
    coefficients = chebyshev_series(values[:n_base], m, nominal.degree)
    diffs = values[n_base:].reshape(len(regulated), 2, n_low, 48)
    slopes = np.stack(
        [(diffs[j, 0] - diffs[j, 1]) / (2.0 * REGULATED_HALF_WIDTH[k]) for j, k in enumerate(regulated)],
        axis=1,
    )  # (n_low, n_regulated, 48)
    affine = chebyshev_series(slopes, m, nominal.affine_degree)
    table = PoseTable(
        moving=moving,
        low=nominal.low,
        high=nominal.high,
        degree=nominal.degree,
        nominal=nominal.nominal,
        coefficients=coefficients,
        affine=affine,
        affine_degree=nominal.affine_degree,
        error_estimate=float("nan"),
    )
    # a-posteriori check against Γ at random poses of the box, as the configuration's tables have
    return dataclasses.replace(table, error_estimate=error_estimate(table, gamma_at, rng))


class SampleForceMaps:
    """The force-map tables of one sampled table, built on first use (module docstring):
    `tables.pose_table` and `plant.axis_force_map` take them from here for a
    `truth.SimulatedTable` that carries this object (``force_maps``).

    gamma_at: poses (n, 6) [m, rad] → Γ_true (n, 6, 8) [N/A, N·m/A] of the sampled table, batched.
    """

    def __init__(self, gamma_at: Callable[[np.ndarray], np.ndarray]):
        self.gamma_at = gamma_at
        self._built: dict = {}

    def pose_table(self, config: Config, which: str, moving: tuple[str, ...]) -> PoseTable:
        """Γ_true's (`which` = "true") `PoseTable` with Chebyshev coordinates `moving`, or the
        configuration's own Γ_model's ("model")."""
        nominal = pose_table(config, which, moving, default_table(config))
        if which == "model":
            return nominal
        key = ("pose", config, moving)
        if key not in self._built:
            idx = tuple(AXES.index(a) for a in moving)
            rng = np.random.default_rng(np.random.SeedSequence([config.simulation.seed, 3, *idx]))
            self._built[key] = pose_table_at(self.gamma_at, nominal, rng)
        return self._built[key]

    def axis_force_map(self, config: Config, axis: str) -> AxisForceMap:
        """The single-axis map of `axis`: the configuration's allocation, this table's realised force."""
        key = ("axis", config, axis)
        if key not in self._built:
            nominal = axis_force_map(config, axis, default_table(config))
            a = AXES.index(axis)

            def realised(q: np.ndarray) -> np.ndarray:
                return self.gamma_at(np.stack([axis_pose(config, axis, float(x)) for x in q]))[:, a, :]

            low, high, degree = nominal.realised.low, nominal.realised.high, nominal.realised.degree
            self._built[key] = AxisForceMap(
                axis, nominal.allocation, chebyshev_at_degree(realised, low, high, degree)
            )
        return self._built[key]

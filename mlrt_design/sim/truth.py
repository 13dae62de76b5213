"""The simulated ("true") table of a validation run: its force maps and mass properties.

The allocation uses the design model Γ_model(p) = `magnetics.wrench_matrix_function(config)`
(Eq. 1–6); the simulated table realises Γ_true(p), the same model with seeded magnetisation
and winding errors (`magnetics.Imperfections`, magnitudes config.simulation.mismatch) drawn once
per configuration — one physical table, the same in every run, so its ripple repeats every
trial — and moves with the mass properties of config.mass times 1 + mismatch.mass / .inertia.

`SimulatedTable` holds those parts. `default_table(config)` is the one the configuration
describes; a caller (a Monte-Carlo sample, a test with a synthetic Γ) passes its own to
`build_plan(..., table=...)` instead.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import casadi as ca

from mlrt_design.config import Config
from mlrt_design.errors import MlrtInputError

__all__ = [
    "SimulatedTable",
    "default_table",
    "model_wrench_function",
    "true_wrench_function",
    "true_config",
    "magnetic_config",
]


@dataclass(frozen=True)
class SimulatedTable:
    """Force maps and mass properties of the simulated table.

    Tables built from Γs given here are not stored on disk (`store`): the disk key is the
    configuration's.

    Attributes
    ----------
    mass : float
        The simulated mover's mass [kg].
    inertia : tuple[float, float, float]
        The simulated mover's (I_x, I_y, I_z) [kg·m²].
    model_gamma : casadi.Function or None
        "pose" (6) → "gamma" (6×8) [N/A, N·m/A] of the allocation's model; None: Γ_model of
        `magnetics`.
    true_gamma : casadi.Function or None
        The same of the simulated table; None: the seeded Γ_true of `magnetics`.
    magnetics : Config or None
        The magnetic part of a configuration (`magnetic_config`) whose Γ_model and Γ_true
        stand in for the Functions not given, built on first use only, so that a run whose
        interpolation tables are on disk never builds the field model.
    force_maps : object or None
        A sampled table's own force-map tables (`sample_tables.SampleForceMaps`: the
        configuration's structure, this table's numbers); `tables.pose_table` and
        `plant.axis_force_map` take them from it. None: built from the Γs.
    """

    mass: float
    inertia: tuple[float, float, float]
    model_gamma: ca.Function | None = None
    true_gamma: ca.Function | None = None
    magnetics: Config | None = None
    force_maps: Any = None

    @property
    def store(self) -> bool:
        """Whether tables of this table's Γ may be stored on disk under the configuration's key."""
        return self.model_gamma is None and self.true_gamma is None and self.force_maps is None

    def stored_for(self, config: Config) -> bool:
        """Whether a run of `config` may read and write this table's force-map tables under
        `config`'s key (shipped or on disk): only when its Γs are `config`'s own, i.e. not given
        as Functions and built from `config`'s magnetic part (another seed or geometry would
        otherwise be stored under, or read from, `config`'s key)."""
        return self.store and self.magnetics is not None and self.magnetics == magnetic_config(config)

    def gamma(self, which: str) -> ca.Function:
        """Γ_model (`which` = "model") or Γ_true ("true")."""
        given = self.model_gamma if which == "model" else self.true_gamma
        if given is not None:
            return given
        if self.magnetics is None:
            raise MlrtInputError(
                f"`SimulatedTable.{which}_gamma` must be a Function when `magnetics` is None; got None"
            )
        return _model_gamma(self.magnetics) if which == "model" else _true_gamma(self.magnetics)

    def mass_config(self, config: Config) -> Config:
        """`config` with this table's mass properties (what the rigid body and θ_true read)."""
        ix, iy, iz = self.inertia
        return config.replace(mass={"mass": self.mass, "inertia_x": ix, "inertia_y": iy, "inertia_z": iz})


def magnetic_config(config: Config) -> Config:
    """The part of `config` the force maps depend on: geometry, quadrature, working range, and the
    true table's imperfections (simulation.seed, simulation.mismatch); defaults elsewhere.

    Runs that differ only in controller, noise or scenario settings share one Γ and one table.
    """
    d = config.to_dict()
    return Config().replace(
        magnets=d["magnets"],
        coils=d["coils"],
        quadrature=d["quadrature"],
        working_range=d["working_range"],
        simulation={"seed": d["simulation"]["seed"], "mismatch": d["simulation"]["mismatch"]},
    )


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


def model_wrench_function(config: Config) -> ca.Function:
    """Γ_model(pose): the allocation's force map (the design model), "pose" → "gamma" (6×8)."""
    return _model_gamma(magnetic_config(config))


def true_wrench_function(config: Config) -> ca.Function:
    """Γ_true(pose): the force map of the simulated table, with the seeded imperfections."""
    return _true_gamma(magnetic_config(config))


def default_table(
    config: Config, *, model_gamma: ca.Function | None = None, true_gamma: ca.Function | None = None
) -> SimulatedTable:
    """The simulated table `config` describes (mismatched mass properties; Γ_model and the seeded
    Γ_true of its magnetic part), or with `model_gamma`/`true_gamma` in place of those Γs."""
    if model_gamma is None and true_gamma is None:
        return _configured_table(config)
    return _table(config, model_gamma, true_gamma)


@functools.lru_cache(maxsize=16)
def _configured_table(config: Config) -> SimulatedTable:
    """`default_table(config)`, cached: every run of a configuration asks for it."""
    return _table(config, None, None)


def _table(config: Config, model_gamma: ca.Function | None, true_gamma: ca.Function | None) -> SimulatedTable:
    truth = true_config(config).mass
    return SimulatedTable(
        truth.mass,
        (truth.inertia_x, truth.inertia_y, truth.inertia_z),
        model_gamma,
        true_gamma,
        magnetic_config(config),
    )


@functools.lru_cache(maxsize=4)
def _model_gamma(config: Config) -> ca.Function:
    from mlrt_design.magnetics import wrench_matrix_function

    return wrench_matrix_function(config)


@functools.lru_cache(maxsize=4)
def _true_gamma(config: Config) -> ca.Function:
    from mlrt_design.magnetics import simulated_table_imperfections, wrench_matrix_function

    # the seeded draw lives in magnetics, beside the shipped field model of the default true table
    imperfections = simulated_table_imperfections(config)
    if imperfections is None:
        return _model_gamma(config)
    return wrench_matrix_function(config, imperfections=imperfections)

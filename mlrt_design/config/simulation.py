"""Time-domain validation settings: the true plant's mismatch, noise, scenarios (BRIEF §4–5)."""

from __future__ import annotations

from dataclasses import dataclass

from mlrt_design import _validate as v


@dataclass(frozen=True)
class SimulationSettings:
    """How the simulated ("true") table differs from the design model, and run settings."""

    seed: int = 20220611
    """seed of every random element of a run (noise, mismatch, foam force) [-]"""
    n_trials: int = 12
    """trials of the repeated trajectory per run (12 × 2 s = 24 s) [-]"""

    def __post_init__(self):
        v.positive_int("simulation.seed", self.seed, minimum=0)
        v.positive_int("simulation.n_trials", self.n_trials)

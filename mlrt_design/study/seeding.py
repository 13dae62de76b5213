"""Per-sample random streams that depend on the sample's index only.

Sample `index` of a study with seed `seed` draws from
``numpy.random.SeedSequence(seed, spawn_key=(index,))``, which is the same sequence as
``numpy.random.SeedSequence(seed).spawn(n)[index]`` (NumPy's spawn gives child `i` the spawn key
``(i,)``), without creating the `n` children up front. So a sample's draws, and hence its row,
never depend on how many workers ran the study, in which order, or in which chunk.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = ["Sample", "sample_rng", "sample_seed_sequence"]


def sample_seed_sequence(seed: int, index: int) -> np.random.SeedSequence:
    """The seed sequence of sample `index`: child `index` of ``SeedSequence(seed)``.

    Parameters
    ----------
    seed : int
        The study's seed (a non-negative integer).
    index : int
        The sample's index, 0 ≤ index.

    Returns
    -------
    numpy.random.SeedSequence
        Equal in state to ``SeedSequence(seed).spawn(index + 1)[index]``.
    """
    return np.random.SeedSequence(seed, spawn_key=(index,))


def sample_rng(seed: int, index: int) -> np.random.Generator:
    """A fresh PCG64 generator for sample `index` of a study seeded with `seed`."""
    return np.random.default_rng(sample_seed_sequence(seed, index))


@dataclass(frozen=True)
class Sample:
    """What a task receives besides the plan: the sample's index, the study's seed, its point.

    `point` is the sweep point (a dict of configuration keys → values) or None for a
    Monte-Carlo sample. `rng` is a fresh generator on every access, so a task that reads it
    twice gets the same stream twice (draw everything from one `rng` object).
    """

    index: int
    seed: int
    point: dict[str, Any] | None = None

    @property
    def rng(self) -> np.random.Generator:
        """The sample's own generator (`sample_rng(seed, index)`)."""
        return sample_rng(self.seed, self.index)

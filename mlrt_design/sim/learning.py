"""Learning laws between trials: the part of a run plan that turns a trial's data into the next ILC input.

A learning law is any object with ``update(u_prev, e_prev) -> u_next`` on arrays of shape
(n_axes, N): the ILC input of the trial just run and its measured tracking error r − y [m, rad],
N samples of one trial. `run_plan` calls it after every completed trial of a controller with
learning (M3, M4); `build_plan` puts in `Eq18Learning`, the publication's law. Another law
(norm-optimal, constrained) replaces it with ``dataclasses.replace(plan, learning=law)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from mlrt_design.config import Config
from mlrt_design.sim.controllers import ilc_next

__all__ = ["LearningLaw", "Eq18Learning"]


class LearningLaw(Protocol):
    """What `run_plan` needs of a learning law."""

    def update(self, u_prev: np.ndarray, e_prev: np.ndarray) -> np.ndarray:
        """The next trial's ILC input (n_axes, N) [m, rad] from the last trial's input and error."""
        ...


@dataclass(frozen=True)
class Eq18Learning:
    """u_ILC,k = Q·(u_ILC,k−1 + G_ILC·e_k−1) (Eq. 18), the filter of config.ilc (`controllers.ilc_next`)."""

    config: Config

    def update(self, u_prev: np.ndarray, e_prev: np.ndarray) -> np.ndarray:
        u_prev, e_prev = np.asarray(u_prev, dtype=float), np.asarray(e_prev, dtype=float)
        if u_prev.shape[0] == 1:  # one axis: the 1-D operator (bit-identical to the design check's)
            return ilc_next(u_prev[0], e_prev[0], self.config)[None, :]
        return ilc_next(u_prev, e_prev, self.config)

"""Learning laws between trials: the part of a run plan that turns a trial's data into the next ILC input.

A learning law is any object with ``update(u_prev, e_prev) -> u_next`` on arrays of shape
(n_axes, N): the ILC input of the trial just run and its measured tracking error r − y [m, rad],
N samples of one trial. `run_plan` calls it after every completed trial of a controller with
learning (M3, M4). A law with ``uses_command = True`` is called
``update(u_prev, e_prev, command=...)`` with the trial's controller command (n_axes, N) [N, N·m]
as well (the constrained law predicts the next command from it).

`learning_law(config, axes, n)` builds the configured law (config.ilc.law) once per plan, for
single-axis and coupled runs alike (in the coupled circle each axis learns on its own N_r: the
allocation decouples the axes):

- "pd": `Eq18Learning`, u_k = Q·(u_{k−1} + G_ILC·e_{k−1}) (Eq. 18), its DFT-bin gains resolved once;
- "norm-optimal": `NormOptimalLearning`, one `design.lifted_laws.NormOptimalLaw` per axis;
- "constrained": `ConstrainedLearning`, one `design.constrained_ilc.ConstrainedLaw` per axis, with the
  axis's command range from the allocation at the nominal pose (`command_bounds`).

Another law replaces it with ``dataclasses.replace(plan, learning=law)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.design.constrained_ilc import ConstrainedLaw
from mlrt_design.design.ilc import g_ilc_response, q_response
from mlrt_design.design.lifted_laws import NormOptimalLaw, lifted_loop, norm_optimal_law
from mlrt_design.dynamics import AXES

__all__ = [
    "LearningLaw",
    "Eq18Learning",
    "NormOptimalLearning",
    "ConstrainedLearning",
    "learning_law",
    "command_bounds",
]


class LearningLaw(Protocol):
    """What `run_plan` needs of a learning law."""

    def update(self, u_prev: np.ndarray, e_prev: np.ndarray) -> np.ndarray:
        """The next trial's ILC input (n_axes, N) [m, rad] from the last trial's input and error."""
        ...


@dataclass(frozen=True, eq=False)
class Eq18Learning:
    """u_ILC,k = Q·(u_ILC,k−1 + G_ILC·e_k−1) (Eq. 18) on N-sample trials, periodic edges.

    q, g: the effective Q and G_ILC (lead included) at the N-point rfft bins, resolved once from
    config.ilc (`from_config`); the same operator as `design.ilc_update`, bit for bit.
    """

    q: np.ndarray
    g: np.ndarray
    n: int

    @classmethod
    def from_config(cls, config: Config, n: int) -> Eq18Learning:
        """The law of config.ilc for trials of `n` samples at config.actuation.sample_rate."""
        v.positive_int("n", n, minimum=2)
        f = np.fft.rfftfreq(n, d=config.actuation.sample_time)
        return cls(q_response(config, f), g_ilc_response(config, f), int(n))

    def update(self, u_prev: np.ndarray, e_prev: np.ndarray) -> np.ndarray:
        u = np.asarray(u_prev, dtype=float)
        e = np.asarray(e_prev, dtype=float)
        spec = self.q * (np.fft.rfft(u, axis=-1) + self.g * np.fft.rfft(e, axis=-1))
        return np.fft.irfft(spec, n=self.n, axis=-1)


@dataclass(frozen=True, eq=False)
class NormOptimalLearning:
    """Norm-optimal ILC, one lifted law per axis (`design.lifted_laws`, closed form there)."""

    laws: tuple[NormOptimalLaw, ...]

    def update(self, u_prev: np.ndarray, e_prev: np.ndarray) -> np.ndarray:
        u, e = np.asarray(u_prev, dtype=float), np.asarray(e_prev, dtype=float)
        return np.array([law.update(u[i], e[i]) for i, law in enumerate(self.laws)])


@dataclass(frozen=True, eq=False)
class ConstrainedLearning:
    """Constrained ILC: per axis the norm-optimal step, or the QP keeping the command in bounds."""

    laws: tuple[ConstrainedLaw, ...]
    uses_command: bool = True

    def update(self, u_prev: np.ndarray, e_prev: np.ndarray, command: np.ndarray) -> np.ndarray:
        u, e = np.asarray(u_prev, dtype=float), np.asarray(e_prev, dtype=float)
        c = np.asarray(command, dtype=float)
        return np.array([law.update(u[i], e[i], c[i]) for i, law in enumerate(self.laws)])


def command_bounds(config: Config, axes: tuple[str, ...], table=None) -> np.ndarray:
    """(n_axes, 2) [N or N·m]: the command range of each axis the ±current_limit amplifiers give.

    At the nominal pose, with the allocation's minimum-norm currents I = P_z·hold + P_a·u (Eq. 6,
    Γ_model of `table`, default `truth.default_table(config)`; hold the weight the allocation holds,
    `siso.hold_force`), the u with every phase within ±actuation.current_limit, times
    config.ilc.constrained.command_fraction.
    """
    from mlrt_design.sim.siso import hold_force
    from mlrt_design.sim.tables import axis_pose, gamma_batch
    from mlrt_design.sim.truth import default_table

    table = default_table(config) if table is None else table
    pose = axis_pose(config, "z", config.working_range.nominal_gap)
    p = np.linalg.pinv(gamma_batch(table.gamma("model"), pose[None])[0])  # (8, 6)
    limit = config.actuation.current_limit
    out = []
    for a in axes:
        col, hold = p[:, AXES.index(a)], p[:, 2] * hold_force(config, a)
        ok = np.abs(col) > 1e-12
        ends = np.sort(np.stack([(limit - hold[ok]) / col[ok], (-limit - hold[ok]) / col[ok]]), axis=0)
        out.append([np.max(ends[0]), np.min(ends[1])])
    return config.ilc.constrained.command_fraction * np.array(out)


def learning_law(
    config: Config, axes: tuple[str, ...], n: int, *, observer: bool = False, table=None
) -> LearningLaw:
    """The configured learning law (config.ilc.law) for `axes` and n-sample trials, resolved once.

    Parameters
    ----------
    config : Config
        config.ilc: the law and its parameters; the design model its lifted laws are built on.
    axes : tuple of str
        The plan's axes, in its order (one axis, or `dynamics.AXES` for the coupled table).
    n : int
        Samples of one trial.
    observer : bool, default False
        The loop has the disturbance observer (M4): the lifted laws use its N_r.
    table : SimulatedTable, optional
        The constrained law's allocation (`command_bounds`); default `truth.default_table(config)`.

    Returns
    -------
    LearningLaw
        `Eq18Learning`, `NormOptimalLearning` or `ConstrainedLearning`.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 17-18.
    """
    v.positive_int("n", n, minimum=2)
    for a in axes:
        v.one_of("axes", a, AXES)
    law = config.ilc.law
    if law == "pd":
        return Eq18Learning.from_config(config, n)
    laws = tuple(norm_optimal_law(config, a, n, observer=observer) for a in axes)
    if law == "norm-optimal":
        return NormOptimalLearning(laws)
    c = config.ilc.constrained
    bounds = command_bounds(config, axes, table)
    return ConstrainedLearning(
        tuple(
            ConstrainedLaw(
                laws[i],
                lifted_loop(config, a, n, observer=observer, output="u"),
                float(bounds[i, 0]),
                float(bounds[i, 1]),
                c.knot_spacing,
                c.violation_weight,
                c.solver,
            )
            for i, a in enumerate(axes)
        )
    )

"""Learning laws between trials: the part of a run plan that turns a trial's data into the next ILC input.

A learning law's per-trial update is any object with ``update(u_prev, e_prev) -> u_next`` on
arrays of shape (n_axes, N): the ILC input of the trial just run and its measured tracking error
r − y [m, rad], N samples of one trial. `run_plan` calls it after every completed trial of a
controller with learning (M3, M4). One with ``uses_command = True`` is called
``update(u_prev, e_prev, command=...)`` with the trial's controller command (n_axes, N) [N, N·m]
as well (the constrained law predicts the next command from it).

`learning_law(config, axes, n)` builds the configured law (config.ilc.law) once per plan from
the registry of `mlrt_design.design.laws` (its `trial_update`), for single-axis and coupled runs
alike (in the coupled circle each axis learns on its own N_r: the allocation decouples the axes).
A law that uses the command gets the axes' command range from the allocation at the nominal
pose (`command_bounds`). The built-in updates (`Eq18Learning`, `NormOptimalLearning`,
`ConstrainedLearning`) are defined there and re-exported here.

Another law replaces it with ``dataclasses.replace(plan, learning=law)``.
"""

from __future__ import annotations

import numpy as np

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.design.laws import (
    ConstrainedLearning,
    Eq18Learning,
    NormOptimalLearning,
    get_law,
)
from mlrt_design.design.laws import TrialUpdate as LearningLaw
from mlrt_design.dynamics import AXES

__all__ = [
    "LearningLaw",
    "Eq18Learning",
    "NormOptimalLearning",
    "ConstrainedLearning",
    "learning_law",
    "command_bounds",
]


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
        The allocation of a law that uses the command (`command_bounds`); default
        `truth.default_table(config)`.

    Returns
    -------
    LearningLaw
        The registered law's `trial_update` (`Eq18Learning`, `NormOptimalLearning`,
        `ConstrainedLearning` for the built-in ones).

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 3, Eq. 17-18.
    """
    v.positive_int("n", n, minimum=2)
    for a in axes:
        v.one_of("axes", a, AXES)
    law = get_law(config.ilc.law)
    bounds = command_bounds(config, axes, table) if law.uses_command else None
    return law.trial_update(config, axes, n, observer=observer, command_bounds=bounds)

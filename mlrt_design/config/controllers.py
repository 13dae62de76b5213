"""The publication's four controllers M1–M4 (Sect. 3 and 4) as data: which LPIDDC terms each has.

The terms themselves (PID, disturbance observer, ILC) are built in `mlrt_design.design` and
stepped in `mlrt_design.sim.controllers`; this table is what a command line or a data set
validates a controller's name against without importing either.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from mlrt_design._validate import fail, one_of
from mlrt_design.config.experiments import experiment_names

__all__ = ["CONTROLLERS", "CONTROLLER_NAMES", "ControllerSpec", "check_runs"]


@dataclass(frozen=True)
class ControllerSpec:
    """Which terms of LPIDDC are on: the PID always, the DC (observer) and the ILC optionally."""

    name: str
    label: str
    dc: bool
    ilc: bool


#: The publication's four controllers (same parameters, switched terms).
CONTROLLERS: dict[str, ControllerSpec] = {
    "M1": ControllerSpec("M1", "PID", dc=False, ilc=False),
    "M2": ControllerSpec("M2", "PIDDC", dc=True, ilc=False),
    "M3": ControllerSpec("M3", "LPID", dc=False, ilc=True),
    "M4": ControllerSpec("M4", "LPIDDC", dc=True, ilc=True),
}
CONTROLLER_NAMES: tuple[str, ...] = tuple(CONTROLLERS)


def check_runs(experiments: Sequence[str], controllers: Sequence[str]) -> None:
    """The experiments and the controllers that run them, as a study asks for them: each a
    registered name (`config.experiments.experiment_names`, `CONTROLLER_NAMES`), and at least one
    controller when there are experiments; `MlrtInputError` naming `experiments` or
    `controllers` otherwise."""
    for name in experiments:
        one_of("experiments", name, experiment_names())
    for name in controllers:
        one_of("controllers", name, CONTROLLER_NAMES)
    if not controllers and experiments:
        fail("controllers", "at least one controller when experiments are asked for", list(controllers))

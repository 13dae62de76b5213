"""The publication's four controllers M1–M4 (Sect. 3 and 4) as data: which LPIDDC terms each has.

The terms themselves (PID, disturbance observer, ILC) are built in `mlrt_design.design` and
stepped in `mlrt_design.sim.controllers`; this table is what a command line or a data set
validates a controller's name against without importing either.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["CONTROLLERS", "CONTROLLER_NAMES", "ControllerSpec"]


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

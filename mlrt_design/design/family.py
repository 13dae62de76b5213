"""The plant family over which a learning law must converge (robust monotonic convergence).

A learning law designed on the nominal loop meets, on the table, a loop that differs from it.
The family spans the differences the design model knows to be uncertain:

- θ (mass or inertia of the axis) scaled by 1 − r, 1 and 1 + r, r = ``config.ilc.plant_range``
  (default ±30 %); the controller stays the one designed for the nominal θ;
- the configured computation delay and one more sample of it
  (``actuation.computation_delay_samples + 1``);
- the loop without and with the disturbance observer (M3 and M4 run the same learning law);
- the running median's measurement lag, which every sampled loop of the design already holds
  (`mlrt_design.design.sampling.measurement_lag`).

That is 3 × 2 × 2 = 12 members (``IlcSettings`` keeps 0 < r < 1).
A member carries its own `Config` (the extra delay is a configuration change), so every
existing analysis (`reference_response`, `learning_factor`, `lifted_operator`) runs on it as is.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.design.convergence import reference_response
from mlrt_design.dynamics import AXES

__all__ = ["FamilyMember", "plant_family", "member_reference_response", "NOMINAL"]

NOMINAL = "nominal"
"""name of the family's nominal member (θ × 1, configured delay, no observer)"""


@dataclass(frozen=True)
class FamilyMember:
    """One loop of the robustness family.

    Attributes
    ----------
    name : str
        Readable label, e.g. ``"θ×0.70, delay+1, DOB"``.
    config : Config
        The member's configuration (the input one, or with one more sample of computation
        delay).
    theta_scale : float
        Factor on the axis's θ [-].
    observer : bool
        Whether the loop holds the disturbance observer.
    extra_delay : int
        Computation delay added to the configured one [samples].
    """

    name: str
    config: Config
    theta_scale: float
    observer: bool
    extra_delay: int = 0

    def reference_response(self, axis: str, frequencies_hz) -> np.ndarray:
        """N_r of this member's sampled loop at `frequencies_hz` [Hz] (complex)."""
        return member_reference_response(self, axis, frequencies_hz)


def _label(theta_scale: float, extra_delay: int, observer: bool) -> str:
    if theta_scale == 1.0 and extra_delay == 0 and not observer:
        return NOMINAL
    parts = [f"θ×{theta_scale:.2f}"]
    if extra_delay:
        parts.append(f"delay+{extra_delay}")
    parts.append("DOB" if observer else "PID")
    return ", ".join(parts)


@functools.lru_cache(maxsize=16)
def _family(config: Config) -> tuple[FamilyMember, ...]:
    r = config.ilc.plant_range
    delayed = config.replace(
        actuation={"computation_delay_samples": config.actuation.computation_delay_samples + 1}
    )
    members = []
    for extra, cfg in ((0, config), (1, delayed)):
        for observer in (False, True):
            for scale in (1.0, 1.0 - r, 1.0 + r):
                members.append(FamilyMember(_label(scale, extra, observer), cfg, scale, observer, extra))
    return tuple(members)


def plant_family(config: Config, axis: str) -> tuple[FamilyMember, ...]:
    """The robustness family of `axis`'s loop for `config` (module docstring), nominal first.

    Parameters
    ----------
    config : Config
        The design; ``config.ilc.plant_range`` sets the θ range.
    axis : str
        One of `mlrt_design.dynamics.AXES` (the family is the same for every axis; the axis
        selects θ when a member is analysed).

    Returns
    -------
    tuple of FamilyMember
        12 members: θ × (1, 1 − r, 1 + r), delay + (0, 1), without/with the observer.
    """
    v.one_of("axis", axis, AXES)
    return _family(config)


def member_reference_response(member: FamilyMember, axis: str, frequencies_hz) -> np.ndarray:
    """N_r (reference → position) of `member`'s sampled loop at `frequencies_hz` [Hz] (complex),
    with the median-filter lag of its configuration."""
    return reference_response(
        member.config,
        axis,
        frequencies_hz,
        sampled=True,
        observer=member.observer,
        theta_scale=member.theta_scale,
    )

"""Group the axes whose designs are the same loop, so the report draws each loop once.

With the default tuning every axis's gains are its θ times one normalised PID, so the loop
gain L = C·G, the sensitivities and the ILC learning factor are identical on all six axes
(`design.rescaled_design`). The report then shows one Bode/Nyquist/sensitivity/learning
figure for the group and says which axes it stands for; axes whose loops differ (another
tuning, a different plant) get their own figures. Identity is tested on the numbers, not
assumed.
"""

from __future__ import annotations

import numpy as np

__all__ = ["axis_groups", "dob_groups"]

#: relative agreement for "the same loop" (rescaled designs agree to rounding, ~1e-15)
_RTOL = 1e-9


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    a, b = np.asarray(a), np.asarray(b)
    if a.shape != b.shape:
        return False
    fa, fb = np.isfinite(a), np.isfinite(b)
    return bool(np.array_equal(fa, fb) and np.allclose(a[fa], b[fb], rtol=_RTOL, atol=0.0))


def _group(designs: dict, key) -> list[list[str]]:
    groups: list[list[str]] = []
    for axis, design in designs.items():
        for group in groups:
            if key(designs[group[0]], design):
                group.append(axis)
                break
        else:
            groups.append([axis])
    return groups


def axis_groups(designs: dict) -> list[list[str]]:
    """Axes (in order) grouped by identical PID loop and ILC learning factor (dimensionless)."""

    def same(a, b) -> bool:
        return (
            a.pid.discretization == b.pid.discretization
            and _same(a.pid.loop_continuous, b.pid.loop_continuous)
            and _same(a.pid.loop_sampled, b.pid.loop_sampled)
            and _same(a.ilc.factor_sampled, b.ilc.factor_sampled)
            and _same(a.ilc.factor_sampled_dob, b.ilc.factor_sampled_dob)
        )

    return _group(designs, same)


def dob_groups(designs: dict) -> list[list[str]]:
    """Axes grouped by identical observer curves (dimensional: they scale with θ)."""

    def same(a, b) -> bool:
        return (
            _same(a.dob.rejection_dob, b.dob.rejection_dob)
            and _same(a.dob.rejection_pid, b.dob.rejection_pid)
            and _same(a.dob.noise_dob, b.dob.noise_dob)
        )

    return _group(designs, same)

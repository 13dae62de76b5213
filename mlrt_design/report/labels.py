"""Display names the report's sections share: axis symbols and the SI units of an axis."""

from __future__ import annotations

__all__ = ["AXIS_LABELS", "axes_label", "axis_units"]

AXIS_LABELS = {"x": "x", "y": "y", "z": "z", "alpha": "α", "beta": "β", "gamma": "γ"}


def axes_label(group: list[str]) -> str:
    """ "x, y, z" for a group of axes."""
    return ", ".join(AXIS_LABELS.get(a, a) for a in group)


def axis_units(axis: str) -> tuple[str, str, str]:
    """(position unit, force unit, inertia unit) of an axis: translations m, N, kg; turns rad, N·m, kg·m²."""
    return ("m", "N", "kg") if axis in ("x", "y", "z") else ("rad", "N·m", "kg·m²")

"""Rigid-body dynamics of the mover (Eq. 5) and the per-axis plants (Eq. 7–8)."""

from mlrt_design.dynamics.axes import AXES, AXIS_UNITS, axis_inertia, axis_plant

__all__ = ["AXES", "AXIS_UNITS", "axis_inertia", "axis_plant"]

"""Per-axis SISO plants after decoupling (Eq. 7–8): θ·Ẍ = u + f_d."""

from __future__ import annotations

import control as ct

from mlrt_design._validate import one_of
from mlrt_design.config import Config

#: The six pose coordinates, in pose order (x, y, z, α, β, γ).
AXES: tuple[str, ...] = ("x", "y", "z", "alpha", "beta", "gamma")
#: SI unit of each axis's position.
AXIS_UNITS: dict[str, str] = {"x": "m", "y": "m", "z": "m", "alpha": "rad", "beta": "rad", "gamma": "rad"}


def axis_inertia(config: Config, axis: str) -> float:
    """θ of an axis: the mass for x, y, z, the moment of inertia for α, β, γ.

    Parameters
    ----------
    config : Config
        The mass properties (``config.mass``).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.

    Returns
    -------
    theta : float
        [kg] or [kg·m²].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Eq. 7–8.
    """
    one_of("axis", axis, AXES)
    mass = config.mass
    return {
        "x": mass.mass,
        "y": mass.mass,
        "z": mass.mass,
        "alpha": mass.inertia_x,
        "beta": mass.inertia_y,
        "gamma": mass.inertia_z,
    }[axis]


def axis_plant(config: Config, axis: str) -> ct.TransferFunction:
    """The decoupled SISO plant of an axis, G(s) = 1/(θ·s²).

    Parameters
    ----------
    config : Config
        The mass properties (``config.mass``).
    axis : {"x", "y", "z", "alpha", "beta", "gamma"}
        The axis.

    Returns
    -------
    plant : control.TransferFunction
        Commanded force [N] or torque [N·m] to position [m] or angle [rad].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Eq. 7–8 (θ·Ẍ = u + f_d).
    """
    theta = axis_inertia(config, axis)
    return ct.tf([1.0], [theta, 0.0, 0.0], name=f"plant_{axis}", inputs="u", outputs="y")

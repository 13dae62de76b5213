"""6-DOF rigid-body dynamics of the mover driven by the current–wrench map Γ(p) (Eq. 5).

State (12): the pose p = (x, y, z, α, β, γ) and its time derivative ṗ — the rates of the
pose coordinates themselves (ẋ, ẏ, ż, α̇, β̇, γ̇), not body rates, so that the measured
pose and its numerical derivative are the state the controllers see.

Two rotational models (keyword ``rotation``):

- ``"rigid"`` (default): the exact rigid body. With R = Rz(γ)·Ry(β)·Rx(α) (docs/assumptions.rst, "Frames and pose"),
  the body angular velocity is ω_b = E(α, β)·η̇, η = (α, β, γ); Euler's equations in the
  mover frame, I_b·ω̇_b + ω_b × (I_b·ω_b) = Rᵀ·T, are mapped back to the angle
  accelerations η̈ = E⁻¹·(ω̇_b − Ė·η̇). This keeps the gyroscopic terms, the Euler-rate
  (Coriolis) terms and the frame rotation by the table's turn γ (a stator-frame torque
  T_x acts about the mover's x axis only at γ = 0).
- ``"eq5"``: the publication's small-angle form, diag(I_x, I_y, I_z)·η̈ = T.

Translation is m·(ẍ, ÿ, z̈) = F − (0, 0, m·g) in both models. Assumption (the publication gives
no centre of mass): the centre of mass is the pose origin and the mover's principal axes
are the mover frame's axes, so forces and torques about the pose origin (as Γ gives them)
do not couple translation and rotation; Eq. 5 makes the same assumption.
"""

from __future__ import annotations

import functools
from typing import Literal

import casadi as ca
import numpy as np

from mlrt_design import _validate as v
from mlrt_design.config import N_PHASES, Config
from mlrt_design.dynamics.axes import AXES
from mlrt_design.errors import MlrtInputError

__all__ = [
    "STATE_NAMES",
    "CURRENT_NAMES",
    "WRENCH_NAMES",
    "EXTERNAL_WRENCH_NAMES",
    "RotationModel",
    "rotation_matrix",
    "euler_rate_matrix",
    "resolve_wrench_matrix",
    "rigid_body_function",
    "rigid_body_step",
    "state_derivative",
]

#: The rotational model: the exact rigid body, or the publication's small-angle Eq. 5.
RotationModel = Literal["rigid", "eq5"]
_ROTATION_MODELS: tuple[str, ...] = ("rigid", "eq5")

#: The 12 state names: the pose coordinates, then their rates [m, rad, m/s, rad/s].
STATE_NAMES: tuple[str, ...] = AXES + tuple(f"{a}_dot" for a in AXES)
#: The 8 phase currents [A].
CURRENT_NAMES: tuple[str, ...] = tuple(f"i{k}" for k in range(N_PHASES))
#: Wrench components in Γ's row order [N, N·m], stator frame, torque about the pose origin.
WRENCH_NAMES: tuple[str, ...] = ("F_x", "F_y", "F_z", "T_x", "T_y", "T_z")
#: The external wrench input of the dynamics [N, N·m] (same frame and point as Γ).
EXTERNAL_WRENCH_NAMES: tuple[str, ...] = tuple(f"{w}_ext" for w in WRENCH_NAMES)


def rotation_matrix(alpha, beta, gamma):
    """R = Rz(γ)·Ry(β)·Rx(α), mover to stator (docs/assumptions.rst, "Frames and pose").

    Parameters
    ----------
    alpha, beta, gamma : float or casadi.SX or casadi.MX
        Rotations about x, y, z [rad].

    Returns
    -------
    r : ndarray or casadi.SX or casadi.MX, shape (3, 3)
        The rotation matrix [-], of the inputs' type.
    """
    c_a, s_a = ca.cos(alpha), ca.sin(alpha)
    c_b, s_b = ca.cos(beta), ca.sin(beta)
    c_g, s_g = ca.cos(gamma), ca.sin(gamma)
    return ca.vertcat(
        ca.horzcat(c_g * c_b, c_g * s_b * s_a - s_g * c_a, c_g * s_b * c_a + s_g * s_a),
        ca.horzcat(s_g * c_b, s_g * s_b * s_a + c_g * c_a, s_g * s_b * c_a - c_g * s_a),
        ca.horzcat(-s_b, c_b * s_a, c_b * c_a),
    )


def euler_rate_matrix(alpha, beta):
    """E(α, β), the map ω_b = E·(α̇, β̇, γ̇) to the body angular velocity for R = Rz·Ry·Rx.

    det E = cos β, so the map is regular for |β| < π/2 (the working range has |β| ≤ 2 mrad).

    Parameters
    ----------
    alpha, beta : float or casadi.SX or casadi.MX
        Rotations about x and y [rad].

    Returns
    -------
    e : ndarray or casadi.SX or casadi.MX, shape (3, 3)
        [-].
    """
    c_a, s_a = ca.cos(alpha), ca.sin(alpha)
    c_b, s_b = ca.cos(beta), ca.sin(beta)
    return ca.vertcat(
        ca.horzcat(1, 0, -s_b),
        ca.horzcat(0, c_a, s_a * c_b),
        ca.horzcat(0, -s_a, c_a * c_b),
    )


def _euler_rate_matrix_inverse(alpha, beta):
    c_a, s_a = ca.cos(alpha), ca.sin(alpha)
    c_b, t_b = ca.cos(beta), ca.tan(beta)
    return ca.vertcat(
        ca.horzcat(1, s_a * t_b, c_a * t_b),
        ca.horzcat(0, c_a, -s_a),
        ca.horzcat(0, s_a / c_b, c_a / c_b),
    )


def _euler_rate_matrix_dot(alpha, beta, alpha_dot, beta_dot):
    """Ė = ∂E/∂α·α̇ + ∂E/∂β·β̇."""
    c_a, s_a = ca.cos(alpha), ca.sin(alpha)
    c_b, s_b = ca.cos(beta), ca.sin(beta)
    d_alpha = ca.vertcat(
        ca.horzcat(0, 0, 0),
        ca.horzcat(0, -s_a, c_a * c_b),
        ca.horzcat(0, -c_a, -s_a * c_b),
    )
    d_beta = ca.vertcat(
        ca.horzcat(0, 0, -c_b),
        ca.horzcat(0, 0, -s_a * s_b),
        ca.horzcat(0, 0, -c_a * s_b),
    )
    return d_alpha * alpha_dot + d_beta * beta_dot


@functools.lru_cache(maxsize=8)
def _default_wrench_matrix(config: Config) -> ca.Function:
    from mlrt_design.magnetics import wrench_matrix_function

    return wrench_matrix_function(config)


def resolve_wrench_matrix(config: Config, wrench_matrix: ca.Function | np.ndarray | None) -> ca.Function:
    """The Γ function to use: the given one, a constant (6, 8) array, or the model of `config`.

    Parameters
    ----------
    config : Config
        Geometry for the magnetic model when `wrench_matrix` is None.
    wrench_matrix : casadi.Function or ndarray or None
        None (the magnetic model ``wrench_matrix_function(config)``), a ``casadi.Function``
        with one input (pose, 6×1) and first output Γ (6×8) [N/A, N·m/A], or a (6, 8) array
        (a pose-independent Γ).

    Returns
    -------
    gamma : casadi.Function
        "pose" → "gamma".
    """
    if wrench_matrix is None:
        return _default_wrench_matrix(config)
    if isinstance(wrench_matrix, ca.Function):
        if (
            wrench_matrix.n_in() != 1
            or wrench_matrix.size_in(0) != (6, 1)
            or wrench_matrix.n_out() < 1
            or wrench_matrix.size_out(0) != (6, N_PHASES)
        ):
            raise MlrtInputError(
                "`wrench_matrix` must be a casadi.Function from the pose (6×1) to Γ (6×8); got "
                f"{wrench_matrix.n_in()} input(s) of size {wrench_matrix.size_in(0) if wrench_matrix.n_in() else None}"
                f" and first output of size {wrench_matrix.size_out(0) if wrench_matrix.n_out() else None}"
            )
        return wrench_matrix
    gamma = np.asarray(wrench_matrix, dtype=float)
    if gamma.shape != (6, N_PHASES) or not np.all(np.isfinite(gamma)):
        v.fail("wrench_matrix", "a casadi.Function, None or a finite (6, 8) array", f"shape {gamma.shape}")
    pose = ca.SX.sym("pose", 6)
    return ca.Function("wrench_matrix", [pose], [ca.SX(ca.DM(gamma))], ["pose"], ["gamma"])


def state_derivative(mass, state, wrench, rotation: str):
    """ẋ (12) of the state (pose, pose rates) for a total wrench (6) on the mover (stator frame,
    about the pose origin), Eq. 5 ("eq5") or the exact rigid body ("rigid"); `mass` holds mass
    [kg], gravity [m/s²] and inertia_x, inertia_y, inertia_z [kg·m²] (``config.mass``, numbers
    or CasADi symbols)."""
    pose_rate = state[6:12]
    force, torque = wrench[0:3], wrench[3:6]
    linear_acc = force / mass.mass - ca.vertcat(0, 0, mass.gravity)
    inertia = ca.vertcat(mass.inertia_x, mass.inertia_y, mass.inertia_z)
    if rotation == "eq5":
        angular_acc = torque / inertia
    else:
        alpha, beta, gamma = state[3], state[4], state[5]
        eta_dot = pose_rate[3:6]
        omega = ca.mtimes(euler_rate_matrix(alpha, beta), eta_dot)
        torque_body = ca.mtimes(rotation_matrix(alpha, beta, gamma).T, torque)
        omega_dot = (torque_body - ca.cross(omega, inertia * omega)) / inertia
        e_dot = _euler_rate_matrix_dot(alpha, beta, eta_dot[0], eta_dot[1])
        angular_acc = ca.mtimes(
            _euler_rate_matrix_inverse(alpha, beta), omega_dot - ca.mtimes(e_dot, eta_dot)
        )
    return ca.vertcat(pose_rate, linear_acc, angular_acc)


def rigid_body_function(
    config: Config,
    wrench_matrix: ca.Function | np.ndarray | None = None,
    *,
    rotation: RotationModel = "rigid",
    expand: bool = False,
) -> ca.Function:
    """The mover's equations of motion as a ``casadi.Function`` "rigid_body".

    The magnetic wrench is Γ(p)·I (Eq. 1–4); `rotation` selects the exact rigid body or the
    small-angle form (module docstring).

    Parameters
    ----------
    config : Config
        Mass properties (``config.mass``) and, for the default Γ, the geometry.
    wrench_matrix : casadi.Function or ndarray, optional
        Γ(p): a function pose (6) → Γ (6×8) [N/A, N·m/A], a constant (6, 8) array, or None for
        the magnetic model ``wrench_matrix_function(config)`` (`resolve_wrench_matrix`).
    rotation : {"rigid", "eq5"}, optional
        The exact rigid body, or the publication's small-angle form of Eq. 5.
    expand : bool, optional
        Return the SX-expanded function (faster to evaluate when Γ is expandable).

    Returns
    -------
    dynamics : casadi.Function
        Inputs "state" (12: pose [m, rad] and pose rates [m/s, rad/s], order
        `STATE_NAMES`), "currents" (8 phase currents [A]), "wrench_ext" (6: external force
        [N] and torque about the pose origin [N·m], stator frame); output "state_dot" (12).

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Eq. 1–5.
    """
    v.one_of("rotation", rotation, _ROTATION_MODELS)
    gamma_fn = resolve_wrench_matrix(config, wrench_matrix)
    state = ca.MX.sym("state", 12)
    currents = ca.MX.sym("currents", N_PHASES)
    wrench_ext = ca.MX.sym("wrench_ext", 6)
    wrench = ca.mtimes(gamma_fn(state[0:6]), currents) + wrench_ext
    state_dot = state_derivative(config.mass, state, wrench, rotation)
    fn = ca.Function(
        "rigid_body",
        [state, currents, wrench_ext],
        [state_dot],
        ["state", "currents", "wrench_ext"],
        ["state_dot"],
    )
    return fn.expand() if expand else fn


def rigid_body_step(
    config: Config,
    sample_time: float,
    wrench_matrix: ca.Function | np.ndarray | None = None,
    *,
    substeps: int = 1,
    rotation: RotationModel = "rigid",
    expand: bool = False,
) -> ca.Function:
    """One sample of the mover with held inputs: classical RK4 as a ``casadi.Function``.

    Local error O(h⁵); with held currents the motion within 1 ms is a near-constant
    acceleration, for which RK4 is exact (tests/test_dynamics_rigid_body.py compares it with
    an adaptive integrator).

    Parameters
    ----------
    config : Config
        Mass properties (``config.mass``) and, for the default Γ, the geometry.
    sample_time : float
        The sample [s].
    wrench_matrix : casadi.Function or ndarray, optional
        Γ(p): a function pose (6) → Γ (6×8) [N/A, N·m/A], a constant (6, 8) array, or None for
        the magnetic model ``wrench_matrix_function(config)`` (`resolve_wrench_matrix`).
    substeps : int, optional
        RK4 steps per sample (4·substeps evaluations of Γ).
    rotation : {"rigid", "eq5"}, optional
        The exact rigid body, or the publication's small-angle form of Eq. 5.
    expand : bool, optional
        Return the SX-expanded function.

    Returns
    -------
    step : casadi.Function
        "rigid_body_step": inputs "state" (12), "currents" (8) [A], "wrench_ext" (6)
        [N, N·m], held over the sample (zero-order hold); output "state_next" (12), the
        state `sample_time` later.

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Eq. 5.
    """
    v.positive("sample_time", sample_time)
    v.positive_int("substeps", substeps)
    f = rigid_body_function(config, wrench_matrix, rotation=rotation)
    state = ca.MX.sym("state", 12)
    currents = ca.MX.sym("currents", N_PHASES)
    wrench_ext = ca.MX.sym("wrench_ext", 6)
    h = sample_time / substeps
    x = state
    for _ in range(substeps):
        k1 = f(x, currents, wrench_ext)
        k2 = f(x + 0.5 * h * k1, currents, wrench_ext)
        k3 = f(x + 0.5 * h * k2, currents, wrench_ext)
        k4 = f(x + h * k3, currents, wrench_ext)
        x = x + (h / 6.0) * (k1 + 2 * k2 + 2 * k3 + k4)
    fn = ca.Function(
        "rigid_body_step",
        [state, currents, wrench_ext],
        [x],
        ["state", "currents", "wrench_ext"],
        ["state_next"],
    )
    return fn.expand() if expand else fn

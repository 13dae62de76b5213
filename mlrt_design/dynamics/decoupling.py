"""The plant seen by the six SISO loops: dynamics with the allocation Γ⁺ in the loop (Eq. 6–8).

The controllers command a wrench w (stator frame; F [N], T [N·m] about the pose origin);
the allocation turns it into currents I = Γ_a⁺(p̂)·S(p̂)·w (Eq. 6) and the mover feels
Γ(p)·I. Two allocation schemes:

- ``"fixed"``: Γ⁺ evaluated once at the nominal pose p₀ (p̂ = p₀);
- ``"tracking"``: Γ⁺ re-evaluated at the pose estimate p̂ = p + δ every sample (δ = the
  estimate's error, e.g. the motion during a one-sample delay).

S(p̂) = I unless ``torque_frame="mover"``, where the commanded torque is read in the mover
frame and rotated to the stator frame, T = R(p̂)·w_T (then a commanded T_x acts about the
mover's x axis, the axis of α, even when the table is turned by γ).

With a correct model and exact pose (δ = 0, Γ_a = Γ), Γ(p)·Γ⁺(p) = I identically, so the
tracking scheme cancels the magnetic stiffness exactly: each axis is θ·s² up to the
rotational kinematics. Coupling then comes from δ, from Γ_a ≠ Γ (model error), from a fixed
allocation, and from the kinematics (`mlrt_design.dynamics.coupling` measures all of them).
"""

from __future__ import annotations

from typing import Any, Literal

import casadi as ca
import control as ct
import numpy as np

from mlrt_design import _validate as v
from mlrt_design.config import Config
from mlrt_design.dynamics.axes import AXES
from mlrt_design.dynamics.equilibrium import _pose_array, nominal_pose, weight_wrench
from mlrt_design.dynamics.rigid_body import (
    STATE_NAMES,
    WRENCH_NAMES,
    RotationModel,
    resolve_wrench_matrix,
    rotation_matrix,
    state_derivative,
)

__all__ = [
    "AllocationScheme",
    "TorqueFrame",
    "COMMAND_NAMES",
    "decoupled_plant",
]

#: Where the allocation evaluates Γ⁺: once at the nominal pose, or at the pose estimate every sample.
AllocationScheme = Literal["fixed", "tracking"]
#: The frame of the commanded torques: the stator's, or the mover's (rotated by R(p̂)).
TorqueFrame = Literal["stator", "mover"]
_SCHEMES: tuple[str, ...] = ("fixed", "tracking")
_FRAMES: tuple[str, ...] = ("stator", "mover")

#: The commanded wrench components, the decoupled plant's inputs [N, N·m].
COMMAND_NAMES: tuple[str, ...] = tuple(f"u_{w}" for w in WRENCH_NAMES)


def _allocated_wrench_map(
    config: Config,
    plant_gamma: ca.Function,
    alloc_gamma: ca.Function,
    scheme: str,
    torque_frame: str,
    pose,
    pose_error,
):
    """(H, A, H_alloc) for symbolic `pose`.

    Wrench on the mover = H·w, currents = A·w (A is 8×6), H_alloc = Γ(p)·Γ_a⁺(p̂) (H without
    the torque-frame rotation S: the allocation's own error).
    """
    p_hat = ca.DM(nominal_pose(config)) if scheme == "fixed" else pose + pose_error
    frame = ca.DM.eye(6)
    if torque_frame == "mover":
        frame = ca.diagcat(ca.DM.eye(3), rotation_matrix(p_hat[3], p_hat[4], p_hat[5]))
    g_a = alloc_gamma(p_hat)
    # Γ⁺ = Γᵀ(ΓΓᵀ)⁻¹ for a full-row-rank Γ (the minimum-norm allocation of Eq. 6)
    pinv = ca.solve(ca.mtimes(g_a, g_a.T), g_a).T
    h_alloc = ca.mtimes(plant_gamma(pose), pinv)
    return ca.mtimes(h_alloc, frame), ca.mtimes(pinv, frame), h_alloc


def _decoupled_functions(
    config: Config,
    plant_gamma: ca.Function,
    alloc_gamma: ca.Function,
    scheme: str,
    torque_frame: str,
    rotation: str,
) -> tuple[ca.Function, ca.Function]:
    """CasADi functions of the closed allocation loop.

    "allocation_point": (pose, pose_error) → (H 6×6, A 8×6, H_alloc 6×6);
    "decoupled_jacobian": (state, command, pose_error) → (∂ẋ/∂x 12×12, ∂ẋ/∂w 12×6).
    """
    pose = ca.MX.sym("pose", 6)
    delta = ca.MX.sym("pose_error", 6)
    h, alloc, h_alloc = _allocated_wrench_map(
        config, plant_gamma, alloc_gamma, scheme, torque_frame, pose, delta
    )
    point = ca.Function(
        "allocation_point", [pose, delta], [h, alloc, h_alloc], ["pose", "pose_error"], ["H", "A", "H_alloc"]
    )

    state = ca.MX.sym("state", 12)
    command = ca.MX.sym("command", 6)
    h_x, _, _ = _allocated_wrench_map(
        config, plant_gamma, alloc_gamma, scheme, torque_frame, state[0:6], delta
    )
    xdot = state_derivative(config.mass, state, ca.mtimes(h_x, command), rotation)
    jac = ca.Function(
        "decoupled_jacobian",
        [state, command, delta],
        [ca.jacobian(xdot, state), ca.jacobian(xdot, command)],
        ["state", "command", "pose_error"],
        ["A", "B"],
    )
    return point, jac


def _check_options(scheme: str, torque_frame: str, rotation: str) -> None:
    v.one_of("scheme", scheme, _SCHEMES)
    v.one_of("torque_frame", torque_frame, _FRAMES)
    v.one_of("rotation", rotation, ("rigid", "eq5"))


def decoupled_plant(
    config: Config,
    wrench_matrix: ca.Function | np.ndarray | None = None,
    *,
    allocation_wrench_matrix: ca.Function | np.ndarray | None = None,
    scheme: AllocationScheme = "tracking",
    torque_frame: TorqueFrame = "stator",
    pose: Any = None,
    pose_error: Any = None,
    rotation: RotationModel = "rigid",
) -> ct.StateSpace:
    """Linearised plant from the commanded wrench to the pose, with the allocation in the loop.

    The operating point is the rest at `pose`: the commanded wrench w₀ with Γ(p)·A·w₀ = W_g.
    Ideally (Eq. 7) each channel is 1/(θ·s²) and the off-diagonal ones vanish.

    Parameters
    ----------
    config : Config
        Geometry, mass properties, working range.
    wrench_matrix : casadi.Function or ndarray, optional
        The plant's Γ (`resolve_wrench_matrix`); the magnetic model if None.
    allocation_wrench_matrix : casadi.Function or ndarray, optional
        The Γ the allocation inverts; the plant's if None.
    scheme : {"fixed", "tracking"}, optional
        Γ⁺ at the nominal pose, or at the pose estimate (module docstring).
    torque_frame : {"stator", "mover"}, optional
        The frame of the commanded torques.
    pose : array_like, shape (6,), optional
        Operating pose [m, rad]; the nominal pose if None.
    pose_error : array_like, shape (6,), optional
        δ of the tracking scheme [m, rad]; 0 if None.
    rotation : {"rigid", "eq5"}, optional
        The rotational model (`rigid_body_function`).

    Returns
    -------
    plant : control.StateSpace
        "mlrt_decoupled": states `STATE_NAMES`, inputs `COMMAND_NAMES` (deviations from w₀)
        [N, N·m], outputs the pose coordinates [m, rad].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Eq. 6–8.
    """
    _check_options(scheme, torque_frame, rotation)
    plant_gamma = resolve_wrench_matrix(config, wrench_matrix)
    alloc_gamma = (
        plant_gamma
        if allocation_wrench_matrix is None
        else resolve_wrench_matrix(config, allocation_wrench_matrix)
    )
    pose = nominal_pose(config) if pose is None else _pose_array(pose)
    delta = np.zeros(6) if pose_error is None else _pose_array(pose_error, "pose_error")
    point, jac = _decoupled_functions(config, plant_gamma, alloc_gamma, scheme, torque_frame, rotation)
    h = np.array(point(pose, delta)[0], dtype=float)
    command0 = np.linalg.solve(h, weight_wrench(config))
    a, b = (np.array(m, dtype=float) for m in jac(np.concatenate([pose, np.zeros(6)]), command0, delta))
    return ct.ss(
        a,
        b,
        np.hstack([np.eye(6), np.zeros((6, 6))]),
        np.zeros((6, 6)),
        states=list(STATE_NAMES),
        inputs=list(COMMAND_NAMES),
        outputs=list(AXES),
        name="mlrt_decoupled",
    )

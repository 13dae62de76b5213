"""The levitated equilibrium, the magnetic stiffness and the linearised plant (Eq. 5–6).

At the nominal pose p₀ = (0, 0, nominal_gap, 0, 0, 0) the mover is at rest when the
magnetic wrench equals its weight, Γ(p₀)·I₀ = W_g = (0, 0, m·g, 0, 0, 0); I₀ is taken as
the minimum-norm solution I₀ = Γ⁺(p₀)·W_g (the allocation of Eq. 6). Linearising Eq. 5
there gives M·δp̈ = Γ(p₀)·δI + K·δp + δW_ext, with M = diag(m, m, m, I_x, I_y, I_z) and
the magnetic stiffness K = ∂(Γ(p)·I₀)/∂p at p₀ (a negative diagonal entry restores).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import casadi as ca
import control as ct
import numpy as np

from mlrt_design import _validate as v
from mlrt_design.config import N_PHASES, Config
from mlrt_design.dynamics.axes import AXES
from mlrt_design.dynamics.rigid_body import (
    CURRENT_NAMES,
    EXTERNAL_WRENCH_NAMES,
    STATE_NAMES,
    RotationModel,
    resolve_wrench_matrix,
    rigid_body_function,
)
from mlrt_design.errors import MlrtInputError

__all__ = [
    "Equilibrium",
    "nominal_pose",
    "weight_wrench",
    "inertia_matrix",
    "equilibrium",
    "magnetic_stiffness",
    "linearize",
]


def nominal_pose(config: Config) -> np.ndarray:
    """p₀ = (0, 0, nominal_gap, 0, 0, 0) [m, rad], from ``config.working_range``."""
    return np.array([0.0, 0.0, config.working_range.nominal_gap, 0.0, 0.0, 0.0])


def weight_wrench(config: Config) -> np.ndarray:
    """W_g = (0, 0, m·g, 0, 0, 0) [N, N·m]: the wrench that holds the mover's weight."""
    return np.array([0.0, 0.0, config.mass.mass * config.mass.gravity, 0.0, 0.0, 0.0])


def inertia_matrix(config: Config) -> np.ndarray:
    """M = diag(m, m, m, I_x, I_y, I_z) [kg, kg·m²]: the θ of each axis (Eq. 5 and 7)."""
    mass = config.mass
    return np.diag([mass.mass] * 3 + [mass.inertia_x, mass.inertia_y, mass.inertia_z])


def _pose_array(pose: Any, name: str = "pose") -> np.ndarray:
    arr = np.asarray(pose, dtype=float).reshape(-1)
    if arr.shape != (6,) or not np.all(np.isfinite(arr)):
        v.fail(name, "6 finite numbers (x, y, z [m], α, β, γ [rad])", pose)
    return arr


def _gamma_at(gamma_fn: ca.Function, pose: np.ndarray) -> np.ndarray:
    return np.array(gamma_fn(pose), dtype=float)


@dataclass(frozen=True, eq=False)
class Equilibrium:
    """Currents that hold the weight at rest at `pose` (minimum-norm allocation, Eq. 6)."""

    pose: np.ndarray
    """pose (6,) [m, rad]"""
    currents: np.ndarray
    """phase currents I₀ (8,) [A]"""
    required_wrench: np.ndarray
    """W_g (6,) [N, N·m]"""
    wrench: np.ndarray
    """Γ(pose)·I₀ (6,) [N, N·m]"""
    current_limit: float
    """amplifier limit [A]"""

    @property
    def state(self) -> np.ndarray:
        """Equilibrium state (12,): the pose at rest."""
        return np.concatenate([self.pose, np.zeros(6)])

    @property
    def residual(self) -> np.ndarray:
        """wrench − required_wrench (6,) [N, N·m]; ≈ 0 when Γ(pose) has full rank."""
        return self.wrench - self.required_wrench

    @property
    def max_abs_current(self) -> float:
        """max |I₀| [A]"""
        return float(np.max(np.abs(self.currents)))

    @property
    def current_norm(self) -> float:
        """‖I₀‖₂ [A]"""
        return float(np.linalg.norm(self.currents))

    @property
    def current_utilisation(self) -> float:
        """max |I₀| / current_limit [-]"""
        return self.max_abs_current / self.current_limit

    @property
    def within_limit(self) -> bool:
        """whether every |I₀| is inside the amplifier limit"""
        return self.max_abs_current <= self.current_limit

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe summary (SI units)."""
        return {
            "pose": self.pose.tolist(),
            "currents": self.currents.tolist(),
            "required_wrench": self.required_wrench.tolist(),
            "wrench": self.wrench.tolist(),
            "residual": self.residual.tolist(),
            "max_abs_current": self.max_abs_current,
            "current_norm": self.current_norm,
            "current_limit": float(self.current_limit),
            "current_utilisation": self.current_utilisation,
            "within_limit": bool(self.within_limit),
        }


def equilibrium(
    config: Config,
    wrench_matrix: ca.Function | np.ndarray | None = None,
    *,
    pose: Any = None,
) -> Equilibrium:
    """The levitated equilibrium: the minimum-norm currents I₀ = Γ⁺(p)·W_g that hold the weight.

    The amplifier limit is reported (``within_limit``), not enforced: a minimum-norm solution
    above it means the configuration cannot levitate the table there.

    Parameters
    ----------
    config : Config
        Mass properties (``config.mass``) and, for the default Γ, the geometry.
    wrench_matrix : casadi.Function or ndarray, optional
        Γ(p): a function pose (6) → Γ (6×8) [N/A, N·m/A], a constant (6, 8) array, or None for
        the magnetic model ``wrench_matrix_function(config)`` (`resolve_wrench_matrix`).
    pose : array_like, shape (6,), optional
        x, y, z [m], α, β, γ [rad]; the nominal pose p₀ if None.

    Returns
    -------
    equilibrium : Equilibrium
        The pose, the currents I₀ [A] and the wrench they give [N, N·m].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Eq. 5–6.
    """
    gamma_fn = resolve_wrench_matrix(config, wrench_matrix)
    pose = nominal_pose(config) if pose is None else _pose_array(pose)
    gamma = _gamma_at(gamma_fn, pose)
    required = weight_wrench(config)
    currents = np.linalg.pinv(gamma) @ required
    return Equilibrium(
        pose=pose,
        currents=currents,
        required_wrench=required,
        wrench=gamma @ currents,
        current_limit=config.actuation.current_limit,
    )


def _wrench_jacobian_function(gamma_fn: ca.Function) -> ca.Function:
    pose = ca.MX.sym("pose", 6)
    currents = ca.MX.sym("currents", N_PHASES)
    wrench = ca.mtimes(gamma_fn(pose), currents)
    return ca.Function(
        "wrench_jacobian", [pose, currents], [ca.jacobian(wrench, pose)], ["pose", "currents"], ["K"]
    )


def magnetic_stiffness(
    config: Config,
    wrench_matrix: ca.Function | np.ndarray | None = None,
    *,
    pose: Any = None,
    currents: Any = None,
) -> np.ndarray:
    """K = ∂(Γ(p)·I)/∂p at a pose with the currents held (CasADi's automatic differentiation).

    A negative diagonal entry is a restoring (stabilising) spring. Where the mover is at rest
    and the torque vanishes, K is symmetric (the Lorentz wrench with fixed currents is the
    gradient of the co-energy Σ I_i·Ψ_i(p)).

    Parameters
    ----------
    config : Config
        Mass properties (``config.mass``) and, for the default Γ, the geometry.
    wrench_matrix : casadi.Function or ndarray, optional
        Γ(p): a function pose (6) → Γ (6×8) [N/A, N·m/A], a constant (6, 8) array, or None for
        the magnetic model ``wrench_matrix_function(config)`` (`resolve_wrench_matrix`).
    pose : array_like, shape (6,), optional
        [m, rad]; the nominal pose if None.
    currents : array_like, shape (8,), optional
        [A]; the equilibrium currents I₀ if None.

    Returns
    -------
    k : ndarray, shape (6, 6)
        Rows F_x, F_y, F_z, T_x, T_y, T_z; columns x, y, z, α, β, γ; [N/m, N/rad, N·m/m,
        N·m/rad].
    """
    gamma_fn = resolve_wrench_matrix(config, wrench_matrix)
    if pose is None and currents is None:
        eq = equilibrium(config, gamma_fn)
        pose, currents = eq.pose, eq.currents
    elif pose is None or currents is None:
        raise MlrtInputError("`pose` and `currents` must be given together (or neither, for the equilibrium)")
    pose = _pose_array(pose)
    currents = np.asarray(currents, dtype=float).reshape(-1)
    if currents.shape != (N_PHASES,) or not np.all(np.isfinite(currents)):
        v.fail("currents", "8 finite phase currents [A]", currents)
    return np.array(_wrench_jacobian_function(gamma_fn)(pose, currents), dtype=float)


def linearize(
    config: Config,
    wrench_matrix: ca.Function | np.ndarray | None = None,
    *,
    rotation: RotationModel = "rigid",
    at: Equilibrium | None = None,
) -> ct.StateSpace:
    """Eq. 5 linearised at the equilibrium (CasADi Jacobians) as a python-control system.

    The magnetic stiffness K enters A as M⁻¹·K in the acceleration rows (`magnetic_stiffness`).

    Parameters
    ----------
    config : Config
        Mass properties (``config.mass``) and, for the default Γ, the geometry.
    wrench_matrix : casadi.Function or ndarray, optional
        Γ(p): a function pose (6) → Γ (6×8) [N/A, N·m/A], a constant (6, 8) array, or None for
        the magnetic model ``wrench_matrix_function(config)`` (`resolve_wrench_matrix`).
    rotation : {"rigid", "eq5"}, optional
        The exact rigid body, or the publication's small-angle form of Eq. 5.
    at : Equilibrium, optional
        The equilibrium to linearise at; ``equilibrium(config, wrench_matrix)`` if None.

    Returns
    -------
    plant : control.StateSpace
        States `STATE_NAMES` (12); inputs the 8 phase currents [A], then the external wrench
        (6) [N, N·m]; outputs the 6 pose coordinates [m, rad].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, "Development of Magnetically Levitated Rotary Table for
       Repetitive Trajectory Tracking", Sensors 22 (2022) 4270, Eq. 5–6.
    """
    gamma_fn = resolve_wrench_matrix(config, wrench_matrix)
    eq = equilibrium(config, gamma_fn) if at is None else at
    f = rigid_body_function(config, gamma_fn, rotation=rotation)
    x = ca.MX.sym("state", 12)
    u = ca.MX.sym("currents", N_PHASES)
    w = ca.MX.sym("wrench_ext", 6)
    xdot = f(x, u, w)
    jac = ca.Function(
        "rigid_body_jacobian", [x, u, w], [ca.jacobian(xdot, x), ca.jacobian(xdot, ca.vertcat(u, w))]
    )
    a, b = (np.array(m, dtype=float) for m in jac(eq.state, eq.currents, np.zeros(6)))
    c = np.hstack([np.eye(6), np.zeros((6, 6))])
    d = np.zeros((6, N_PHASES + 6))
    return ct.ss(
        a,
        b,
        c,
        d,
        states=list(STATE_NAMES),
        inputs=list(CURRENT_NAMES + EXTERNAL_WRENCH_NAMES),
        outputs=list(AXES),
        name="mlrt_linear",
    )

"""The current–wrench map Γ(p) (Eq. 1–4): Lorentz force and torque per phase by Gauss quadrature.

Force on the coils of phase i per ampere: f_coil,i = Σ_nodes J·dV × B (Eq. 1; nodes and weights
from `geometry.coil_nodes`, B of the ring at the node for the table at pose p, rotated into the
stator frame). The wrench on the MOVER is the reaction: F_i = −f_coil,i and, about the pose
origin t, T_i = −Σ_nodes (s − t) × (J·dV × B) (the exact form of Eq. 4: r × dF integrated at the
nodes; the total magnetic torque between two rigid bodies is zero, so the torque on the mover
about any point is minus that on the coils about the same point). Γ = [F; T], 6×8.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np
from scipy import sparse

from mlrt_design.config import N_PHASES, Config
from mlrt_design.magnetics.field import _as_pose, field_function
from mlrt_design.magnetics.geometry import _config, coil_nodes
from mlrt_design.magnetics.imperfections import Imperfections

__all__ = ["wrench_matrix_function", "wrench_jacobian_function", "wrench_matrix", "rotation_matrix_sym"]


def rotation_matrix_sym(alpha, beta, gamma):
    """R = Rz(γ)·Ry(β)·Rx(α) as a CasADi expression (mover → stator)."""
    ca_, sa = ca.cos(alpha), ca.sin(alpha)
    cb, sb = ca.cos(beta), ca.sin(beta)
    cg, sg = ca.cos(gamma), ca.sin(gamma)
    rx = ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, ca_, -sa), ca.horzcat(0, sa, ca_))
    ry = ca.vertcat(ca.horzcat(cb, 0, sb), ca.horzcat(0, 1, 0), ca.horzcat(-sb, 0, cb))
    rz = ca.vertcat(ca.horzcat(cg, -sg, 0), ca.horzcat(sg, cg, 0), ca.horzcat(0, 0, 1))
    return ca.mtimes(rz, ca.mtimes(ry, rx))


def _incidence(phase: np.ndarray) -> ca.DM:
    rows = np.arange(len(phase))
    mat = sparse.csc_matrix((np.ones(len(phase)), (rows, phase)), shape=(len(phase), N_PHASES))
    return ca.DM(mat)


@functools.lru_cache(maxsize=16)
def wrench_matrix_function(
    config: Config | None = None, imperfections: Imperfections | None = None
) -> ca.Function:
    """casadi.Function "wrench_matrix": "pose" (6×1: x, y, z [m], α, β, γ [rad]) → "gamma" (6×8).

    Column i: wrench (F_x, F_y, F_z [N], T_x, T_y, T_z [N·m]) on the mover, stator frame, torque
    about the pose origin, per ampere in phase i (Eq. 1–4), with config.quadrature.nodes Gauss
    nodes per axis. `imperfections` gives the true table's Γ (segment polarisation and turn errors).
    """
    config = _config(config)
    nodes = coil_nodes(config, imperfections)
    field = field_function(config, imperfections)
    n = len(nodes.positions)
    pose = ca.MX.sym("pose", 6)
    rot = rotation_matrix_sym(pose[3], pose[4], pose[5])
    t = pose[0:3]
    s = ca.DM(nodes.positions.T)  # 3×n, stator frame
    arm = s - ca.repmat(t, 1, n)
    b_m = field.map(n)(ca.mtimes(rot.T, arm))
    # work in the mover frame: J·dV rotated in, B stays; the force is rotated back once per phase
    j_m = ca.mtimes(rot.T, ca.DM(nodes.current.T))
    df_m = ca.cross(j_m, b_m)  # force on the coil per node, mover frame
    arm_m = ca.mtimes(rot.T, arm)
    dt_m = ca.cross(arm_m, df_m)
    p = _incidence(nodes.phase)
    f = -ca.mtimes(rot, ca.mtimes(df_m, p))
    tq = -ca.mtimes(rot, ca.mtimes(dt_m, p))
    return ca.Function("wrench_matrix", [pose], [ca.vertcat(f, tq)], ["pose"], ["gamma"])


@functools.lru_cache(maxsize=16)
def wrench_jacobian_function(
    config: Config | None = None, imperfections: Imperfections | None = None
) -> ca.Function:
    """casadi.Function "wrench_jacobian": "pose" → "dgamma_dpose" (48×6), ∂vec(Γ)/∂p (column-major vec)."""
    gamma_fn = wrench_matrix_function(config, imperfections)
    pose = ca.MX.sym("pose", 6)
    g = gamma_fn(pose)
    jac = ca.jacobian(ca.reshape(g, 48, 1), pose)
    return ca.Function("wrench_jacobian", [pose], [jac], ["pose"], ["dgamma_dpose"])


def wrench_matrix(
    pose, params: Config | None = None, imperfections: Imperfections | None = None
) -> np.ndarray:
    """Γ(pose) as a (6, 8) array [N/A, N·m/A]; `pose` = (x, y, z, α, β, γ) [m, rad]."""
    config = _config(params)
    pose = _as_pose(pose)
    return np.array(wrench_matrix_function(config, imperfections)(pose))

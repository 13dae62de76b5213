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
import math

import casadi as ca
import numpy as np
from scipy import sparse

from mlrt_design.config import COILS_PER_PHASE, N_PHASES, Config
from mlrt_design.magnetics.field import (
    _chebyshev,
    _power_chain,
    field_model,
    term_values,
)
from mlrt_design.magnetics.geometry import _config, _rz, coil_azimuth, coil_nodes
from mlrt_design.magnetics.imperfections import Imperfections

__all__ = ["wrench_matrix_function", "wrench_jacobian_function", "rotation_matrix_sym"]


def rotation_matrix_sym(alpha, beta, gamma):
    """R = Rz(γ)·Ry(β)·Rx(α) as a CasADi expression (mover → stator)."""
    ca_, sa = ca.cos(alpha), ca.sin(alpha)
    cb, sb = ca.cos(beta), ca.sin(beta)
    cg, sg = ca.cos(gamma), ca.sin(gamma)
    rx = ca.vertcat(ca.horzcat(1, 0, 0), ca.horzcat(0, ca_, -sa), ca.horzcat(0, sa, ca_))
    ry = ca.vertcat(ca.horzcat(cb, 0, sb), ca.horzcat(0, 1, 0), ca.horzcat(-sb, 0, cb))
    rz = ca.vertcat(ca.horzcat(cg, -sg, 0), ca.horzcat(sg, cg, 0), ca.horzcat(0, 0, 1))
    return ca.mtimes(rz, ca.mtimes(ry, rx))


def _reaction_wrench(rot, arm_m, b_m, current: np.ndarray, phase: np.ndarray):
    """Γ (6×8) from the field at the nodes (Eq. 1, 4): the wrench on the mover is minus the sum over
    each phase's nodes of dF = J·dV × B and r × dF (torque about the pose origin). Works in the
    mover frame: J·dV (`current`, n×3 stator frame) is rotated in, B (`b_m`, 3×n) stays, and the
    sums are rotated back once per phase. `arm_m` (3×n): node positions from the pose origin."""
    j_m = ca.mtimes(rot.T, ca.DM(current.T))
    df_m = ca.cross(j_m, b_m)  # force on the coil per node, mover frame
    dt_m = ca.cross(arm_m, df_m)
    p = _incidence(phase)
    return ca.vertcat(-ca.mtimes(rot, ca.mtimes(df_m, p)), -ca.mtimes(rot, ca.mtimes(dt_m, p)))


def _incidence(phase: np.ndarray) -> ca.DM:
    rows = np.arange(len(phase))
    mat = sparse.csc_matrix((np.ones(len(phase)), (rows, phase)), shape=(len(phase), N_PHASES))
    return ca.DM(mat)


#: Degrees (in r, z) of the node-local fits of the ideal ring's terms and of the imperfections' terms.
LOCAL_DEGREE = (3, 2)
PERTURBATION_DEGREE = (1, 1)
#: An imperfection-only term is kept when it reaches this fraction of max|B| in some node's box.
PERTURBATION_TOLERANCE = 3e-4


def _local_boxes(config: Config, ref_positions: np.ndarray):
    """Per reference node: centre (r_j, z_j) and half widths (h_r, h_z) of the mover-frame (r, z)
    its 24 copies reach over the widened working range of `field.field_domain` [m]."""
    wr = config.working_range
    half = 0.5 * (wr.gap_max - wr.gap_min)
    gap_lo, gap_hi = wr.gap_min - half, wr.gap_max + half
    xy, tilt = 1.5 * wr.xy_max, 1.5 * wr.tilt_max
    r = np.hypot(ref_positions[:, 0], ref_positions[:, 1])
    z_s = ref_positions[:, 2]
    h_r = np.full(len(r), math.sqrt(2) * xy + 2e-4)
    z_c = z_s - 0.5 * (gap_lo + gap_hi)
    h_z = 0.5 * (gap_hi - gap_lo) + math.sqrt(2) * tilt * (r + 0.5 * math.sqrt(2) * xy) + 1e-4
    return r, z_c, h_r, h_z


def _local_fit(model, keys, degree, r_c, z_c, h_r, h_z) -> np.ndarray:
    """(len(keys)·(dr+1)(dz+1), n_ref) Chebyshev coefficients of each term over each node's box."""
    d_r, d_z = degree
    x_r = np.cos(np.pi * (np.arange(d_r + 1) + 0.5) / (d_r + 1))
    x_z = np.cos(np.pi * (np.arange(d_z + 1) + 0.5) / (d_z + 1))
    inv_r = np.linalg.inv(np.polynomial.chebyshev.chebvander(x_r, d_r))
    inv_z = np.linalg.inv(np.polynomial.chebyshev.chebvander(x_z, d_z))
    rr = r_c[:, None, None] + h_r[:, None, None] * x_r[None, :, None]
    zz = z_c[:, None, None] + h_z[:, None, None] * x_z[None, None, :]
    rr, zz = np.broadcast_arrays(rr, zz)
    values = term_values(model, rr, zz, keys)
    out = np.empty((len(keys), d_r + 1, d_z + 1, len(r_c)))
    for i, key in enumerate(keys):
        out[i] = np.einsum("ka,jab,lb->klj", inv_r, values[key], inv_z)
    return out.reshape(-1, len(r_c))


def _node_field_function(keys, degrees, n_copies: int) -> ca.Function:
    """SX function: B (3×n_copies, mover frame) at n_copies points sharing one reference node's
    local coefficients. Inputs "q" (3×n_copies), "coef", "box" (r_c, z_c, h_r, h_z)."""
    n_coef = sum((dr + 1) * (dz + 1) for dr, dz in degrees)
    q = ca.SX.sym("q", 3, n_copies)
    coef = ca.SX.sym("coef", n_coef)
    box = ca.SX.sym("box", 4)
    harmonics = sorted({n for n, _, _ in keys})
    out = []
    for c in range(n_copies):
        x, y, z = q[0, c], q[1, c], q[2, c]
        r = ca.sqrt(x * x + y * y)
        inv_r = 1.0 / r
        c1, s1 = x * inv_r, y * inv_r
        decay = ca.exp(z * inv_r)
        xi = (r - box[0]) / box[2]
        eta = (z - box[1]) / box[3]
        d_r = max(d[0] for d in degrees)
        d_z = max(d[1] for d in degrees)
        t_r, t_z = _chebyshev(xi, d_r), _chebyshev(eta, d_z)
        powers = _power_chain(decay * c1, decay * s1, harmonics)
        comps = [0, 0, 0]
        i = 0
        for (n, comp, trig), (dr, dz) in zip(keys, degrees, strict=True):
            total = 0
            for k in range(dr + 1):
                inner = 0
                for ll in range(dz + 1):
                    inner += coef[i] * t_z[ll]
                    i += 1
                total += inner * t_r[k]
            comps[comp] += powers[n][trig] * total
        b_r, b_t, b_z = comps
        out.append(ca.vertcat(b_r * c1 - b_t * s1, b_r * s1 + b_t * c1, b_z))
    return ca.Function("node_field", [q, coef, box], [ca.horzcat(*out)], ["q", "coef", "box"], ["b"])


def local_coefficients(ideal, model, boxes, n_ref: int) -> tuple[list, list, np.ndarray]:
    """(keys, degrees, coef (n_coef, n_ref)): the node-local fits over each reference node's box
    (`_local_boxes`: r_c, z_c, h_r, h_z) of the ring's field model `model` (None: the ideal one,
    `ideal`), as `wrench_matrix_function` evaluates them: every term of the ideal ring at
    `LOCAL_DEGREE` (its value in `model`: the ideal terms take the imperfections' difference at
    the full local degree), then the terms only the imperfections excite at
    `PERTURBATION_DEGREE`, those whose bound over the boxes, Σ|c|·max e^{nz/r} (|T| ≤ 1), reaches
    `PERTURBATION_TOLERANCE` of the ideal ring's max|B|."""
    r_c, z_c, h_r, h_z = boxes
    keys = sorted(ideal.terms)
    degrees = [LOCAL_DEGREE] * len(keys)
    coef = [_local_fit(ideal if model is None else model, keys, LOCAL_DEGREE, r_c, z_c, h_r, h_z)]
    extra = [] if model is None else [k for k in sorted(model.terms) if k not in ideal.terms]
    if extra:
        c_extra = _local_fit(model, extra, PERTURBATION_DEGREE, r_c, z_c, h_r, h_z)
        size = (PERTURBATION_DEGREE[0] + 1) * (PERTURBATION_DEGREE[1] + 1)
        blocks = c_extra.reshape(len(extra), size, n_ref)
        reach = np.array(
            [
                np.max(np.sum(np.abs(b), axis=0) * np.exp(n * (z_c + h_z) / (r_c + h_r)))
                for (n, _, _), b in zip(extra, blocks, strict=True)
            ]
        )
        keep = reach >= PERTURBATION_TOLERANCE * ideal.b_max
        keys += [k for k, kp in zip(extra, keep, strict=True) if kp]
        degrees += [PERTURBATION_DEGREE] * int(keep.sum())
        coef.append(blocks[keep].reshape(-1, n_ref))
    return keys, degrees, np.concatenate(coef, axis=0)


@functools.lru_cache(maxsize=16)
def wrench_matrix_function(
    config: Config | None = None, imperfections: Imperfections | None = None
) -> ca.Function:
    """casadi.Function "wrench_matrix": "pose" (6×1: x, y, z [m], α, β, γ [rad]) → "gamma" (6×8).

    Column i: wrench (F_x, F_y, F_z [N], T_x, T_y, T_z [N·m]) on the mover, stator frame, torque
    about the pose origin, per ampere in phase i (Eq. 1–4), with config.quadrature.nodes Gauss
    nodes per axis. `imperfections` gives the true table's Γ (segment polarisation and turn errors).

    Speed: all 24 coils are copies of one, so each reference node's 24 copies share a node-local
    fit of the ring's terms over the small (r, z) box they reach (`_local_boxes`), degree
    `LOCAL_DEGREE` instead of the global series (and `PERTURBATION_DEGREE` for the terms only
    the imperfections excite); the φ dependence stays exact (wⁿ powers).
    """
    config = _config(config)
    nodes = coil_nodes(config, imperfections)
    n_coils = N_PHASES * COILS_PER_PHASE
    n_ref = len(nodes.positions) // n_coils
    # reorder to reference-node-major: column n_coils·j + coil
    order = np.arange(len(nodes.positions)).reshape(n_coils, n_ref).T.reshape(-1)
    positions, current, phase = nodes.positions[order], nodes.current[order], nodes.phase[order]
    ref = nodes.positions[:n_ref] @ _rz(-coil_azimuth(0, 0)).T
    r_c, z_c, h_r, h_z = _local_boxes(config, ref)

    ideal = field_model(config)
    model = None if imperfections is None else field_model(config, imperfections)
    keys, degrees, coef = local_coefficients(ideal, model, (r_c, z_c, h_r, h_z), n_ref)
    node_field = _node_field_function(tuple(keys), tuple(degrees), n_coils).map(n_ref)

    pose = ca.MX.sym("pose", 6)
    rot = rotation_matrix_sym(pose[3], pose[4], pose[5])
    t = pose[0:3]
    n = len(positions)
    arm = ca.DM(positions.T) - ca.repmat(t, 1, n)  # 3×n, stator frame
    arm_m = ca.mtimes(rot.T, arm)  # node positions in the mover frame
    b_m = node_field(arm_m, ca.DM(coef), ca.DM(np.stack([r_c, z_c, h_r, h_z])))
    gamma = _reaction_wrench(rot, arm_m, b_m, current, phase)
    return ca.Function("wrench_matrix", [pose], [gamma], ["pose"], ["gamma"])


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

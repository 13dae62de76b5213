"""Γ of any imperfect table of one geometry at many poses, without a graph or a compile per table.

Why. `wrench_matrix_function(config, imperfections)` (the reference) fits the imperfect ring's
field model (`field.fit_field_model`: ~2 s of least squares), refits it per reference node,
prunes the terms only the imperfections excite, and builds a CasADi graph of that structure:
seconds per table before the first evaluation, and a C compile (or the virtual machine, ~19 ms
per pose) per table. A Monte-Carlo sample needs Γ of its own table at a few hundred poses.

How. The same quadrature Γ (Eq. 1–4) on a structure fixed per geometry, the table's numbers
(`table_parameters`) as data:

- terms: the ideal ring's terms at `wrench.LOCAL_DEGREE` and EVERY other term the fit can make
  (harmonics n < n_fit, each component and cos/sin) at `wrench.PERTURBATION_DEGREE`; a term the
  reference does not keep has zero coefficients;
- numbers: the node-local coefficients, the node boxes, the node positions and the currents per
  ampere (turn errors, coil offsets), computed as the reference computes them;
- evaluation (`gamma_at_poses`): the 24 copies of a reference node share its coefficients, so
  B at the copies is one product per reference node, Re of (C_cos − i·C_sin) (rows: component
  and Chebyshev index (k, l); columns: harmonic) times the powers wⁿ = e^{nz/r}·e^{inφ} at the
  copies, then the Chebyshev basis in (r, z); numpy and BLAS over batches of poses, harmonics
  without a nonzero coefficient left out (~2 ms per pose on one core, where the reference's
  graph of the pruned terms takes ~19 ms in the VM).

The imperfect ring's field model is the reference's fit by linearity instead of a least squares
per table: B̂_n = Σ_c W[n, c]·K_{c,n} (`field` step 2) and the least squares of step 3 is linear
in its data, so the fit of the ring is Σ_c W[n, c]·K̂_{c,n} with K̂ the fit of the reference
segment's kernel (`perturbation._fitted_kernel`, once per geometry and process); the reference's
term selection and pruning are then applied as it applies them. Agreement with the reference:
to the rounding of the fits (tests/test_robustness_experiments_fast.py).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from mlrt_design.config import COILS_PER_PHASE, N_PHASES, Config
from mlrt_design.magnetics import field as _field
from mlrt_design.magnetics import wrench as _wrench
from mlrt_design.magnetics.geometry import (
    _rz,
    coil_azimuth,
    coil_nodes,
    rotation_matrix,
)
from mlrt_design.magnetics.imperfections import Imperfections
from mlrt_design.magnetics.perturbation import _fitted_kernel

__all__ = ["GammaParameters", "table_parameters", "imperfect_field_model", "gamma_at_poses", "POSE_BATCH"]

_N_COILS = N_PHASES * COILS_PER_PHASE
#: poses per batch of `gamma_at_poses` (fastest at a few: its arrays stay in the caches)
POSE_BATCH = 4


@dataclass(frozen=True, eq=False)
class GammaParameters:
    """The numbers of one table for `gamma_at_poses` (units SI).

    coef (n_coef, n_ref): node-local Chebyshev coefficients [T], the layout of `_structure`;
    box (4, n_ref): each reference node's (r_c, z_c, h_r, h_z) [m]; positions (3, n) [m] and
    current (3, n) [A·m per A]: the quadrature nodes, reference-node-major (`wrench`).
    """

    coef: np.ndarray
    box: np.ndarray
    positions: np.ndarray
    current: np.ndarray


@functools.lru_cache(maxsize=4)
def _structure(config: Config) -> tuple[tuple, tuple]:
    """(keys, degrees): the ideal ring's terms (sorted, `LOCAL_DEGREE`), then every other
    (n, comp, trig) with n < n_fit (sorted, `PERTURBATION_DEGREE`)."""
    ideal = sorted(_field.field_model(config).terms)
    n_fit = (_field.AZIMUTHS_PER_SEGMENT * config.magnets.n_segments // 2 + 1) // 2
    extra = [(n, q, t) for n in range(n_fit) for q in range(3) for t in range(2) if (n, q, t) not in ideal]
    keys = tuple(ideal) + tuple(extra)
    degrees = (_wrench.LOCAL_DEGREE,) * len(ideal) + (_wrench.PERTURBATION_DEGREE,) * len(extra)
    return keys, degrees


def _phase_order(config: Config) -> tuple[np.ndarray, np.ndarray]:
    """(order, phase): the reference-node-major order of the nodes and their phases."""
    nodes = coil_nodes(config)
    n_ref = len(nodes.positions) // _N_COILS
    order = np.arange(len(nodes.positions)).reshape(_N_COILS, n_ref).T.reshape(-1)
    return order, nodes.phase[order]


@functools.lru_cache(maxsize=2)
def _fitted_reference(config: Config) -> np.ndarray:
    """K̂ (n_fit, c, q, k, l): the reference segment's kernel fitted per harmonic, once per
    geometry and process (`perturbation._fitted_kernel`)."""
    return _fitted_kernel(config)[0]


def imperfect_field_model(config: Config, imperfections: Imperfections | None) -> _field.FieldModel:
    """The field model of the ring with `imperfections`: `field.fit_field_model`'s, with its least
    squares replaced by the fitted kernel (module docstring); the same terms and pruning
    (`field.field_model_by`)."""
    fitted = _fitted_reference(config)

    def by_linearity(n, design, rhs, sets, weight):
        fit_n = np.einsum("c,cqkl->qkl", weight, fitted[n])  # (q, k, l) complex
        return np.stack(
            [(fit_n[comp].real if trig == 0 else -fit_n[comp].imag).reshape(-1) for comp, trig in sets],
            axis=1,
        )

    return _field.field_model_by(config, imperfections, by_linearity)


def table_parameters(config: Config, imperfections: Imperfections | None) -> GammaParameters:
    """The numbers of the table with `imperfections` for `gamma_at_poses`: those of
    `wrench_matrix_function(config, imperfections)` (its local fits, boxes, kept terms, nodes),
    laid out on the fixed structure (zeros for the terms it does not keep)."""
    keys, degrees = _structure(config)
    nodes = coil_nodes(config, imperfections)
    n_ref = len(nodes.positions) // _N_COILS
    order, _ = _phase_order(config)
    ref = nodes.positions[:n_ref] @ _rz(-coil_azimuth(0, 0)).T
    boxes = _wrench._local_boxes(config, ref)
    ideal = _field.field_model(config)
    model = None if imperfections is None else imperfect_field_model(config, imperfections)
    kept, kept_degrees, local = _wrench.local_coefficients(ideal, model, boxes, n_ref)
    blocks, start = {}, 0
    for key, (dr, dz) in zip(kept, kept_degrees, strict=True):
        blocks[key], start = local[start : start + (dr + 1) * (dz + 1)], start + (dr + 1) * (dz + 1)
    coef = np.concatenate(
        [
            blocks.get(k, np.zeros(((d[0] + 1) * (d[1] + 1), n_ref)))
            for k, d in zip(keys, degrees, strict=True)
        ]
    )
    return GammaParameters(
        coef,
        np.stack(boxes),
        np.ascontiguousarray(nodes.positions[order].T),
        np.ascontiguousarray(nodes.current[order].T),
    )


@functools.lru_cache(maxsize=4)
def _groups(config: Config) -> tuple:
    """Per degree of `_structure`: (rows (keys, size) of its keys in the coefficients, (d_r, d_z),
    its harmonics, each key's column 2·index(n) + trig among their (Re, Im) powers, its component)."""
    keys, degrees = _structure(config)
    rows, start = [], 0
    for d in degrees:
        size = (d[0] + 1) * (d[1] + 1)
        rows.append(np.arange(start, start + size))
        start += size
    out = []
    for degree in sorted(set(degrees)):
        idx = [i for i, d in enumerate(degrees) if d == degree]
        harmonics = sorted({keys[i][0] for i in idx})
        column = np.array([2 * harmonics.index(keys[i][0]) + keys[i][2] for i in idx])
        comp = np.array([keys[i][1] for i in idx])
        out.append((np.stack([rows[i] for i in idx]), degree, np.array(harmonics), column, comp))
    return tuple(out)


def _coefficient_matrices(config: Config, coef: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per group of `_groups`: (the harmonics n with a nonzero coefficient, the complex matrix
    (n_ref, 3·(d_r+1)(d_z+1), n_h) of C_cos − i·C_sin, rows (component, k, l)): B's (k, l) part
    at a reference node's copies is Re of its product with the powers wⁿ."""
    out = []
    n_ref = coef.shape[1]
    for rows, (dr, dz), harmonics, column, comp in _groups(config):
        size = (dr + 1) * (dz + 1)
        g = np.zeros((n_ref, 3, size, len(harmonics)), dtype=complex)
        blocks = coef[rows]  # (keys, size, n_ref)
        for i in range(len(column)):
            sign = 1.0 if column[i] % 2 == 0 else -1j  # Re(wⁿ) = cos nφ·e^{nz/r}, Im(wⁿ) = sin
            g[:, comp[i], :, column[i] // 2] += sign * blocks[i].T
        used = np.any(g != 0.0, axis=(0, 1, 2))  # a term the table does not keep costs nothing
        out.append((harmonics[used], np.ascontiguousarray(g[..., used].reshape(n_ref, 3 * size, -1))))
    return out


def _chebyshev_rows(x: np.ndarray, degree: int) -> list[np.ndarray]:
    t = [np.ones_like(x), x]
    for _ in range(2, degree + 1):
        t.append(2 * x * t[-1] - t[-2])
    return t[: degree + 1]


def gamma_at_poses(config: Config, parameters: GammaParameters, poses: np.ndarray) -> np.ndarray:
    """Γ (N, 6, 8) [N/A, N·m/A] of the table `parameters` at `poses` (N, 6) [m, rad] (Eq. 1–4).

    Per node (mover frame q = Rᵀ(s − t)): B from its reference node's local series (module
    docstring); the wrench on the mover is the reaction, F = −Σ J·dV × B and
    T = −Σ q × (J·dV × B) per phase (rotated back by R), as in `wrench_matrix_function`.
    """
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    groups = _groups(config)
    mats = _coefficient_matrices(config, parameters.coef)
    _, phase = _phase_order(config)
    n_ref = parameters.coef.shape[1]
    r_c, z_c, h_r, h_z = (b[:, None] for b in parameters.box)  # (n_ref, 1)
    pos = parameters.positions.T.reshape(n_ref, _N_COILS, 3)  # reference-node-major
    cur = parameters.current.T.reshape(n_ref, _N_COILS, 3)
    incidence = np.zeros((n_ref, _N_COILS, N_PHASES))
    incidence[np.arange(len(phase)) // _N_COILS, np.arange(len(phase)) % _N_COILS, phase] = 1.0
    out = np.empty((len(poses), 6, N_PHASES))
    for start in range(0, len(poses), POSE_BATCH):
        batch = poses[start : start + POSE_BATCH]
        n_p = len(batch)
        rot = np.stack([rotation_matrix(*p[3:]) for p in batch])  # (P, 3, 3)
        # mover-frame arms and currents, (n_ref, copies·P, 3), the poses innermost
        arm = np.einsum("pba,jcpb->jcpa", rot, pos[:, :, None, :] - batch[None, None, :, :3]).reshape(
            n_ref, -1, 3
        )
        j_m = np.einsum("pba,jcb->jcpa", rot, cur).reshape(n_ref, -1, 3)
        x, y, z = arm[..., 0], arm[..., 1], arm[..., 2]
        r = np.sqrt(x * x + y * y)
        c1, s1 = x / r, y / r
        w = np.exp(z / r) * (c1 + 1j * s1)  # (n_ref, m)
        xi, eta = (r - r_c) / h_r, (z - z_c) / h_z
        # wⁿ = (w^8)^k·w^j, n = 8k + j, by multiplications (as the reference's power chain)
        n_max = max(int(h[-1]) for h, _ in mats if len(h))
        low = np.empty((n_ref, 8, w.shape[1]), dtype=complex)
        low[:, 0] = 1.0
        for j in range(1, 8):
            np.multiply(low[:, j - 1], w, out=low[:, j])
        high = np.empty((n_ref, n_max // 8 + 1, w.shape[1]), dtype=complex)
        high[:, 0] = 1.0
        if high.shape[1] > 1:
            np.multiply(low[:, 7], w, out=high[:, 1])
        for k in range(2, high.shape[1]):
            np.multiply(high[:, k - 1], high[:, 1], out=high[:, k])
        b_cyl = np.zeros((n_ref, 3, w.shape[1]))
        for (_, (dr, dz), _, _, _), (harmonics, g) in zip(groups, mats, strict=True):
            if not len(harmonics):
                continue
            powers = np.empty((n_ref, len(harmonics), w.shape[1]), dtype=complex)
            for i, n in enumerate(harmonics):
                np.multiply(high[:, n // 8], low[:, n % 8], out=powers[:, i])
            h = np.matmul(g, powers).real.reshape(n_ref, 3, (dr + 1) * (dz + 1), -1)
            t_r = _chebyshev_rows(xi, dr)
            t_z = _chebyshev_rows(eta, dz)
            basis = np.stack([tr * tz for tr in t_r for tz in t_z], axis=1)  # (n_ref, (k, l), m)
            b_cyl += np.sum(h * basis[:, None], axis=2)
        b_r, b_t, b_z = b_cyl[:, 0], b_cyl[:, 1], b_cyl[:, 2]
        b = np.stack([b_r * c1 - b_t * s1, b_r * s1 + b_t * c1, b_z], axis=-1)
        df = np.cross(j_m, b)  # force on the coil per node, mover frame
        dt = np.cross(arm, df)
        per = np.concatenate([df, dt], axis=-1).reshape(n_ref, _N_COILS, n_p, 6)
        summed = np.einsum("jcpa,jcf->paf", per, incidence)  # (P, 6, 8), mover frame
        out[start : start + n_p, 0:3] = -np.einsum("pab,pbf->paf", rot, summed[:, 0:3])
        out[start : start + n_p, 3:6] = -np.einsum("pab,pbf->paf", rot, summed[:, 3:6])
    return out

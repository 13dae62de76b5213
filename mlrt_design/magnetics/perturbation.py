"""Γ of many imperfect tables at a fixed set of poses, without building a Γ per table.

Why. `wrench_matrix_function(config, imperfections)` fits a field model of the imperfect ring
and builds a CasADi graph: seconds per table. A Monte-Carlo study needs Γ of thousands of
tables at a handful of poses. Both the field and Γ are linear in what the imperfections change:

- the ring's field depends on the segments' polarisations m_k only through the harmonic weights
  W[n, c] = Σ_k m_{k,c}·e^{−inθ_k} (`field.fit_field_model`, step 2), linearly: the fitted
  kernel K_{c,q,n}(r, z) of the reference segment times W, summed over n and c;
- each coil's wrench is linear in the field at its nodes and in its turns;
- a coil displaced by δ (stator frame) sees the mover displaced by −δ: its wrench at pose p is
  the ideal coil's at p − δ (force and torque about the pose origin are translation invariant).

So a `GammaBasis` holds, for every pose, coil, harmonic n, local component c and the real and
imaginary part of W, the wrench on the mover per unit weight (and its derivatives in the
translation, by central differences); a table's Γ is one tensor contraction with its W, turns
and coil offsets. The basis is built once per geometry and pose set (tens of seconds, from the
geometry's cached kernel: no Magpylib solve) and cached on disk.

Accuracy. The kernel is fitted without pruning (`field.TOLERANCE` drops terms of the shipped
models), and evaluated at the nodes directly (no node-local refit), so it agrees with
`wrench_matrix_function` to that function's own fit error (tested); the translation enters by a
Taylor expansion: second order in z (the air-gap offset, ≲ 0.5 mm) and first order in x, y
(coil placement errors of ~0.1 mm), whose remainders are ~(k·Δ)³/6 and (k·Δ)²/2 relative, with
k = p/r ≈ 0.2 mm⁻¹ the pattern's wavenumber: below 1e-4.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

import numpy as np

from mlrt_design._codegen import cache_dir, cached_array
from mlrt_design.config import COILS_PER_PHASE, N_PHASES, Config
from mlrt_design.magnetics import field as _field
from mlrt_design.magnetics.geometry import coil_nodes, ideal_polarization_local, rotation_matrix
from mlrt_design.magnetics.imperfections import Imperfections

__all__ = ["GammaBasis", "gamma_basis", "TRANSLATION_STEP"]

#: step of the central differences in the translation [m]
TRANSLATION_STEP = 2.5e-4
_BASIS_VERSION = 1
_N_COILS = N_PHASES * COILS_PER_PHASE
#: translation offsets of the basis levels: 0, ±h x, ±h y, ±h z (in units of TRANSLATION_STEP)
_LEVELS = np.array([[0, 0, 0], [1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], float)


def _fitted_kernel(config: Config) -> tuple[np.ndarray, tuple, np.ndarray]:
    """(coef (n, c, q, k, l) complex, domain, scale (n,)): the reference segment's kernel fitted
    per harmonic as e^{nz/r}·Chebyshev series, as `field.fit_field_model` fits a ring (unpruned)."""
    domain = _field.field_domain(config)
    kernel = _field._kernel(config, domain)  # (c, q, n, i_r, i_z)
    m = _field.AZIMUTHS_PER_SEGMENT * config.magnets.n_segments
    n_harm = m // 2 + 1
    n_fit = n_harm // 2  # as fit_field_model: the harmonics near m/2 alias
    rs, zs, v_rz = _field.fit_grid(domain)
    dr, dz = _field.DEGREE_R, _field.DEGREE_Z
    coef = np.empty((n_fit, 3, 3, dr + 1, dz + 1), dtype=complex)
    for n in range(n_fit):
        design = np.exp(n * zs[None, :] / rs[:, None]).reshape(-1)[:, None] * v_rz
        rhs = kernel[:, :, n].reshape(9, -1).T
        c = _field._least_squares(design, rhs.real) + 1j * _field._least_squares(design, rhs.imag)
        coef[n] = c.T.reshape(3, 3, dr + 1, dz + 1)
    ns = np.arange(n_fit)
    scale = np.where((ns == 0) | (ns == m // 2), 1.0, 2.0)
    return coef, domain, scale


def _node_maps(cur: np.ndarray, arm: np.ndarray) -> np.ndarray:
    """(nodes, 6, 3): the wrench on the mover from the field B at each node (mover frame):
    F = −cur × B, T = −arm × (cur × B) (Eq. 1, 4; the reaction to the force on the coil)."""

    def skew(v):
        o = np.zeros((len(v), 3, 3))
        o[:, 0, 1], o[:, 0, 2], o[:, 1, 2] = -v[:, 2], v[:, 1], -v[:, 0]
        return o - o.transpose(0, 2, 1)

    c = skew(cur)
    return -np.concatenate([c, skew(arm) @ c], axis=1)


def _coil_wrenches(config: Config, poses: np.ndarray, coef, domain, scale, block: int = 8) -> np.ndarray:
    """(P, 6, coils, n, c, 2): wrench on the mover per unit Re W[n, c] (…, 0) and Im W (…, 1)."""
    r_lo, r_hi, z_lo, z_hi = domain
    nodes = coil_nodes(config)
    n_fit, _, _, dr1, dz1 = coef.shape
    per_coil = len(nodes.coil) // _N_COILS
    if not np.array_equal(nodes.coil, np.repeat(np.arange(_N_COILS), per_coil)):
        raise RuntimeError("coil_nodes must list each coil's nodes as one block")  # pragma: no cover
    # (k, n, c, q, l): per harmonic block, the r-series is one BLAS product per part (below)
    coef_k = coef.transpose(3, 0, 1, 2, 4)  # (k, n, c, q, l)
    out = np.zeros((len(poses), 6, _N_COILS, n_fit, 3, 2))
    for ip, pose in enumerate(poses):
        rot = rotation_matrix(*pose[3:])
        arm = (nodes.positions - pose[:3]) @ rot  # mover frame, one node per row
        maps = _node_maps(nodes.current @ rot, arm).reshape(_N_COILS, per_coil, 6, 3)
        r = np.hypot(arm[:, 0], arm[:, 1])
        phi = np.arctan2(arm[:, 1], arm[:, 0])
        z = arm[:, 2]
        vr = np.polynomial.chebyshev.chebvander((2 * r - (r_lo + r_hi)) / (r_hi - r_lo), dr1 - 1)
        vz = np.polynomial.chebyshev.chebvander((2 * z - (z_lo + z_hi)) / (z_hi - z_lo), dz1 - 1)
        cphi, sphi = np.cos(phi), np.sin(phi)
        for n0 in range(0, n_fit, block):
            ns = np.arange(n0, min(n0 + block, n_fit))
            ck = coef_k[:, ns].reshape(dr1, -1)
            # the r-series then the z-series, real and imaginary parts apart: the complex
            # (nodes, n·c·q·l) product would cost three times as much in temporaries
            shape = (len(r), len(ns), 3, 3, dz1)
            k_re = np.einsum("pncql,pl->pncq", (vr @ ck.real).reshape(shape), vz)
            k_im = np.einsum("pncql,pl->pncq", (vr @ ck.imag).reshape(shape), vz)
            k = k_re + 1j * k_im
            e = (scale[ns] * np.exp(np.outer(z / r, ns) + 1j * np.outer(phi, ns)))[:, :, None, None] * k
            # B = Re W·Re E − Im W·Im E: the field per unit Re W and per unit Im W, cylindrical q
            b_cyl = np.stack([e.real, -e.imag], axis=3)  # (p, n, c, part, q)
            b = np.stack(
                [
                    b_cyl[..., 0] * cphi[:, None, None, None] - b_cyl[..., 1] * sphi[:, None, None, None],
                    b_cyl[..., 0] * sphi[:, None, None, None] + b_cyl[..., 1] * cphi[:, None, None, None],
                    b_cyl[..., 2],
                ],
                axis=-1,
            ).reshape(_N_COILS, per_coil, len(ns), 3, 2, 3)
            w = np.einsum("jmax,jmncix->ajnci", maps, b, optimize=True)  # mover frame
            sl = slice(ns[0], ns[-1] + 1)
            out[ip, 0:3, :, sl] = np.einsum("ay,yjnci->ajnci", rot, w[0:3])
            out[ip, 3:6, :, sl] = np.einsum("ay,yjnci->ajnci", rot, w[3:6])
    return out


@dataclass(frozen=True, eq=False)
class GammaBasis:
    """Per-unit-weight coil wrenches at fixed poses: Γ of any imperfect table by contraction.

    poses (P, 6) [m, rad]; basis (levels, P, 6, coils, n, c, 2) at the translation levels
    `_LEVELS`·`TRANSLATION_STEP`; phase (coils,) each coil's phase; turns the nominal turns.
    """

    poses: np.ndarray
    basis: np.ndarray
    phase: np.ndarray
    turns: float
    theta: np.ndarray
    n_harmonics: int
    step: float = TRANSLATION_STEP

    def weights(self, local: np.ndarray) -> np.ndarray:
        """W[n, c] = Σ_k m_{k,c}·e^{−inθ_k} (n < n_harmonics) of local polarisations (segments, 3) [T]."""
        phase = np.exp(-1j * np.outer(np.arange(self.n_harmonics), self.theta))
        return phase @ np.asarray(local, dtype=float)

    def gamma(self, imperfections: Imperfections | None, local_ideal: np.ndarray, offset=(0.0, 0.0, 0.0)):
        """Γ (P, 6, 8) [N/A, N·m/A] of the table with `imperfections` at poses + `offset` (3,) [m].

        `local_ideal`: the ideal ring's local polarisations (`geometry.ideal_polarization_local`).
        The coils' offsets (``imperfections.coil_offset``) move each coil by its own δ.
        """
        local = local_ideal if imperfections is None else imperfections.apply_to_polarization(local_ideal)
        w = self.weights(local)
        wr = np.stack([w.real, w.imag], axis=-1)  # (n, c, 2)
        # per level, pose, row, coil: contract over (n, c, part)
        per_coil = np.einsum("lprjnci,nci->lprj", self.basis, wr, optimize=True)
        delta = np.broadcast_to(np.asarray(offset, dtype=float), (per_coil.shape[-1], 3)).copy()
        turns = np.ones(per_coil.shape[-1])
        if imperfections is not None:
            turns = 1.0 + np.asarray(imperfections.turns) / self.turns
            if imperfections.coil_offset is not None:
                delta -= np.asarray(imperfections.coil_offset)
        h = self.step
        c0 = per_coil[0]
        dx = (per_coil[1] - per_coil[2]) / (2 * h)
        dy = (per_coil[3] - per_coil[4]) / (2 * h)
        dz = (per_coil[5] - per_coil[6]) / (2 * h)
        dzz = (per_coil[5] - 2 * c0 + per_coil[6]) / h**2
        moved = c0 + delta[:, 0] * dx + delta[:, 1] * dy + delta[:, 2] * dz + 0.5 * delta[:, 2] ** 2 * dzz
        moved = moved * turns
        out = np.zeros((moved.shape[0], 6, N_PHASES))
        np.add.at(out, (slice(None), slice(None), self.phase), moved)
        return out


def _basis_key(config: Config, poses: np.ndarray) -> str:
    d = config.to_dict()
    blob = (
        json.dumps(
            [
                _BASIS_VERSION,
                d["magnets"],
                d["coils"],
                d["quadrature"],
                TRANSLATION_STEP,
                _field._kernel_key(config, _field.field_domain(config)),
            ],
            sort_keys=True,
        ).encode()
        + np.ascontiguousarray(poses, dtype=float).tobytes()
    )
    return hashlib.sha256(blob).hexdigest()[:20]


def _build_basis(config: Config, poses: np.ndarray) -> np.ndarray:
    """(levels, P, 6, coils, n, c, 2): `_coil_wrenches` at the translation levels `_LEVELS`."""
    coef, domain, scale = _fitted_kernel(config)
    levels = [
        _coil_wrenches(config, poses + np.r_[lv * TRANSLATION_STEP, 0, 0, 0], coef, domain, scale)
        for lv in _LEVELS
    ]
    return np.stack(levels)


def gamma_basis(config: Config, poses: np.ndarray) -> GammaBasis:
    """The `GammaBasis` of the geometry of `config` at `poses` (N, 6) [m, rad], disk-cached.

    Parameters
    ----------
    config : Config
        Geometry (magnets, coils, quadrature).
    poses : array_like, shape (N, 6)
        x, y, z [m], α, β, γ [rad] of the mover.

    Returns
    -------
    GammaBasis
        ``.gamma(imperfections, local_ideal, offset)`` gives Γ (N, 6, 8) [N/A, N·m/A].

    References
    ----------
    .. [1] F. Xu, K. Zhang, X. Xu, Sensors 22 (2022) 4270, Sect. 2, Eq. 1–6 (Γ by superposition).
    """
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    nodes = coil_nodes(config)
    phase = np.array([nodes.phase[np.flatnonzero(nodes.coil == j)[0]] for j in range(_N_COILS)])
    theta = 2 * np.pi * np.arange(config.magnets.n_segments) / config.magnets.n_segments
    path = cache_dir() / f"gamma_basis_{_basis_key(config, poses)}.npy"
    # one process builds it; another that needs it meanwhile (a pool, a test worker) waits
    basis = cached_array(path, lambda: _build_basis(config, poses))
    return GammaBasis(poses, basis, phase, float(config.coils.turns), theta, basis.shape[4])


def ideal_local(config: Config) -> np.ndarray:
    """The ideal ring's local polarisations (segments, 3) [T] (re-exported for `GammaBasis.gamma`)."""
    return ideal_polarization_local(config)

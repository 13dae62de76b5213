"""Geometry of the machine: magnet segments, coils and the coil-volume quadrature nodes (Eq. 1).

Frames (publication Sect. 2; assumed conventions in docs/assumptions.md): stator frame with the coils' upper faces at z = coils.top_z; mover frame
with its origin at the centre of the ring's lower face; R(α, β, γ) = Rz(γ)·Ry(β)·Rx(α), a point
q of the mover sits at t + R·q in the stator frame, t = (x, y, z).

Coil model. Each coil is a fan-shaped loop: two radial legs at azimuth ψ ± span/2 and two arcs
at the centreline radii coils.r_inner and coils.r_outer, with a rectangular conductor bundle
(width w in the coil plane, height h along z) swept along that centreline. The bundle is the
family of filaments at in-plane offset u ∈ [−w/2, w/2] (positive towards the coil's inside)
and height; the filament at offset u is the offset curve of the centreline (legs parallel to
the radial lines at distance u, arcs of radius r_inner + u and r_outer − u) and the pieces meet
where the offset curves intersect (mitred corners). The volume is therefore tiled exactly and
the current density J = turns·I/(w·h) runs along the filament. Gauss–Legendre quadrature with
N nodes per axis (length, width, height) on each of the four pieces: 4·N³ nodes per coil.
Winding sign +1: current counter-clockwise seen from +z (outer arc in +e_φ).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np

from mlrt_design.config import COIL_PITCH, COILS_PER_PHASE, N_PHASES, PHASE_PITCH, Config

__all__ = [
    "MagnetSegment",
    "Coil",
    "CoilNodes",
    "magnet_segments",
    "coils",
    "coil_nodes",
    "coil_azimuth",
    "default_config",
    "ideal_polarization_local",
    "rotation_matrix",
]


@dataclass(frozen=True)
class MagnetSegment:
    """One annular-sector magnet (mover frame). Lengths [m], angles [rad], polarisation [T]."""

    r_inner: float
    r_outer: float
    height: float
    phi_start: float
    phi_end: float
    z_bottom: float
    polarization: tuple[float, float, float]
    """polarisation J = μ0·M, Cartesian mover-frame components [T]"""

    @property
    def phi_center(self) -> float:
        """azimuth of the segment's centre [rad]"""
        return 0.5 * (self.phi_start + self.phi_end)


@dataclass(frozen=True)
class Coil:
    """One stator coil: phase (0–7), sign (±1), turns, bundle width/height [m], centreline (K×3) [m]."""

    index: int
    phase: int
    sign: int
    turns: float
    width: float
    height: float
    azimuth: float
    """azimuth ψ of the coil's symmetry axis [rad], stator frame"""
    centerline: np.ndarray
    """(K, 3) vertices of the closed centreline loop (first vertex repeated last) [m], stator frame"""

    def __hash__(self):
        return hash((self.index, self.phase, self.sign, self.turns))

    def __eq__(self, other):
        return isinstance(other, Coil) and self.index == other.index and self.turns == other.turns


@dataclass(frozen=True)
class CoilNodes:
    """Quadrature nodes of all coils (stator frame), per ampere of phase current.

    positions (n, 3) [m]; current (n, 3) = sign·turns/(w·h)·ê·weight [A·m per A] so that the
    Lorentz force on the coil is Σ current × B [N per A]; coil (n,) and phase (n,) indices.
    """

    positions: np.ndarray
    current: np.ndarray
    coil: np.ndarray
    phase: np.ndarray


@functools.lru_cache(maxsize=1)
def default_config() -> Config:
    """The default `Config()`, built once (it is frozen; building one costs ~0.3 ms)."""
    return Config()


def _config(params: Config | None) -> Config:
    if params is None:
        return default_config()
    if not isinstance(params, Config):
        from mlrt_design.errors import MlrtInputError

        raise MlrtInputError(
            f"`params` must be a mlrt_design.config.Config or None; got {type(params).__name__}"
        )
    return params


def rotation_matrix(alpha: float, beta: float, gamma: float) -> np.ndarray:
    """R = Rz(γ)·Ry(β)·Rx(α) (mover → stator), numpy (3, 3)."""
    ca_, sa = math.cos(alpha), math.sin(alpha)
    cb, sb = math.cos(beta), math.sin(beta)
    cg, sg = math.cos(gamma), math.sin(gamma)
    rx = np.array([[1, 0, 0], [0, ca_, -sa], [0, sa, ca_]])
    ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    rz = np.array([[cg, -sg, 0], [sg, cg, 0], [0, 0, 1]])
    return rz @ ry @ rx


def ideal_polarization_local(config: Config) -> np.ndarray:
    """(n_segments, 3) ideal polarisation of each segment in its local (e_r, e_θ, e_z) basis [T].

    Axial–tangential Halbach pattern: B_r·(sin(pθ_k)·e_θ + cos(pθ_k)·e_z), θ_k = 2πk/n (the assumed default
    pattern: docs/assumptions.md).
    """
    mr = config.magnets
    theta = 2 * np.pi * np.arange(mr.n_segments) / mr.n_segments
    p = mr.pole_pairs
    return mr.remanence * np.stack([np.zeros_like(theta), np.sin(p * theta), np.cos(p * theta)], axis=1)


def magnet_segments(params: Config | None = None, imperfections=None) -> list[MagnetSegment]:
    """The ring as `MagnetSegment`s (mover frame), with `imperfections` applied if given."""
    config = _config(params)
    mr = config.magnets
    local = ideal_polarization_local(config)
    if imperfections is not None:
        local = imperfections.apply_to_polarization(local)
    half = math.pi / mr.n_segments
    out = []
    for k in range(mr.n_segments):
        theta = 2 * math.pi * k / mr.n_segments
        c, s = math.cos(theta), math.sin(theta)
        m_r, m_t, m_z = local[k]
        pol = (float(c * m_r - s * m_t), float(s * m_r + c * m_t), float(m_z))
        out.append(MagnetSegment(mr.r_inner, mr.r_outer, mr.height, theta - half, theta + half, 0.0, pol))
    return out


def coil_azimuth(phase: int, q: int) -> float:
    """ψ = φ_i + q·π/12 with φ_i = (i − 1)·π/4 (phase = i − 1) [rad] (publication Sect. 2, Eq. 2)."""
    return phase * PHASE_PITCH + q * COIL_PITCH


def _centerline_local(config: Config, points_per_arc: int = 16) -> np.ndarray:
    cs = config.coils
    a = 0.5 * cs.span
    z = cs.top_z - 0.5 * cs.bundle_height
    outer = np.linspace(-a, a, points_per_arc)
    inner = outer[::-1]
    pts = [(cs.r_outer * math.cos(t), cs.r_outer * math.sin(t)) for t in outer]
    pts += [(cs.r_inner * math.cos(t), cs.r_inner * math.sin(t)) for t in inner]
    pts.append(pts[0])
    arr = np.array(pts)
    return np.column_stack([arr, np.full(len(arr), z)])


def _rz(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def coils(params: Config | None = None, imperfections=None) -> list[Coil]:
    """The 24 coils (stator frame); coil index = 3·phase + q, sign from coils.winding_signs."""
    config = _config(params)
    cs = config.coils
    local = _centerline_local(config)
    out = []
    for phase in range(N_PHASES):
        for q in range(COILS_PER_PHASE):
            index = COILS_PER_PHASE * phase + q
            psi = coil_azimuth(phase, q)
            turns = float(cs.turns)
            if imperfections is not None:
                turns += imperfections.turns[index]
            out.append(
                Coil(
                    index=index,
                    phase=phase,
                    sign=cs.winding_signs[q],
                    turns=turns,
                    width=cs.bundle_width,
                    height=cs.bundle_height,
                    azimuth=psi,
                    centerline=local @ _rz(psi).T,
                )
            )
    return out


@functools.lru_cache(maxsize=32)
def _reference_coil_nodes(
    r_in: float, r_out: float, span: float, w: float, h: float, top_z: float, n: int
) -> tuple[np.ndarray, np.ndarray]:
    """Nodes of one coil at ψ = 0, sign +1, one turn per unit area: (positions, J·dV direction)."""
    x, wg = np.polynomial.legendre.leggauss(n)
    a = 0.5 * span
    pos, cur = [], []
    for iu, xu in enumerate(x):
        u = 0.5 * w * xu
        for ih, xh in enumerate(x):
            z = top_z - 0.5 * h + 0.5 * h * xh
            w_cross = 0.25 * w * h * wg[iu] * wg[ih] / (w * h)  # area weight × current density 1/(w h)
            rho_i, rho_o = r_in + u, r_out - u
            # arcs: outer runs +e_φ, inner −e_φ; they end where they meet the legs' offset lines
            for rho, direction in ((rho_o, 1.0), (rho_i, -1.0)):
                lim = a - math.asin(u / rho)
                for il, xl in enumerate(x):
                    t = lim * xl
                    pos.append((rho * math.cos(t), rho * math.sin(t), z))
                    weight = w_cross * wg[il] * lim * rho
                    cur.append((-math.sin(t) * direction * weight, math.cos(t) * direction * weight, 0.0))
            # legs: at +a inward (−e_r), at −a outward (+e_r); offset u towards the inside
            s_lo, s_hi = math.sqrt(rho_i**2 - u**2), math.sqrt(rho_o**2 - u**2)
            for side in (1.0, -1.0):
                ang = side * a
                er = np.array([math.cos(ang), math.sin(ang)])
                inward = side * np.array([math.sin(ang), -math.cos(ang)])
                for il, xl in enumerate(x):
                    s = 0.5 * (s_lo + s_hi) + 0.5 * (s_hi - s_lo) * xl
                    p2 = s * er + u * inward
                    pos.append((p2[0], p2[1], z))
                    weight = w_cross * wg[il] * 0.5 * (s_hi - s_lo)
                    d = -side * er * weight
                    cur.append((d[0], d[1], 0.0))
    return np.array(pos), np.array(cur)


def coil_nodes(params: Config | None = None, imperfections=None, nodes: int | None = None) -> CoilNodes:
    """Quadrature nodes of all 24 coils, N = `nodes` (default config.quadrature.nodes) per axis."""
    config = _config(params)
    cs = config.coils
    n = config.quadrature.nodes if nodes is None else nodes
    ref_pos, ref_cur = _reference_coil_nodes(
        cs.r_inner, cs.r_outer, cs.span, cs.bundle_width, cs.bundle_height, cs.top_z, n
    )
    pos, cur, coil_idx, phase_idx = [], [], [], []
    offsets = getattr(imperfections, "coil_offset", None)
    for coil in coils(config, imperfections):
        rot = _rz(coil.azimuth)
        shift = np.zeros(3) if offsets is None else np.asarray(offsets[coil.index], dtype=float)
        pos.append(ref_pos @ rot.T + shift)
        cur.append(coil.sign * coil.turns * (ref_cur @ rot.T))
        coil_idx.append(np.full(len(ref_pos), coil.index))
        phase_idx.append(np.full(len(ref_pos), coil.phase))
    return CoilNodes(
        np.concatenate(pos), np.concatenate(cur), np.concatenate(coil_idx), np.concatenate(phase_idx)
    )

"""Newton's third law for Γ: Magpylib's force on the MAGNETS from one phase's coils against Γ.

The model never forms the force on the ring: Γ is the reaction −Σ J×B at the coils' volume
nodes. Here the force and torque on the ring (the mover) come the other way round, from
`magpylib.getFT` with the coils as the field source and the 56 `CylinderSegment`s as the meshed
target (force = (∇B)·m summed over dipole cells). The coil bundles are built independently of
`coil_nodes`: each coil of the phase is n_f × n_f Gauss–Legendre filaments across its
5 mm × 8 mm cross-section, each a closed `Polyline` that is the mitred inward offset (by u) of
`coils(config)[k].centerline` at height z, carrying sign·turns·w_u·w_z/4 of the 1 A.
"""

import numpy as np
import pytest

magpylib = pytest.importorskip("magpylib")
from scipy.spatial.transform import Rotation  # noqa: E402

from mlrt_design.magnetics import coils, magnet_segments, wrench_matrix  # noqa: E402
from mlrt_design.magnetics.geometry import rotation_matrix  # noqa: E402

PHASE = 1
FILAMENTS = 2  # per axis of the bundle cross-section
FINE_MESH = (3, 6, 8)  # (n_phi, n_r, n_h) cells per segment near the phase's coils
FAR_MESH = (1, 1, 1)  # segments more than 20° outside the phase's coils
WINDOW = np.radians(20.0)


def _offset_loop(centerline: np.ndarray, u: float) -> np.ndarray:
    """(K, 2) mitred offset by u towards the inside of the closed CCW polygon `centerline`
    (first vertex repeated last): each edge moves by u along its left normal; vertices are
    where neighbouring offset edges meet, p + u·(n₋ + n₊)/(1 + n₋·n₊)."""
    p = centerline[:-1, :2]
    d = np.roll(p, -1, axis=0) - p
    d /= np.linalg.norm(d, axis=1)[:, None]
    n = np.column_stack([-d[:, 1], d[:, 0]])  # left normal = inward for a CCW loop
    n_prev = np.roll(n, 1, axis=0)
    q = p + u * (n_prev + n) / (1.0 + np.sum(n_prev * n, axis=1))[:, None]
    return np.vstack([q, q[:1]])


def _phase_filaments(config, phase: int, n_f: int):
    """The coils of `phase` at 1 A as a Magpylib Collection of Gauss–Legendre filament loops."""
    x, w = np.polynomial.legendre.leggauss(n_f)
    loops = []
    for coil in coils(config):
        if coil.phase != phase:
            continue
        z_mid = coil.centerline[0, 2]
        for xu, wu in zip(x, w, strict=True):
            loop = _offset_loop(coil.centerline, 0.5 * coil.width * xu)
            for xz, wz in zip(x, w, strict=True):
                z = np.full(len(loop), z_mid + 0.5 * coil.height * xz)
                loops.append(
                    magpylib.current.Polyline(
                        current=coil.sign * coil.turns * 0.25 * wu * wz, vertices=np.column_stack([loop, z])
                    )
                )
    return magpylib.Collection(loops)


def _ring(config, pose):
    """The 56 segments as one Collection (one rigid target) at `pose`, plus its meshing dict."""
    segments = magnet_segments(config)
    ring = magpylib.Collection(
        [
            magpylib.magnet.CylinderSegment(
                polarization=s.polarization,
                dimension=(s.r_inner, s.r_outer, s.height, np.degrees(s.phi_start), np.degrees(s.phi_end)),
                position=(0.0, 0.0, s.z_bottom + 0.5 * s.height),
            )
            for s in segments
        ]
    )
    ring.rotate(Rotation.from_matrix(rotation_matrix(*pose[3:])), anchor=(0.0, 0.0, 0.0))
    ring.move(pose[:3])
    psi = [c.azimuth for c in coils(config) if c.phase == PHASE]
    half_span = 0.5 * config.coils.span
    lo, hi = min(psi) - half_span - WINDOW, max(psi) + half_span + WINDOW
    meshing = {}
    for s, obj in zip(segments, ring.children, strict=True):
        centre = (s.phi_center + pose[5]) % (2 * np.pi)
        meshing[obj] = FINE_MESH if lo < centre < hi else FAR_MESH
    return ring, meshing


@pytest.mark.parametrize("gamma", [0.0, 0.1])
def test_force_on_the_magnets_is_the_reaction_gamma_predicts(default_config, gamma):
    """Magpylib's (F, T about the pose origin) on the ring from phase 1 at 1 A = Γ[:, 1], every
    entry within 5 % of its block's (force, torque) largest |entry|.

    Tolerance from a convergence check at γ = 0 (F_x [N/A]; the other entries alike):
    ring meshing (3,6,8) → (4,8,12) → (6,12,16): 3.541 → 3.514 → 3.493 (−1.4 % from the
    first to the last, decreasing like h²; Richardson from (3,6,8)/(6,12,16): 3.478);
    filaments 2² → 3² per coil: +0.16 % (F_z +0.34 %); segments > 20° away meshed (1,1,1)
    instead of (4,8,12): < 0.05 %; model 3.494 (N = 3), 3.484 (N = 6). Measured model − reference:
    1.5 % (forces) / 1.3 % (torques) at γ = 0, 2.0 % / 2.0 % at γ = 0.1, of the block's largest. So the reference used here is
    ≈ 1.8 % high from meshing, and 5 % ≈ 3× that error while a wrong reaction sign, a missing
    coil or a wrong torque pivot would miss by far more. Runtime ≈ 2–3 s per pose."""
    config = default_config
    pose = np.array([0.0, 0.0, 3.0e-3, 0.0, 0.0, gamma])
    ring, meshing = _ring(config, pose)
    force, torque = magpylib.getFT(
        _phase_filaments(config, PHASE, FILAMENTS), ring, meshing=meshing, pivot=pose[:3]
    )
    reference = np.concatenate([force, torque])
    model = wrench_matrix(tuple(pose), config, exact=True)[:, PHASE]
    for block in (slice(0, 3), slice(3, 6)):
        scale = np.max(np.abs(reference[block]))
        np.testing.assert_array_less(np.abs(model[block] - reference[block]), 0.05 * scale)

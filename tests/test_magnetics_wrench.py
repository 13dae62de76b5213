"""Γ(p) (Eq. 1–4): against Magpylib's exact field at the same quadrature nodes, and physics."""

import math

import magpylib
import numpy as np
import pytest

from mlrt_design.errors import MlrtInputError
from mlrt_design.magnetics import (
    coil_nodes,
    flux_density,
    magnet_segments,
    wrench_jacobian_function,
    wrench_matrix,
    wrench_matrix_function,
)
from mlrt_design.magnetics.geometry import rotation_matrix

NOMINAL = (0.0, 0.0, 3.0e-3, 0.0, 0.0, 0.0)


def _magpylib_gamma(config, pose):
    """Γ by the model's quadrature nodes (Eq. 1) with Magpylib's exact B of the 56 segments."""
    ring = magpylib.Collection(
        [
            magpylib.magnet.CylinderSegment(
                polarization=s.polarization,
                dimension=(s.r_inner, s.r_outer, s.height, np.degrees(s.phi_start), np.degrees(s.phi_end)),
                position=(0.0, 0.0, s.z_bottom + 0.5 * s.height),
            )
            for s in magnet_segments(config)
        ]
    )
    nodes = coil_nodes(config)
    rot = rotation_matrix(*pose[3:])
    arm = nodes.positions - np.asarray(pose[:3])
    b = ring.getB(arm @ rot) @ rot.T
    df = np.cross(nodes.current, b)  # on the coils
    dt = np.cross(arm, df)
    gamma = np.zeros((6, 8))
    for i in range(8):
        sel = nodes.phase == i
        gamma[:3, i] = -df[sel].sum(axis=0)
        gamma[3:, i] = -dt[sel].sum(axis=0)
    return gamma


def _assert_blocks_close(gamma, ref, tol):
    for block in (slice(0, 3), slice(3, 6)):
        scale = np.max(np.abs(ref[block]))
        np.testing.assert_array_less(np.abs(gamma[block] - ref[block]), tol * scale)


@pytest.mark.parametrize(
    "pose, nodes",
    [
        (NOMINAL, 2),
        ((1e-3, -1e-3, 2.5e-3, 2e-3, -2e-3, 0.37), 2),
        ((-1e-3, 1e-3, 3.5e-3, -2e-3, 2e-3, 0.1), 2),
    ],
)
def test_gamma_matches_magpylib_at_the_same_nodes(default_config, pose, nodes):
    """Every entry within 2 % of its block's largest (the accuracy set for the Γ model); measured ≈ 0.3 %.
    (N = 2 keeps Magpylib's cost, ~60 µs per point and segment, inside
    the test budget; the field-model error does not depend on N.)"""
    config = default_config.replace(quadrature={"nodes": nodes})
    _assert_blocks_close(wrench_matrix(pose, config, exact=True), _magpylib_gamma(config, pose), 0.02)


def test_turning_by_45_degrees_permutes_the_phases(default_config):
    """Rz(π/4) maps phase i's coils onto phase i+1's and the pose (t, α, β, γ) onto
    (Rz(π/4)t, α, β, γ+π/4) (R' = Rz(π/4)·Rz(γ)Ry(β)Rx(α)); wrenches rotate with it."""
    pose = np.array([0.7e-3, -0.4e-3, 2.8e-3, 1.5e-3, -1e-3, 0.05])
    rz = rotation_matrix(0.0, 0.0, math.pi / 4)
    turned = np.concatenate([rz @ pose[:3], pose[3:5], [pose[5] + math.pi / 4]])
    g, g_turned = (
        wrench_matrix(pose, default_config, exact=True),
        wrench_matrix(turned, default_config, exact=True),
    )
    expected = np.roll(np.vstack([rz @ g[:3], rz @ g[3:]]), 1, axis=1)
    _assert_blocks_close(g_turned, expected, 1e-9)


def _flux_linkage(config, phase, pose, n_area=12):
    """Λ of `phase` (turns × sign × flux of B_z through each filament's flat loop, averaged over
    the bundle's Gauss filaments), from `flux_density` — a route that never forms J × B."""
    cs = config.coils
    x, w = np.polynomial.legendre.leggauss(config.quadrature.nodes)
    xa, wa = np.polynomial.legendre.leggauss(n_area)
    a = 0.5 * cs.span
    pts, weights = [], []
    for q in range(3):
        psi = phase * math.pi / 4 + q * math.pi / 12
        for xu, wu in zip(x, w, strict=True):
            u = 0.5 * cs.bundle_width * xu
            rho_i, rho_o = cs.r_inner + u, cs.r_outer - u
            for xh, wh in zip(x, w, strict=True):
                z = cs.top_z - 0.5 * cs.bundle_height * (1 - xh)
                for xr, wr in zip(xa, wa, strict=True):
                    r = 0.5 * (rho_i + rho_o) + 0.5 * (rho_o - rho_i) * xr
                    lim = a - math.asin(u / r)  # the loop's legs are the offset lines at distance u
                    for xp, wp in zip(xa, wa, strict=True):
                        phi = psi + lim * xp
                        pts.append((r * math.cos(phi), r * math.sin(phi), z))
                        area = 0.5 * (rho_o - rho_i) * lim * r * wr * wp  # r dr dφ
                        weights.append(cs.winding_signs[q] * cs.turns * 0.25 * wu * wh * area)
    b = flux_density(np.array(pts), pose, config)
    return float(np.dot(weights, b[:, 2]))


def test_force_is_the_gradient_of_the_flux_linkage(default_config):
    """F = I·∂Λ/∂p at constant current (co-energy): F_x, F_z and T_z (γ is a rotation about z
    through the pose origin) by central differences of Λ, against Γ's columns. Tolerance 1 %
    of the block's largest entry: both use the same field model; the difference is the
    quadrature of the loop area (12² Gauss points) against the line/volume quadrature."""
    config = default_config
    phase = 1
    g = wrench_matrix(NOMINAL, config, exact=True)
    h = np.array([1e-5, 0, 1e-5, 0, 0, 1e-4])
    for j, row in ((0, 0), (2, 2), (5, 5)):
        dp = np.zeros(6)
        dp[j] = h[j]
        plus = _flux_linkage(config, phase, np.add(NOMINAL, dp))
        minus = _flux_linkage(config, phase, np.subtract(NOMINAL, dp))
        block = slice(0, 3) if row < 3 else slice(3, 6)
        scale = np.max(np.abs(g[block]))
        assert abs((plus - minus) / (2 * h[j]) - g[row, phase]) <= 0.01 * scale


def test_quadrature_converges(default_config):
    """Differences between successive N = 2..6 shrink, and N = 6 vs 5 is below 1e-3 of the
    block's largest entry (Gauss–Legendre of a smooth integrand converges geometrically)."""
    pose = (0.5e-3, 0.3e-3, 2.5e-3, 1e-3, 1e-3, 0.2)
    gammas = [
        wrench_matrix(pose, default_config.replace(quadrature={"nodes": n}), exact=True) for n in range(2, 7)
    ]
    diffs = [np.max(np.abs(b - a)) for a, b in zip(gammas, gammas[1:], strict=False)]
    assert all(d2 < d1 for d1, d2 in zip(diffs, diffs[1:], strict=False))
    assert diffs[-1] <= 1e-3 * np.max(np.abs(gammas[-1]))


def test_jacobian_matches_finite_differences(default_config):
    """∂vec(Γ)/∂p by CasADi AD against central differences (steps 1 µm / 10 µrad; truncation
    ~ (k h)² ≈ 1e-7 relative, tolerance 1e-5 of the largest entry)."""
    jac = np.array(wrench_jacobian_function(default_config)(NOMINAL))
    for j, step in enumerate([1e-6] * 3 + [1e-5] * 3):
        dp = np.zeros(6)
        dp[j] = step
        fd = (
            wrench_matrix(np.add(NOMINAL, dp), default_config, exact=True)
            - wrench_matrix(np.subtract(NOMINAL, dp), default_config, exact=True)
        ) / (2 * step)
        np.testing.assert_allclose(jac[:, j], fd.reshape(-1, order="F"), atol=1e-5 * np.max(np.abs(fd)))


def test_gamma_has_full_rank_and_the_brief_magnitude(default_config):
    """Rank 6 at p mod 8 = 6 (docs/assumptions.md); vertical force and z torque per phase of the
    order the assumed geometry's estimate gives (3–4 N/A, 0.25–0.3 N·m/A): within a factor of 2."""
    g = wrench_matrix(NOMINAL, default_config, exact=True)
    s = np.linalg.svd(g, compute_uv=False)
    assert s[-1] > 1e-3 * s[0]
    assert 1.5 < np.max(np.abs(g[2])) < 8.0
    assert 0.12 < np.max(np.abs(g[5])) < 0.6


def test_wrench_function_interface(default_config):
    fn = wrench_matrix_function(default_config)
    assert fn.name() == "wrench_matrix" and fn.name_in(0) == "pose" and fn.name_out(0) == "gamma"
    assert fn.size_out(0) == (6, 8)
    assert wrench_matrix_function(default_config) is fn  # cached


def test_wrench_matrix_rejects_bad_pose(default_config):
    with pytest.raises(MlrtInputError, match="`pose`"):
        wrench_matrix((0.0, 0.0, 3e-3), default_config)
    with pytest.raises(MlrtInputError, match="`pose`"):
        wrench_matrix((0.0, 0.0, np.nan, 0.0, 0.0, 0.0), default_config)
    with pytest.raises(MlrtInputError, match="`pose`"):
        wrench_matrix("nominal", default_config)

"""The ring's field model against Magpylib's exact cylinder-segment fields, and its physics.

Reference: Magpylib `CylinderSegment` (exact closed form, Slanovc et al. 2022), the ring built
here from `magnet_segments` (the model itself uses Magpylib only for ONE reference segment and
assembles the ring by FFT convolution, so the full-ring sum below is an independent route).
"""

import casadi as ca
import magpylib
import numpy as np
import pytest

from mlrt_design.errors import MlrtInputError
from mlrt_design.magnetics import Imperfections, field_domain, field_function, flux_density, magnet_segments
from mlrt_design.magnetics.geometry import rotation_matrix

POSES = [
    (0.0, 0.0, 3.0e-3, 0.0, 0.0, 0.0),
    (1e-3, -1e-3, 2.5e-3, 2e-3, -2e-3, 0.37),
    (-1e-3, 1e-3, 3.5e-3, -2e-3, 2e-3, 0.1),
]


def _magpylib_ring(config, imperfections=None):
    return magpylib.Collection(
        [
            magpylib.magnet.CylinderSegment(
                polarization=s.polarization,
                dimension=(s.r_inner, s.r_outer, s.height, np.degrees(s.phi_start), np.degrees(s.phi_end)),
                position=(0.0, 0.0, s.z_bottom + 0.5 * s.height),
            )
            for s in magnet_segments(config, imperfections)
        ]
    )


def _coil_region_points(config, pose, n, rng):
    """Random stator-frame points in the coils' volume (annulus of the bundles, z in [−h, 0])."""
    cs = config.coils
    r = rng.uniform(cs.r_inner - 0.5 * cs.bundle_width, cs.r_outer + 0.5 * cs.bundle_width, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(cs.top_z - cs.bundle_height, cs.top_z, n)
    return np.stack([r * np.cos(phi), r * np.sin(phi), z], axis=1)


def _reference_b(ring, points, pose):
    rot = rotation_matrix(*pose[3:])
    q = (points - np.asarray(pose[:3])) @ rot
    return ring.getB(q) @ rot.T


@pytest.mark.parametrize("pose", POSES)
def test_flux_density_matches_magpylib(default_config, pose):
    """≤ 2 % RMS (the accuracy set for the field model) and max error ≤ 3 % of max|B| in the coil volume.

    Measured ≈ 0.3–0.5 % RMS: the fit drops terms below TOLERANCE and harmonics ≥ 98.
    """
    rng = np.random.default_rng(1)
    pts = _coil_region_points(default_config, pose, 150, rng)
    ref = _reference_b(_magpylib_ring(default_config), pts, pose)
    b = flux_density(pts, pose, default_config)
    rms = np.sqrt(np.mean((b - ref) ** 2) / np.mean(ref**2))
    assert rms <= 0.02
    assert np.max(np.abs(b - ref)) <= 0.03 * np.max(np.abs(ref))


def test_imperfect_field_matches_magpylib(default_config):
    """The imperfect ring (FFT convolution of the kernel) against Magpylib's sum of the imperfect
    segments; its difference from the ideal field (the ripple source, ~1 %) within 25 % of
    itself RMS and the total within 2 % RMS."""
    imp = Imperfections.sample(
        default_config, np.random.default_rng(3), remanence=0.02, polarization_angle=0.03
    )
    pose = POSES[1]
    pts = _coil_region_points(default_config, pose, 80, np.random.default_rng(2))
    ref = _reference_b(_magpylib_ring(default_config, imp), pts, pose)
    ref_ideal = _reference_b(_magpylib_ring(default_config), pts, pose)
    b = flux_density(pts, pose, default_config, imp)
    b_ideal = flux_density(pts, pose, default_config)
    assert np.sqrt(np.mean((b - ref) ** 2) / np.mean(ref**2)) <= 0.02
    d_ref, d = ref - ref_ideal, b - b_ideal
    assert np.sqrt(np.mean((d - d_ref) ** 2) / np.mean(d_ref**2)) <= 0.25


def test_field_is_curl_and_divergence_free(default_config):
    """In air ∇·B = 0 and ∇×B = 0; by CasADi AD of the model (no Magpylib). Bound: 3 % of the
    largest gradient entry: the field's gradients scale as k·|B| (k = n/r the harmonic's wave
    number), so a fit error of up to 3 % of max|B| (the bound above) allows about 3 % of the
    gradient scale. Measured: up to ≈ 1.1 %."""
    point = ca.SX.sym("p", 3)
    jac = ca.Function("field_jacobian", [point], [ca.jacobian(field_function(default_config)(point), point)])
    r_lo, r_hi, z_lo, z_hi = field_domain(default_config)
    rng = np.random.default_rng(4)
    for _ in range(20):
        r, phi = rng.uniform(r_lo + 2e-3, r_hi - 2e-3), rng.uniform(0, 2 * np.pi)
        z = rng.uniform(z_lo, z_hi - 1e-3)
        g = np.array(jac([r * np.cos(phi), r * np.sin(phi), z]))
        scale = np.max(np.abs(g))
        assert abs(np.trace(g)) <= 3e-2 * scale
        assert np.max(np.abs(g - g.T)) <= 3e-2 * scale


def test_flux_density_rejects_bad_input(default_config):
    pts = np.array([[0.08, 0.0, -0.004]])
    with pytest.raises(MlrtInputError, match="`pose`"):
        flux_density(pts, (0.0, 0.0, 3e-3), default_config)
    with pytest.raises(MlrtInputError, match="`pose`"):
        flux_density(pts, (0.0, 0.0, np.nan, 0.0, 0.0, 0.0), default_config)
    with pytest.raises(MlrtInputError, match="`points`"):
        flux_density(np.zeros((2, 2)), POSES[0], default_config)
    with pytest.raises(MlrtInputError, match="`points`"):
        flux_density([[0.08, 0.0, np.nan]], POSES[0], default_config)
    with pytest.raises(MlrtInputError, match="`points` must lie"):
        flux_density([[0.0, 0.0, -0.004]], POSES[0], default_config)
    with pytest.raises(MlrtInputError, match="`params`"):
        flux_density(pts, POSES[0], params="default")


def test_a_kernel_needed_twice_at_once_is_computed_once(tmp_path, monkeypatch):
    """Two callers (threads here; test workers or a study's pool in use) that need the same
    uncached kernel: one computes it, the other waits on the lock and reads the file."""
    import threading

    from mlrt_design.config import Config
    from mlrt_design.magnetics import field

    monkeypatch.setenv("MLRT_DESIGN_CACHE", str(tmp_path))
    calls = []

    def slow_kernel(config, domain):
        calls.append(1)
        threading.Event().wait(0.3)  # long enough for the second caller to find the lock held
        return np.full((3, 3, 2, 2, 2), 1.5 + 0.5j)

    monkeypatch.setattr(field, "_compute_kernel", slow_kernel)
    config = Config()
    results = []
    threads = [
        threading.Thread(target=lambda: results.append(field._kernel(config, field.field_domain(config))))
        for _ in range(2)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert len(calls) == 1 and len(results) == 2
    for r in results:
        np.testing.assert_array_equal(r, np.full((3, 3, 2, 2, 2), 1.5 + 0.5j))

"""The pose-space surrogate of Γ against the quadrature model it is fitted to.

Reference: `wrench_matrix_function` (the quadrature model, itself checked against Magpylib in
test_magnetics_wrench.py) at seeded random poses inside the surrogate box, drawn independently
of the fit's Sobol design. Tolerance 1e-3 of each block's (forces, torques) largest entry: the
accuracy set for the surrogate; the fit's measured error is ≈ 5e-4 (truncation at pose degree 3 — the quadrature
model's Chebyshev coefficients in x, y fall to ~3e-5 only at degree 4).
"""

import casadi as ca
import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.errors import MlrtInputError
from mlrt_design.magnetics import Imperfections, wrench_matrix_function
from mlrt_design.magnetics.allocation import fast_allocation_function, pseudoinverse_allocation
from mlrt_design.magnetics.compiled import compile_function
from mlrt_design.magnetics.conditioning import force_constants
from mlrt_design.magnetics.surrogate import (
    SurrogateSettings,
    surrogate_box,
    wrench_matrix_surrogate,
    wrench_surrogate,
    wrench_surrogate_function,
)

TOL = 1e-3  # of the block's largest entry (module docstring)


def _block_errors(approx: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    err = np.abs(approx - ref)
    return (
        float(err[:, :3].max() / np.abs(ref[:, :3]).max()),
        float(err[:, 3:].max() / np.abs(ref[:, 3:]).max()),
    )


def _random_poses(config: Config, n: int, seed: int) -> np.ndarray:
    lo, hi = surrogate_box(config)
    return np.random.default_rng(seed).uniform(lo, hi, (n, 6))


def test_ideal_surrogate_matches_quadrature_model(default_config):
    poses = _random_poses(default_config, 200, seed=11)
    quad, _ = compile_function(wrench_matrix_function(default_config))
    sur = wrench_surrogate_function(default_config)
    ref = np.stack([np.array(quad(p)) for p in poses])
    approx = np.stack([np.array(sur(p)) for p in poses])
    f_err, t_err = _block_errors(approx, ref)
    print(f"ideal surrogate: max error forces {f_err:.2e}, torques {t_err:.2e} of block max")
    assert f_err < TOL and t_err < TOL
    # the numpy helper is the same polynomial
    np.testing.assert_allclose(
        wrench_matrix_surrogate(poses[0], default_config), approx[0], rtol=0, atol=1e-12 * np.abs(ref).max()
    )


def test_imperfect_surrogate_matches_imperfect_quadrature_model(default_config):
    imp = Imperfections.sample(
        default_config, np.random.default_rng(0), remanence=0.01, polarization_angle=0.0175, turns=0.5
    )
    poses = _random_poses(default_config, 24, seed=12)
    quad = wrench_matrix_function(default_config, imp)  # VM: a few poses, no compile needed here
    sur = wrench_surrogate_function(default_config, imp)
    ref = np.stack([np.array(quad(p)) for p in poses])
    approx = np.stack([np.array(sur(p)) for p in poses])
    f_err, t_err = _block_errors(approx, ref)
    print(f"imperfect surrogate: max error forces {f_err:.2e}, torques {t_err:.2e} of block max")
    assert f_err < TOL and t_err < TOL
    # the imperfections are visible: the surrogate is not just the ideal one
    ideal = np.stack([np.array(wrench_surrogate_function(default_config)(p)) for p in poses])
    assert np.abs(ideal - ref).max() > 5 * np.abs(approx - ref).max()


def test_rank_and_force_constants_at_nominal_pose(default_config):
    wr = default_config.working_range
    nominal = np.array([0.0, 0.0, wr.nominal_gap, 0.0, 0.0, 0.0])
    g = wrench_matrix_surrogate(nominal, default_config)
    sv = np.linalg.svd(g, compute_uv=False)
    sv_ref = np.linalg.svd(np.array(wrench_matrix_function(default_config)(nominal)), compute_uv=False)
    # rank 6: by Weyl |σ_k − σ_k,ref| ≤ ‖ΔΓ‖₂, and ‖ΔΓ‖₂ ≪ σ_6,ref (≈ 0.05·σ_1) at 1e-3 per entry
    np.testing.assert_allclose(sv, sv_ref, rtol=0, atol=0.1 * sv_ref[-1])
    kc = force_constants(default_config)  # of the quadrature model
    scale_f = np.abs(kc.vertical_force_constants).max()
    scale_t = np.abs(kc.torque_constants_z).max()
    assert np.abs(g[2] - kc.vertical_force_constants).max() < TOL * scale_f
    assert np.abs(g[5] - kc.torque_constants_z).max() < TOL * scale_t
    # the holding currents follow: Γ⁺ is Lipschitz in Γ with constant ~1/σ_min
    lev = np.linalg.pinv(g) @ np.array([0.0, 0.0, kc.weight, 0.0, 0.0, 0.0])
    np.testing.assert_allclose(lev, kc.levitation_currents, atol=1e-2 * np.abs(kc.levitation_currents).max())


def test_fast_allocation_reproduces_wrench(default_config):
    alloc = fast_allocation_function(default_config)
    pose = np.array([3e-4, -2e-4, 3.1e-3, 1e-3, -5e-4, 0.12])
    wrench = np.array([0.5, -0.3, default_config.mass.mass * default_config.mass.gravity, 0.01, -0.02, 1.45])
    currents, gamma = (np.array(x) for x in alloc(pose, wrench))
    np.testing.assert_allclose(gamma @ currents.ravel(), wrench, atol=1e-9 * np.abs(wrench).max())
    # the same pseudoinverse form as allocation.py (not a copy): compare with its expression
    ref = np.array(ca.evalf(pseudoinverse_allocation(ca.DM(gamma), ca.DM(wrench))))
    np.testing.assert_allclose(currents, ref, rtol=1e-10, atol=1e-12)


def test_outside_box_raises(default_config):
    lo, hi = surrogate_box(default_config)
    pose = 0.5 * (lo + hi)
    pose[5] = hi[5] * 1.01
    with pytest.raises(MlrtInputError, match="γ"):
        wrench_matrix_surrogate(pose, default_config)
    pose[5] = 0.0
    pose[2] = lo[2] * 0.99
    with pytest.raises(MlrtInputError, match="z"):
        wrench_matrix_surrogate(pose, default_config)
    with pytest.raises(MlrtInputError):
        wrench_matrix_surrogate([0.0, 0.0], default_config)


def test_box_and_settings(default_config):
    lo, hi = surrogate_box(default_config)
    wr = default_config.working_range
    np.testing.assert_allclose(
        hi[[0, 1, 3, 4]], 1.5 * np.array([wr.xy_max, wr.xy_max, wr.tilt_max, wr.tilt_max])
    )
    np.testing.assert_allclose([lo[2], hi[2]], [2.25e-3, 3.75e-3])
    assert hi[5] >= 0.15  # the SISO γ experiments reach |γ| = 0.15 rad
    with pytest.raises(MlrtInputError, match="samples"):
        SurrogateSettings(samples=100)
    with pytest.raises(MlrtInputError, match="widen"):
        SurrogateSettings(widen=2.0)
    # second call: memory cache, no refit
    assert wrench_surrogate(default_config) is wrench_surrogate(default_config)


@pytest.mark.parametrize("n", [13, 16])
def test_blocked_product_sums_each_entry_in_a_dot_products_order(n):
    """C·φ in blocks (the generated C's form) is the sequential sum Σ_j C_ij·φ_j bit for bit,
    a partial last block included (zero padding adds exact zeros)."""
    from mlrt_design.magnetics.surrogate import _blocked_product

    rng = np.random.default_rng(n)
    c, v = rng.standard_normal((5, n)), rng.standard_normal(n)
    x = ca.MX.sym("x", n)
    got = np.array(ca.Function("f", [x], [_blocked_product(c, x)])(v)).ravel()
    want = []
    for row in c:
        r = 0.0
        for a, b in zip(row, v, strict=True):
            r += a * b
        want.append(r)
    assert got.tolist() == want

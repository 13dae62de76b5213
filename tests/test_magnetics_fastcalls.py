"""The public numeric calls `magnetics.wrench_matrix` and `magnetics.allocate`: which form answers,
with the accuracy their docstrings state, and the fallback to the exact quadrature model.

Reference: the compiled quadrature model (`compiled.wrench_matrix_kernel`, itself checked against
Magpylib in test_magnetics_wrench.py) at seeded random poses drawn independently of the
surrogate's Sobol fit design. Tolerance: `gamma.SURROGATE_ACCURACY` (1e-3 of each block's
largest entry), what `wrench_matrix`'s docstring states; the measured error is ≈ 5e-4.
"""

import time

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.errors import MlrtInputError
from mlrt_design.magnetics import (
    SURROGATE_ACCURACY,
    Imperfections,
    allocate,
    gamma_form,
    surrogate_box,
    wrench_matrix,
    wrench_matrix_function,
)
from mlrt_design.magnetics.compiled import wrench_matrix_kernel


def _block_errors(approx: np.ndarray, ref: np.ndarray) -> tuple[float, float]:
    """Largest |approx − ref| of the force rows and of the torque rows over all poses, relative
    to the block's largest |ref| (per pose)."""
    err = np.abs(approx - ref)
    f = err[..., :3, :].max(axis=(-2, -1)) / np.abs(ref[..., :3, :]).max(axis=(-2, -1))
    t = err[..., 3:, :].max(axis=(-2, -1)) / np.abs(ref[..., 3:, :]).max(axis=(-2, -1))
    return float(np.max(f)), float(np.max(t))


@pytest.fixture(scope="module")
def inside_poses(default_config):
    lo, hi = surrogate_box(default_config)
    return np.random.default_rng(2024).uniform(lo, hi, (64, 6))


@pytest.fixture(scope="module")
def exact(default_config, inside_poses):
    kernel = wrench_matrix_kernel(default_config)
    return np.stack([kernel(p)[0] for p in inside_poses])


def test_default_call_is_the_surrogate_within_its_stated_accuracy(default_config, inside_poses, exact):
    approx = np.stack([wrench_matrix(p) for p in inside_poses])
    assert all(gamma_form(p) == "surrogate" for p in inside_poses)
    f_err, t_err = _block_errors(approx, exact)
    assert f_err < SURROGATE_ACCURACY and t_err < SURROGATE_ACCURACY
    # not the quadrature by accident: the two forms differ (by the fit's error, ≫ rounding)
    assert np.abs(approx - exact).max() > 1e-9 * np.abs(exact).max()
    # a Config equal to the default (a new object) answers the same way
    np.testing.assert_array_equal(wrench_matrix(inside_poses[0], Config()), approx[0])
    np.testing.assert_array_equal(wrench_matrix(inside_poses[0], default_config), approx[0])


def test_batched_call_equals_the_single_calls(default_config, inside_poses):
    lo, hi = surrogate_box(default_config)
    poses = inside_poses[:6].copy()
    poses[2, 5] = hi[5] + 0.05  # outside in γ
    poses[4, 2] = lo[2] - 1e-4  # outside in z
    batch = wrench_matrix(poses)
    assert batch.shape == (6, 6, 8)
    assert gamma_form(poses) == [
        "surrogate",
        "surrogate",
        "quadrature",
        "surrogate",
        "quadrature",
        "surrogate",
    ]
    for k, p in enumerate(poses):
        np.testing.assert_allclose(batch[k], wrench_matrix(p), rtol=0, atol=1e-13 * np.abs(batch[k]).max())


def test_outside_the_box_or_exact_falls_back_to_the_quadrature(default_config, inside_poses, exact):
    lo, hi = surrogate_box(default_config)
    kernel = wrench_matrix_kernel(default_config)
    for k, bump in ((5, hi[5] + 0.01), (0, hi[0] * 1.05), (3, lo[3] * 1.05)):
        pose = inside_poses[1].copy()
        pose[k] = bump
        assert gamma_form(pose) == "quadrature"
        np.testing.assert_array_equal(wrench_matrix(pose), kernel(pose)[0])
    np.testing.assert_array_equal(wrench_matrix(inside_poses[1], exact=True), exact[1])
    assert gamma_form(inside_poses[1], exact=True) == "quadrature"


def test_other_geometry_and_imperfections_use_the_quadrature(default_config, inside_poses):
    pose = inside_poses[3]
    imp = Imperfections.sample(default_config, np.random.default_rng(0), remanence=0.01)
    assert gamma_form(pose, default_config, imp) == "quadrature"
    ref = np.array(wrench_matrix_function(default_config, imp)(pose))
    np.testing.assert_allclose(
        wrench_matrix(pose, default_config, imp), ref, rtol=0, atol=1e-12 * np.abs(ref).max()
    )
    # a controller setting does not change Γ: still the surrogate; a coil change does
    gains = default_config.replace(observer={"sigma": 2 * default_config.observer.sigma})
    assert gamma_form(pose, gains) == "surrogate"
    turns = default_config.replace(coils={"turns": default_config.coils.turns + 10})
    assert gamma_form(pose, turns) == "quadrature"


def test_allocate_on_the_surrogate_meets_its_stated_bound(default_config, inside_poses, exact):
    """`allocate` reproduces W on the Γ it used (to rounding) and, on the quadrature Γ, within
    the docstring's bound 1e-3·max|Γ_block|·Σ|I_k| per row."""
    weight = default_config.mass.mass * default_config.mass.gravity
    wrench = np.array([0.5, -0.3, weight, 0.01, -0.02, 1.45])
    for k in range(8):
        pose = inside_poses[k]
        result = allocate(wrench, pose)
        assert result.method == "pseudoinverse"
        g = wrench_matrix(pose)
        np.testing.assert_allclose(g @ result.currents, wrench, rtol=0, atol=1e-9 * weight)
        np.testing.assert_allclose(result.currents, np.linalg.pinv(g) @ wrench, rtol=1e-9, atol=1e-12)
        off = np.abs(exact[k] @ result.currents - wrench)
        scale = np.array([np.abs(exact[k][:3]).max()] * 3 + [np.abs(exact[k][3:]).max()] * 3)
        assert np.all(off <= SURROGATE_ACCURACY * scale * np.abs(result.currents).sum())
    exact_result = allocate(wrench, inside_poses[0], exact=True)
    np.testing.assert_allclose(exact[0] @ exact_result.currents, wrench, rtol=0, atol=1e-9 * weight)


def test_allocate_falls_back_to_lstsq_for_a_rank_deficient_gamma():
    """The fast Cholesky path must not return a wrong answer where ΓΓᵀ is singular: two equal
    rows (rank 5) and a W outside the range give lstsq's minimum-norm least-squares solution."""
    from mlrt_design.magnetics.allocation import allocate_with_gamma

    g = np.random.default_rng(5).normal(size=(6, 8))
    g[5] = g[4]
    w = np.array([1.0, 0.0, 2.0, 0.0, 1.0, -1.0])
    result = allocate_with_gamma(w, g, 1e3)
    np.testing.assert_allclose(result.currents, np.linalg.lstsq(g, w, rcond=None)[0], rtol=1e-10, atol=1e-12)


def test_bad_input_is_rejected(default_config):
    with pytest.raises(MlrtInputError, match="`pose`"):
        wrench_matrix(np.zeros((3, 5)))
    with pytest.raises(MlrtInputError, match="`pose`"):
        wrench_matrix([[0.0, 0.0, np.inf, 0.0, 0.0, 0.0]])
    with pytest.raises(MlrtInputError, match="`params`"):
        wrench_matrix(np.zeros(6), params="default")
    with pytest.raises(MlrtInputError, match="`imperfections`"):
        wrench_matrix(np.array([0.0, 0.0, 3e-3, 0.0, 0.0, 0.0]), default_config, imperfections=1.0)
    with pytest.raises(MlrtInputError, match="`wrench`"):
        allocate([1.0, 2.0], np.zeros(6))


def _median_s(fn, number=200, repeat=5) -> float:
    runs = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        runs.append((time.perf_counter() - t0) / number)
    return float(np.median(runs))


def test_the_default_call_is_much_faster_than_the_quadrature(inside_poses):
    """A ratio in one run (absolute times are noisy on a shared machine; the ≤ 50 µs figure is
    measured by benchmarks/bench_wrench.py): the surrogate path must be > 4× faster."""
    pose = inside_poses[0]
    wrench_matrix(pose, exact=True)  # compiled and loaded before timing
    fast = _median_s(lambda: wrench_matrix(pose))
    slow = _median_s(lambda: wrench_matrix(pose, exact=True), number=50)
    assert fast * 4 < slow


def test_magnetics_modules_import_no_cycle():
    """No module of mlrt_design.magnetics imports (at top level or inside a function) one that
    imports it back, directly or through others; the package's __init__/__main__ sit on top."""
    import ast
    from pathlib import Path

    import mlrt_design.magnetics as pkg

    folder = Path(pkg.__file__).parent
    names = {p.stem for p in folder.glob("*.py")} - {"__init__", "__main__"}
    graph = {}
    for name in names:
        deps = set()
        for node in ast.walk(ast.parse((folder / f"{name}.py").read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("mlrt_design.magnetics"):
                parts = node.module.split(".")
                deps |= {parts[2]} if len(parts) > 2 else {a.name for a in node.names} & names
        graph[name] = deps - {name}

    def reaches(start, target, seen):
        return any(d == target or (d not in seen and reaches(d, target, seen | {d})) for d in graph[start])

    cyclic = sorted(n for n in names if reaches(n, n, {n}))
    assert cyclic == []
    assert "compiled" not in graph["allocation"] or "allocation" not in graph["compiled"]

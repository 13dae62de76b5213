"""The package data of the default geometry (mlrt_design/data/*.npz) against a fresh computation.

Each shipped result is recomputed here by the code path a changed geometry would take:
the field model refitted from the Magpylib kernel (`field.fit_field_model`; the kernel itself
from the disk cache, or Magpylib when the cache is cold), the surrogate refitted from the
compiled quadrature model (`surrogate._fit`), the Γ tables recomputed by the compiled model.
Tolerances are rounding-level (the same arithmetic; only BLAS summation order may differ),
except the least-squares fits, compared by their values (a refit's coefficients may differ in
directions the data barely constrain): the surrogate to 1e-9 of the block's largest entry, the
field models to `FIELD_ATOL` of |B|.
"""

import tomllib
from pathlib import Path

import numpy as np

from mlrt_design.magnetics import field, shipped, surrogate, tables, wrench_matrix_function
from mlrt_design.magnetics.conditioning import force_constant_poses, turn_sweep_poses, working_range_poses
from mlrt_design.magnetics.imperfections import simulated_table_imperfections

#: the largest |B| of a fit on another CPU: the data were fitted on one machine, and a fit here
#: takes other vector paths through the same arithmetic (Magpylib's closed forms, the Chebyshev
#: transforms), which round differently in the last bits (2 ulp seen on an AMD EPYC against the
#: shipped fit): 1e-12 is rounding, 8 orders below the model's own fit error (~1e-4)
B_MAX_RTOL = 1e-12
#: the field of a refit against the shipped one's [× b_max], at random points of the fitted
#: domain. The fit's least squares is ill-conditioned along some coefficient directions, so its
#: coefficients move with the BLAS summation order (one thread per test worker against the two
#: the data were fitted with: up to 5e-7 of b_max) while the field they sum to moves far less
#: (3.3e-8 of b_max measured, same machine); 1e-6 leaves room and is 100× below the model's own
#: fit error (~1e-4). The surrogate below is compared by its values for the same reason.
FIELD_ATOL = 1e-6


def _field_difference(a, b) -> float:
    """max |B_a − B_b| / b_max over 2000 seeded points of the models' domain (cylindrical box)."""
    import casadi as ca

    r_lo, r_hi, z_lo, z_hi = a.domain
    rng = np.random.default_rng(0)
    r, t, z = rng.uniform(r_lo, r_hi, 2000), rng.uniform(0.0, 2 * np.pi, 2000), rng.uniform(z_lo, z_hi, 2000)
    points = np.vstack([r * np.cos(t), r * np.sin(t), z])
    p = ca.SX.sym("p", 3)
    values = [
        np.array(ca.Function("b", [p], [field.field_expression(m, p)]).map(2000)(points)) for m in (a, b)
    ]
    return float(np.max(np.abs(values[0] - values[1])) / a.b_max)


def test_shipped_field_model_is_a_fresh_fit(default_config):
    model = field.shipped_field_model(default_config)
    assert model is not None, "shipped field model missing or its key is stale: regenerate it"
    fresh = field.fit_field_model(default_config)
    assert sorted(model.terms) == sorted(fresh.terms)
    assert model.domain == fresh.domain
    np.testing.assert_allclose(model.b_max, fresh.b_max, rtol=B_MAX_RTOL)
    assert _field_difference(model, fresh) < FIELD_ATOL
    # the cached model the rest of the package uses is the shipped one
    assert sorted(field.field_model(default_config).terms) == sorted(model.terms)


def test_shipped_true_table_field_model_is_a_fresh_fit(default_config):
    imp = simulated_table_imperfections(default_config)
    assert imp is not None  # the default configuration simulates a table with errors
    model = field.shipped_field_model(default_config, imp)
    assert model is not None, "shipped true-table field model missing or stale: regenerate it"
    fresh = field.fit_field_model(default_config, imp)
    assert sorted(model.terms) == sorted(fresh.terms)
    np.testing.assert_allclose(model.b_max, fresh.b_max, rtol=B_MAX_RTOL)
    assert _field_difference(model, fresh) < FIELD_ATOL
    # other errors are not in the file: they are fitted
    other = imp.__class__.sample(default_config, np.random.default_rng(99), remanence=0.01)
    assert field.shipped_field_model(default_config, other) is None


def test_the_simulator_draws_the_shipped_true_table(default_config):
    """sim.truth's Γ_true is the quadrature model of `simulated_table_imperfections` (the same
    cached Function), so the shipped true-table field model is the one the simulations use."""
    from mlrt_design.sim.truth import magnetic_config, true_wrench_function

    config = magnetic_config(default_config)
    imp = simulated_table_imperfections(config)
    # (keyword as sim.truth passes it: lru_cache keys positional and keyword arguments apart)
    assert true_wrench_function(default_config) is wrench_matrix_function(config, imperfections=imp)


def test_shipped_surrogate_is_a_fresh_fit(default_config):
    sur = surrogate.wrench_surrogate(default_config)
    assert sur.from_cache and sur.fit_seconds == 0.0
    data = shipped.load(surrogate.SHIPPED_SURROGATE, surrogate._cache_key(default_config, None, sur.settings))
    assert data is not None, "shipped surrogate missing or its key is stale: regenerate it"
    fresh = surrogate._fit(default_config, None, sur.settings, sur.lo, sur.hi)
    poses = np.random.default_rng(7).uniform(sur.lo, sur.hi, (32, 6))
    basis = surrogate._basis_numpy(sur.scaled(poses), sur.settings.indices)
    shipped_values, fresh_values = basis @ data["coefficients"].T, basis @ fresh.T
    for block in (slice(0, 3), slice(3, 6)):  # rows of Γ in the column-major vec: r + 6·c
        rows = [r + 6 * c for c in range(8) for r in range(6)[block]]
        scale = np.abs(fresh_values[:, rows]).max()
        np.testing.assert_allclose(shipped_values[:, rows], fresh_values[:, rows], rtol=0, atol=1e-9 * scale)


def test_shipped_gamma_tables_are_the_compiled_model(default_config):
    pose_sets = (
        working_range_poses(default_config),
        turn_sweep_poses(default_config)[2],
        force_constant_poses(default_config),
    )
    for poses in pose_sets:
        table = tables.quadrature_gamma(default_config, poses)
        data = shipped.load(tables.SHIPPED_TABLES, tables._shipped_key(default_config))
        assert data is not None and f"gamma_{tables.pose_set_digest(poses)}" in data
        fresh = tables.compute_quadrature_gamma(default_config, poses)
        np.testing.assert_allclose(table, fresh, rtol=0, atol=1e-12 * np.abs(fresh).max())


def test_a_changed_geometry_does_not_load_the_shipped_data(default_config, tmp_path, monkeypatch):
    monkeypatch.setenv("MLRT_DESIGN_CACHE", str(tmp_path))
    gap = default_config.replace(working_range={"gap_max": 3.4e-3})
    assert field.shipped_field_model(gap) is None
    magnets = default_config.replace(magnets={"remanence": 1.2})
    assert field.shipped_field_model(magnets) is None
    assert shipped.load(tables.SHIPPED_TABLES, tables._shipped_key(magnets)) is None
    settings = surrogate.SurrogateSettings(seed=2)
    assert (
        shipped.load(surrogate.SHIPPED_SURROGATE, surrogate._cache_key(default_config, None, settings))
        is None
    )
    # a setting outside the Γ sections keeps the key
    gains = default_config.replace(observer={"sigma": 2 * default_config.observer.sigma})
    assert shipped.gamma_geometry_digest(gains) == shipped.gamma_geometry_digest(default_config)
    assert shipped.gamma_geometry_digest(magnets) != shipped.gamma_geometry_digest(default_config)


def test_package_data_is_declared_and_small():
    root = Path(__file__).resolve().parents[1]
    pyproject = tomllib.loads((root / "pyproject.toml").read_text())
    assert "*.npz" in pyproject["tool"]["setuptools"]["package-data"]["mlrt_design.data"]
    files = sorted(shipped.DATA_DIR.glob("*.npz"))
    assert {f.stem for f in files} >= {
        field.SHIPPED_FIELD,
        surrogate.SHIPPED_SURROGATE,
        tables.SHIPPED_TABLES,
    }
    assert sum(f.stat().st_size for f in files) < 2e6

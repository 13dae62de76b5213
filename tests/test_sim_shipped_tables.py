"""The simulation's shipped force-map tables (mlrt_design/data/sim_tables_default.npz).

Each shipped table is rebuilt here from Γ by the code path a changed configuration takes
(`sim.shipped_tables.build_experiment_tables`: `build_plan` of every registered experiment, with
the shipped file and the disk cache bypassed) and must be the same numbers: the same arithmetic
on the same compiled Γ, so equal to rounding.
- Coefficients: within 1e-12 of each array's largest entry, a few ulp for a compiler or libm
  that rounds the quadrature's transcendental functions differently; a stale file (a changed
  quadrature model or table construction) moves them by far more (the tables' own tolerance is
  1e-7).
- Degrees and axis indices: equal.
- The scalar diagnostics (the tails and error estimates, ~1e-8 to 1e-5): relative 1e-6. They are
  small differences of the coefficients, so one ulp of Γ moves them by ~1e-8 relative (measured
  with 2.2e-16 relative noise on Γ_true along z: 7.7e-9); they only report the tables' accuracy.
"""

import numpy as np
import pytest

from mlrt_design.config import Config
from mlrt_design.magnetics import shipped
from mlrt_design.sim import build_plan, plant, tables
from mlrt_design.sim.shipped_tables import build_experiment_tables, clear_table_caches

#: rounding (module docstring): of a coefficient array's largest entry, and of a diagnostic
COEFFICIENT_RTOL = 1e-12
DIAGNOSTIC_RTOL = 1e-6


def _shipped_by_kind(config):
    data = shipped.load(tables.SHIPPED_SIM_TABLES, tables._shipped_key(config))
    assert data is not None, "shipped simulation tables missing or their key is stale: regenerate them"
    out: dict[str, dict[str, np.ndarray]] = {}
    for name, value in data.items():
        kind, array = name.split("__", 1)
        out.setdefault(kind, {})[array] = value
    return out


def test_shipped_tables_are_the_tables_the_experiments_build_afresh():
    config = Config()
    shipped_tables = _shipped_by_kind(config)
    fresh = build_experiment_tables(config)
    assert sorted(fresh) == sorted(shipped_tables), "every table a registered experiment uses is shipped"
    for kind, arrays in fresh.items():
        assert sorted(arrays) == sorted(shipped_tables[kind]), kind
        for name, value in arrays.items():
            stored, where = shipped_tables[kind][name], f"{kind}.{name}"
            assert stored.shape == value.shape, where
            if value.dtype.kind in "iu":
                np.testing.assert_array_equal(stored, value, err_msg=where)
            elif value.ndim == 0:
                np.testing.assert_allclose(stored, value, rtol=DIAGNOSTIC_RTOL, atol=0, err_msg=where)
            else:
                scale = max(float(np.max(np.abs(value))), 1e-300)
                np.testing.assert_allclose(
                    stored, value, rtol=0, atol=COEFFICIENT_RTOL * scale, err_msg=where
                )


def test_a_run_on_a_fresh_machine_evaluates_no_gamma_for_its_tables(tmp_path, monkeypatch):
    monkeypatch.setenv("MLRT_DESIGN_CACHE", str(tmp_path))  # an empty disk cache

    def no_gamma(*args, **kwargs):
        raise AssertionError("a table was built from Γ although it is shipped")

    monkeypatch.setattr(tables, "gamma_batch", no_gamma)
    monkeypatch.setattr(plant, "gamma_batch", no_gamma)
    clear_table_caches()  # tables and loops another test of this process built
    try:
        for scenario in ("track1-none", "track2-none", "circle"):
            build_plan(Config(), "M1", scenario)
    finally:
        clear_table_caches()
    assert not (tmp_path / "tables").exists(), "nothing is built, so nothing is written to the disk cache"


@pytest.mark.parametrize(
    "change",
    [
        {"simulation": {"seed": 7}},  # another true table
        {"working_range": {"nominal_gap": 3.2e-3}},  # another pose box
    ],
)
def test_another_magnetic_configuration_does_not_use_the_shipped_tables(change):
    config = Config().replace(**change)
    assert tables._shipped_arrays("axis_z", config) is None
    assert tables._shipped_arrays("axis_z", Config()) is not None


def test_a_controller_or_noise_change_still_uses_them():
    config = Config().replace(simulation={"noise": {"position": 2e-6}}, pid={"crossover_hz": 25.0})
    assert tables._shipped_arrays("pose_true_x_y", config) is not None


def test_a_regenerated_field_model_with_another_key_invalidates_them(monkeypatch):
    real = shipped.stored_key
    monkeypatch.setattr(shipped, "stored_key", lambda name: "another" if "field" in name else real(name))
    assert tables._shipped_arrays("axis_z", Config()) is None


def test_a_table_of_another_configuration_is_built_from_its_own_gamma():
    """A run of the default configuration on the table of another seed (another Γ_true) gets that
    table's force maps, neither the shipped ones nor ones stored under the run's key."""
    from mlrt_design.sim import default_table

    other = Config().replace(simulation={"seed": 7})
    clear_table_caches()
    try:
        foreign = plant.axis_force_map(Config(), "z", default_table(other))
        own = plant.axis_force_map(other, "z", default_table(other))
        default = plant.axis_force_map(Config(), "z", default_table(Config()))
    finally:
        clear_table_caches()
    np.testing.assert_array_equal(foreign.realised.coefficients, own.realised.coefficients)
    assert not np.array_equal(foreign.realised.coefficients, default.realised.coefficients)

"""The simulation's force-map tables of the default configuration, shipped as package data.

`sim.tables` looks a table up in `mlrt_design/data/sim_tables_default.npz` before the disk cache
(its module docstring says why). This module builds the tables afresh, by running
`sim.build_plan` of every registered experiment, so that the file holds exactly the tables the
experiments use, and writes them::

    python -m mlrt_design.sim.shipped_tables

(after ``python -m mlrt_design.magnetics --write-package-data`` when the magnetic model changed:
the tables are built from the field model that command ships). `tests/test_sim_shipped_tables.py`
rebuilds them the same way and compares with the file.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from mlrt_design.config import Config
from mlrt_design.config.experiments import experiments
from mlrt_design.sim import plan, tables
from mlrt_design.sim.plant import axis_force_map

__all__ = ["building_afresh", "build_experiment_tables", "clear_table_caches", "write_package_data"]


@contextlib.contextmanager
def building_afresh() -> Iterator[dict[str, dict[str, np.ndarray]]]:
    """Within the block every table of the configuration's own Γ is built from Γ (neither the
    shipped file nor the disk cache is read or written) and recorded, by kind, in the dict
    yielded; the in-memory caches of the tables, and of the loops built on them, are emptied
    before and after."""
    built: dict[str, dict[str, np.ndarray]] = {}
    clear_table_caches()
    previous = tables.record_fresh_builds(built)
    try:
        yield built
    finally:
        tables.record_fresh_builds(previous)
        clear_table_caches()


def clear_table_caches() -> None:
    """Empty the in-memory caches of the force-map tables and of the loops built on them."""
    for cached in (axis_force_map, tables.pose_table, plan._siso_loop, plan._coupled_loop):
        cached.cache_clear()


def build_experiment_tables(config: Config) -> dict[str, dict[str, np.ndarray]]:
    """The tables (by kind) that the runs of every registered experiment build on `config`'s
    table, each built afresh from Γ (the controller does not change which tables a run uses)."""
    with building_afresh() as built:
        for experiment in experiments():
            plan.build_plan(config, "M1", experiment.name)
    return built


def write_package_data(config: Config | None = None) -> Path:
    """Build the default configuration's tables afresh and ship them (the Path written)."""
    config = Config() if config is None else config
    return tables.write_shipped_sim_tables(config, build_experiment_tables(config))


if __name__ == "__main__":
    path = write_package_data()
    print(f"wrote {path} ({path.stat().st_size / 1e3:.0f} kB)")

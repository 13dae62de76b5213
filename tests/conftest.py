"""Shared test setup: a non-interactive matplotlib backend, the default configuration, and the
suite's split over pytest-xdist workers.

The suite runs on 2 xdist workers (``-n 2 --dist loadgroup`` in pyproject.toml). Each test module
is one group, run whole on one worker, so a module-scoped fixture is built once, as in a serial
run; the modules in `SPLIT_MODULES` (independent tests, several long ones) are spread test by test.
The longest groups are queued first (`SLOW_FIRST`), so that no long test starts last. On a
worker, BLAS and OpenMP run one thread each (two workers on two cores already fill the machine;
more threads only contend), and the processes a test starts (local pools, a Dask cluster, a
notebook kernel) inherit that limit. `python -m pytest -n 0` runs the suite serially. The
report's result cache (`mlrt_design._resultcache`) is off: every test computes what it checks.
"""

import os

os.environ.setdefault("MPLBACKEND", "Agg")
# every test computes its results (the result cache's own tests turn it on in a temporary folder);
# the processes a test starts inherit this
os.environ["MLRT_DESIGN_RESULT_CACHE"] = "off"

#: environment variables that set the thread count of BLAS / OpenMP at their import
THREAD_ENV = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")

import pytest  # noqa: E402

from mlrt_design.config import Config  # noqa: E402

#: modules of long, independent tests: scheduled test by test (a module fixture is then built on
#: each worker that runs one of its tests: test_report_regenerate's 32 runs, ~10 s, twice at most)
SPLIT_MODULES = frozenset({"test_notebooks", "test_report_regenerate"})
#: the longest modules (measured with --durations), queued first in this order
SLOW_FIRST = (
    "test_report_regenerate",
    "test_notebooks",
    "test_docs",
    "test_cli_fuzz",
    "test_calibration_cli",
    "test_calibration",
    "test_study_engine",
    "test_robustness_montecarlo",
    "test_robustness_sweep",
    "test_report_measured",
    "test_report_tuning",
)


def pytest_configure(config):
    if getattr(config.option, "numprocesses", None) and not os.environ.get("PYTEST_XDIST_WORKER"):
        # set before the workers start, so that their numpy (and their children's) reads it
        for name in THREAD_ENV:
            os.environ.setdefault(name, "1")
    if os.environ.get("PYTEST_XDIST_WORKER"):
        from threadpoolctl import threadpool_limits

        threadpool_limits(1)  # in case a plugin imported numpy before the variables were read


def _module(item) -> str:
    return item.path.stem


def pytest_collection_modifyitems(config, items):
    rank = {name: i for i, name in enumerate(SLOW_FIRST)}
    # stable: within a module, and among the other modules, the collection order stays
    items.sort(key=lambda item: rank.get(_module(item), len(rank)))
    for item in items:
        if _module(item) not in SPLIT_MODULES:
            item.add_marker(pytest.mark.xdist_group(_module(item)))


@pytest.fixture(scope="session")
def default_config() -> Config:
    """The embedded default configuration (the assumed defaults of docs/assumptions.rst)."""
    return Config()


@pytest.fixture(scope="module")
def cluster():
    """A real Dask LocalCluster per test module: scheduler and 2 worker processes on loopback."""
    pytest.importorskip("distributed")
    from mlrt_design.study import loopback_cluster

    with loopback_cluster(2) as local:
        yield local

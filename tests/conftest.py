"""Shared test setup: a non-interactive matplotlib backend, the default configuration."""

import os

os.environ.setdefault("MPLBACKEND", "Agg")

import pytest  # noqa: E402

from mlrt_design.config import Config  # noqa: E402


@pytest.fixture(scope="session")
def default_config() -> Config:
    """The embedded default configuration (the assumed defaults of docs/assumptions.rst)."""
    return Config()


@pytest.fixture(scope="module")
def cluster():
    """A real Dask LocalCluster per test module: scheduler and 2 worker processes on loopback."""
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=True,
        host="127.0.0.1",
        # the scheduler's HTTP server on a free loopback port (its default, 8787, may be taken
        # by another cluster on the machine), without the dashboard
        dashboard_address="127.0.0.1:0",
        scheduler_kwargs={"dashboard": False},
        worker_dashboard_address=None,
    ) as local:
        yield local

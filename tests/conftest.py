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
    pytest.importorskip("distributed")
    from mlrt_design.study import loopback_cluster

    with loopback_cluster(2) as local:
        yield local

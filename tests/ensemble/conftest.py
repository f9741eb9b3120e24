"""What the ensemble tests share: short members and a Dask cluster that is always closed."""

from __future__ import annotations

import pytest

from tests.cli.conftest import invoke, tiny

__all__ = ["invoke", "tiny"]


@pytest.fixture(scope="session", autouse=True)
def compiled_kernels() -> None:
    """The kernels in numba's cache before any worker starts, so that the workers load them
    instead of each compiling them at once (a minute each on a fresh install)."""
    from floedem.warmup import kernels_cached, warm_up

    if kernels_cached() is False:
        warm_up()


@pytest.fixture
def client():
    """A Dask client of one in-process worker (one thread), closed after the test."""
    from distributed import Client, LocalCluster

    cluster = LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"
    )
    c = Client(cluster)
    try:
        yield c
    finally:
        c.close()
        cluster.close()

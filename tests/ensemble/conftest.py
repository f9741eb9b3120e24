"""What the ensemble tests share: short members and a Dask cluster that is always closed."""

from __future__ import annotations

import contextlib
import socket
import subprocess
import sys
from collections.abc import Iterator

import pytest

from tests.cli.conftest import invoke, tiny

__all__ = ["dask_cluster", "free_port", "invoke", "tiny"]

CLUSTER_START_SECONDS = 300
"""The longest a scheduler and its workers may take to start (an upper bound: seconds)."""
CLUSTER_STOP_SECONDS = 10
"""How long the scheduler may take to stop."""


def free_port() -> int:
    """A free TCP port on the loopback interface."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def dask_cluster(workers: int) -> Iterator[tuple[str, list[subprocess.Popen]]]:
    """A ``dask scheduler`` on 127.0.0.1 and ``workers`` one-thread ``dask worker`` processes
    (none: a scheduler whose tasks wait); its address and the worker processes. All are
    stopped afterwards: the workers killed (nothing of theirs is kept), the scheduler ended."""
    from distributed import Client

    port = free_port()
    address = f"tcp://127.0.0.1:{port}"
    dask = [sys.executable, "-m", "dask"]
    quiet = {"stdout": subprocess.DEVNULL, "stderr": subprocess.DEVNULL}
    procs = [subprocess.Popen([*dask, "scheduler", "--host", "127.0.0.1", "--port", str(port),
                               "--no-dashboard"], **quiet)]  # fmt: skip
    worker = [*dask, "worker", address, "--nthreads", "1", "--no-nanny", "--no-dashboard"]
    started = [subprocess.Popen([*worker, "--name", f"w{k}"], **quiet) for k in range(workers)]
    procs += started
    try:
        with Client(address, timeout=CLUSTER_START_SECONDS) as c:
            if workers:
                c.wait_for_workers(workers, timeout=CLUSTER_START_SECONDS)
        yield address, started
    finally:
        for p in started:
            if p.poll() is None:
                p.kill()
        if procs[0].poll() is None:
            procs[0].terminate()
        for p in procs:
            try:
                p.wait(timeout=CLUSTER_STOP_SECONDS)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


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

"""An ensemble through a Dask scheduler with two worker processes (``dask scheduler``, ``dask
worker``, started here on localhost): a worker killed mid-member, its member resumed from its
checkpoint on the other worker, and every member the same, bit for bit, as an uninterrupted run."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr

from floedem.ensemble.definition import MEMBER_CONFIG, MEMBER_OUTPUT
from floedem.ensemble.members import read_progress, read_result

from .conftest import dask_cluster, invoke, tiny

FIELDS = ("x", "y", "u", "v", "diameter", "concentration", "thickness", "mass")
DAYS = 0.2
START_SECONDS = 300
"""The longest the scheduler, the workers and the members may take to start (an upper
bound: they take seconds)."""


@pytest.fixture
def scheduler():
    """A ``dask scheduler`` and two one-thread ``dask worker`` processes; their address and
    the worker processes, all stopped afterwards."""
    with dask_cluster(2) as running:
        yield running


def test_ensemble_through_a_scheduler_survives_a_killed_worker(tmp_path, scheduler) -> None:
    address, workers = scheduler
    cfg = tiny(tmp_path, days=DAYS)
    out = tmp_path / "e"
    args = ["ensemble", cfg, "--vary", "contact.restitution=0.3,0.7", "--scheduler", address,
            "--out", str(out), "--quiet"]  # fmt: skip
    driver = subprocess.Popen(
        [sys.executable, "-m", "floedem.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        cwd=tmp_path,
    )
    killed = None
    deadline = time.time() + START_SECONDS
    while killed is None and time.time() < deadline and driver.poll() is None:
        for name in ("member-000", "member-001"):
            running = read_progress(out / name)  # the member's worker, and its process
            checkpointed = (out / name / "member.checkpoint.npz").exists()
            if running and checkpointed and read_result(out / name) is None:
                assert running["pid"] in {w.pid for w in workers}
                os.kill(running["pid"], signal.SIGKILL)  # the worker dies mid-member
                killed = (name, running["worker"])
                break
        time.sleep(0.02)
    text = driver.communicate(timeout=4 * START_SECONDS)[0].decode()
    assert killed is not None, "no member was caught running: " + text
    assert driver.returncode == 0, text
    assert "2 members run, 0 finished before, 0 failed" in text
    name, first_worker = killed
    result = read_result(out / name)
    assert result["status"] == "finished"
    assert result["worker"] != first_worker  # the other worker took it over ...
    assert 3600.0 <= result["resumed_from"] < DAYS * 86400  # ... from a checkpoint
    # every member equals an uninterrupted run of its configuration, bit for bit
    for member in ("member-000", "member-001"):
        plain = tmp_path / f"{member}-plain.nc"
        r = invoke("run", str(out / member / MEMBER_CONFIG), "--out", str(plain), "--quiet")
        assert r.exit_code == 0, r.output
        with (
            xr.open_dataset(out / member / MEMBER_OUTPUT, decode_times=False) as a,
            xr.open_dataset(plain, decode_times=False) as b,
        ):
            assert np.array_equal(a.time.values, b.time.values)
            for field in FIELDS:
                assert np.array_equal(a[field].values, b[field].values, equal_nan=True), (
                    member,
                    field,
                )
            assert a.attrs["number_of_steps"] == b.attrs["number_of_steps"]
        with (
            xr.open_dataset(out / member / "member_grid.nc") as a,
            xr.open_dataset(plain.with_name(plain.stem + "_grid.nc")) as b,
        ):
            assert np.array_equal(a.sithick.values, b.sithick.values, equal_nan=True)
    # rerun: both members are kept
    r = invoke(*args)
    assert r.exit_code == 0, r.output
    assert "0 members run, 2 finished before" in r.output

"""Ensembles run on Dask: members are ordinary runs, a failed member does not stop the others,
a rerun keeps what finished, and the collected dataset holds the members and their summaries."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import xarray as xr
from filelock import FileLock

import floedem.ensemble
from floedem.ensemble import define
from floedem.ensemble.collection import COLLECTED, QUANTILES
from floedem.ensemble.definition import MEMBER_CONFIG, MEMBER_OUTPUT, check_manifest
from floedem.ensemble.members import read_result

from .conftest import invoke, tiny

FIELDS = ("x", "y", "u", "v", "diameter", "concentration", "thickness", "mass")
DAYS = 1.5
"""Members long enough to be interrupted after their first checkpoint (1 h): about 2.5 s of
running left then, against the member's 0.5 s between looks at the stop event and the
driver's own delay (at 0.35 d, 0.7 s left, a loaded machine let the member finish first)."""
START_SECONDS = 300
"""The longest a command and its cluster may take to start (an upper bound: seconds)."""


def test_ensemble_command_on_a_local_cluster(tmp_path) -> None:
    cfg = tiny(tmp_path)
    out = tmp_path / "e"
    args = ["ensemble", cfg, "--vary", "drag.water_drag_coefficient=0.003,0.006", "--workers", "2",
            "--out", str(out), "--quiet"]  # fmt: skip
    r = invoke(*args)
    assert r.exit_code == 0, r.output
    assert "2 members run, 0 finished before, 0 failed" in r.output
    # a member is an ordinary run: `floedem run` of its config.toml gives the same bits
    member = out / "member-001"
    plain = tmp_path / "plain.nc"
    r = invoke("run", str(member / MEMBER_CONFIG), "--out", str(plain), "--quiet")
    assert r.exit_code == 0, r.output
    with xr.open_dataset(member / MEMBER_OUTPUT) as a, xr.open_dataset(plain) as b:
        assert a.attrs["ensemble_member"] == "member-001"
        for name in FIELDS:
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name
    assert (member / "member.checkpoint.npz").exists() and (member / "member_grid.nc").exists()
    workers = {read_result(out / f"member-00{k}")["worker"] for k in range(2)}
    assert all(w.startswith("tcp://") for w in workers)
    # the collected dataset: a member dimension, the varied key as its coordinate
    with xr.open_dataset(out / COLLECTED) as ds:
        assert list(ds.member.values) == ["member-000", "member-001"]
        assert list(ds.drag_water_drag_coefficient.values) == [0.003, 0.006]
        assert ds.drag_water_drag_coefficient.attrs["config_key"] == "drag.water_drag_coefficient"
        sithick = []
        for k in range(2):
            with xr.open_dataset(out / f"member-00{k}" / "member_grid.nc") as g:
                sithick.append(g.sithick.values)
            with xr.open_dataset(out / f"member-00{k}" / MEMBER_OUTPUT) as p:
                h = p.thickness.values[-1]
                assert ds.final_max_thickness.values[k] == np.nanmax(h)
                assert np.isclose(ds.final_mean_thickness.values[k], np.nanmean(h))
                area = np.pi / 4 * p.diameter.values[-1] ** 2
                assert np.isclose(
                    ds.final_ice_extent.values[k], area[p.concentration.values[-1] >= 0.15].sum()
                )
        sithick = np.array(sithick)
        assert np.allclose(ds.grid_sithick_mean.values, np.mean(sithick, axis=0), equal_nan=True)
        assert np.allclose(ds.grid_sithick_std.values, np.std(sithick, axis=0), equal_nan=True)
        q = np.nanquantile(ds.final_max_thickness.values, QUANTILES)
        assert np.allclose(ds.final_max_thickness_quantile.values, q)
        # the thicker drag thickens the jam faster: the response has the expected sign
        assert ds.final_max_thickness.values[1] > ds.final_max_thickness.values[0]
    # the same command again: nothing is run, nothing is rewritten
    stamp = (member / MEMBER_OUTPUT).stat().st_mtime_ns
    r = invoke(*args)
    assert r.exit_code == 0, r.output
    assert "0 members run, 2 finished before" in r.output
    assert (member / MEMBER_OUTPUT).stat().st_mtime_ns == stamp
    # figures
    for kind in ("spread", "response"):
        fig = tmp_path / f"{kind}.png"
        r = invoke("ensemble-plot", str(out), "--kind", kind, "--mark", "0.0045", "--out", str(fig))
        assert r.exit_code == 0, r.output
        assert fig.stat().st_size > 1000
    r = invoke("ensemble-plot", str(out), "--diagnostic", "nothing")
    assert r.exit_code == 2 and "max_thickness" in r.output
    r = invoke("ensemble-collect", str(out), "--out", cfg)
    assert r.exit_code == 2 and "not this ensemble's collection" in r.output


def test_python_api_with_a_client_a_failed_member_and_a_rerun(tmp_path, client) -> None:
    folder = tmp_path / "e"
    e = define(tiny(tmp_path), folder, vary=["contact.restitution=0.2,0.5,0.8"])
    check_manifest(e)
    (folder / "member-001").mkdir()
    blocker = FileLock(folder / "member-001" / "member.nc.lock")
    blocker.acquire()  # as if another run wrote member-001's output
    try:
        ds = floedem.ensemble.run(e, client=client, progress=False)
    finally:
        blocker.release()
    with ds:
        assert list(ds.member.values) == ["member-000", "member-002"]  # the others went on
        missing = json.loads(ds.attrs["members_missing"])
        assert list(missing) == ["member-001"] and "in use" in missing["member-001"]
        assert list(ds.contact_restitution.values) == [0.2, 0.8]
    assert read_result(folder / "member-001")["status"] == "failed"
    stamp = (folder / "member-000" / MEMBER_OUTPUT).stat().st_mtime_ns
    again = define(tiny(tmp_path), folder, vary=["contact.restitution=0.2,0.5,0.8"])
    with floedem.ensemble.run(again, client=client, progress=False) as ds:
        assert list(ds.member.values) == ["member-000", "member-001", "member-002"]
        assert json.loads(ds.attrs["members_missing"]) == {}
    assert (folder / "member-000" / MEMBER_OUTPUT).stat().st_mtime_ns == stamp  # kept


def test_interrupted_command_resumes_on_rerun(tmp_path, client) -> None:
    """Ctrl-C on `floedem ensemble` stops its local cluster mid-member; the same ensemble run
    again resumes the member from its checkpoint, and it equals an uninterrupted run."""
    cfg = tiny(tmp_path, days=DAYS)
    out = tmp_path / "e"
    vary = "contact.restitution=0.4"
    driver = subprocess.Popen(
        [sys.executable, "-m", "floedem.cli", "ensemble", cfg, "--vary", vary, "--workers", "1",
         "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=tmp_path,
    )  # fmt: skip
    member = out / "member-000"
    deadline = time.time() + START_SECONDS
    while not (member / "member.checkpoint.npz").exists() and time.time() < deadline:
        time.sleep(0.02)
    assert driver.poll() is None, driver.communicate()[0].decode()
    driver.send_signal(signal.SIGINT)
    text = driver.communicate(timeout=START_SECONDS)[0].decode()
    assert driver.returncode == 130, text
    assert "rerun the same command" in text
    stopped = read_result(member)  # stopped cleanly at the end of a batch, with a checkpoint
    assert stopped["status"] == "interrupted" and stopped["simulated_days"] < DAYS
    e = define(cfg, out, vary=[vary])
    with floedem.ensemble.run(e, client=client, progress=False) as ds:
        assert list(ds.member.values) == ["member-000"]
    result = read_result(member)
    assert result["status"] == "finished"
    assert result["resumed_from"] == pytest.approx(stopped["simulated_days"] * 86400)
    plain = tmp_path / "plain.nc"
    r = invoke("run", str(member / MEMBER_CONFIG), "--out", str(plain), "--quiet")
    assert r.exit_code == 0, r.output
    raw = {"decode_times": False}
    with xr.open_dataset(member / MEMBER_OUTPUT, **raw) as a, xr.open_dataset(plain, **raw) as b:
        assert np.array_equal(a.time.values, b.time.values)
        for name in FIELDS:
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name


def test_clear_overlaps_reaches_the_members(tmp_path, client) -> None:
    """With clear_overlaps (--clear-overlaps) a jitter the start-up check refuses runs: each
    member's ice is pushed clear before its first step, and its output says so."""
    from floedem.safety import PAIR_OVERLAP_TOLERANCE

    jitter = 2 * PAIR_OVERLAP_TOLERANCE * 1000.0 / 4  # twice the bound for the jam's 1000 m
    folder = tmp_path / "e"
    args = dict(members=2, settings=[f"domain.jitter={jitter}", "time.days=0.02"])
    e = define(tiny(tmp_path), folder, clear_overlaps=True, **args)
    with floedem.ensemble.run(e, client=client, progress=False) as ds:
        assert ds.attrs["members_collected"] == 2
    for name in ("member-000", "member-001"):
        assert read_result(folder / name)["status"] == "finished"
        with xr.open_dataset(folder / name / MEMBER_OUTPUT) as out:
            assert "particles moved" in out.attrs["initial_overlaps_cleared"]
    # the CLI: the same ensemble again, without --clear-overlaps, is not run
    cli = ["ensemble", tiny(tmp_path), "--members", "2", "--set", f"domain.jitter={jitter}",
           "--days", "0.02", "--out", str(folder), "--dry-run"]  # fmt: skip
    r = invoke(*cli)
    assert r.exit_code == 2 and "--clear-overlaps" in r.output
    r = invoke(*cli, "--clear-overlaps")
    assert r.exit_code == 0, r.output
    assert "a rerun of the ensemble there" in " ".join(r.output.split())

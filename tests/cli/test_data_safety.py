"""A user's files are never lost or mixed: locks, no silent overwrite, checked resumes, signals,
checkpoints that cannot be mistaken, escaped paths, runaway runs, clear messages."""

from __future__ import annotations

import contextlib
import os
import re
import resource
import shutil
import signal
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import netCDF4
import numpy as np
import pytest
import xarray as xr

from floedem.output.checkpoint import read_checkpoint
from floedem.timeaxis import elapsed_seconds

from .conftest import invoke, tiny

DAY = 86400.0


def _spawn(tmp_path, *args: str) -> subprocess.Popen:
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "floedem.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env=env,
        cwd=tmp_path,
    )


def _wait_for(path, proc: subprocess.Popen, seconds: float = 120.0) -> None:
    deadline = time.time() + seconds
    while not path.exists() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.1)
    assert path.exists(), proc.communicate(timeout=60)[0].decode()


def _run_cli(
    tmp_path, *args: str, timeout: float = 300.0, preexec_fn=None
) -> subprocess.CompletedProcess:
    """``floedem ARGS`` as its own process, killed after ``timeout`` s (a runaway fails the
    test instead of hanging it)."""
    return subprocess.run(
        [sys.executable, "-m", "floedem.cli", *args],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env={**os.environ, "PYTHONUNBUFFERED": "1", "COLUMNS": "400"},
        cwd=tmp_path,
        timeout=timeout,
        preexec_fn=preexec_fn,
        text=True,
    )


@contextlib.contextmanager
def _small_disk(path: Path, size: int):
    """A real file system of ``size`` bytes (a tmpfs) mounted at ``path``; skips where mounting
    is not permitted."""
    path.mkdir()
    if shutil.which("mount") is None:
        pytest.skip("no mount command")
    mounted = subprocess.run(
        ["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
        capture_output=True,
        text=True,
    )
    if mounted.returncode != 0:
        pytest.skip(f"a small tmpfs cannot be mounted here: {mounted.stderr.strip()}")
    try:
        yield path
    finally:
        if subprocess.run(["umount", str(path)], capture_output=True).returncode != 0:
            subprocess.run(["umount", "-l", str(path)], capture_output=True)


def _records(path) -> int:
    with netCDF4.Dataset(path) as ds:
        return len(ds.dimensions["time"])


# ------------------------------------------------------------------ one writer per output --
def test_a_second_run_on_the_same_output_stops_at_once(tmp_path) -> None:
    first = tiny(tmp_path, "busy", days=6.0)
    proc = _spawn(tmp_path, "run", first, "--quiet")
    _wait_for(tmp_path / "busy.checkpoint.npz", proc)  # under way, files locked
    second = invoke("run", first, "--quiet", "--days", "0.002", "--overwrite")
    assert second.exit_code == 2
    assert "in use by another floedem run (process" in second.output
    assert f"process {proc.pid} " in second.output
    info = invoke("info", str(tmp_path / "busy.nc"))
    assert "being written by a floedem run" in info.output  # not "damaged"
    proc.send_signal(signal.SIGINT)
    text = proc.communicate(timeout=120)[0].decode()
    assert proc.returncode == 130, text
    with xr.open_dataset(tmp_path / "busy.nc") as ds:  # the first run's file is intact
        assert ds.sizes["time"] >= 2 and ds.attrs["run_status"].startswith("interrupted")
    assert not (tmp_path / "busy.nc.lock").exists()  # released


# ------------------------------------------------------------------ no silent overwrite --
def test_existing_outputs_are_refused_unless_overwrite(tmp_path) -> None:
    cfg = tiny(tmp_path, days=0.02)
    assert invoke("run", cfg, "--quiet").exit_code == 0
    before = (tmp_path / "tiny.nc").read_bytes()
    again = invoke("run", cfg, "--quiet")
    assert (
        again.exit_code == 2 and "exists already" in again.output and "--overwrite" in again.output
    )
    assert (tmp_path / "tiny.nc").read_bytes() == before
    # a checkpoint alone (a Ctrl-C'd run's progress) is protected as well
    (tmp_path / "tiny.nc").unlink()
    (tmp_path / "tiny_grid.nc").unlink()
    alone = invoke("run", cfg, "--quiet")
    assert (
        alone.exit_code == 2 and "checkpoint" in alone.output and "exists already" in alone.output
    )
    assert invoke("run", cfg, "--quiet", "--overwrite").exit_code == 0
    assert _records(tmp_path / "tiny.nc") >= 2


def test_an_output_is_never_an_input_or_another_output(tmp_path) -> None:
    cfg = tiny(tmp_path, days=0.02)
    text = (tmp_path / "tiny.toml").read_text()
    r = invoke("run", cfg, "--quiet", "--out", cfg, "--overwrite")
    assert r.exit_code == 2 and "this is the configuration file, an input" in r.output
    assert (tmp_path / "tiny.toml").read_text() == text
    notes = tmp_path / "notes.txt"
    notes.write_text("my notes")
    r = invoke("run", cfg, "--quiet", "--out", str(notes))
    assert r.exit_code == 2 and "exists already" in r.output
    assert notes.read_text() == "my notes"
    same = tmp_path / "same.nc"
    r = invoke(
        "run", cfg, "--quiet", "--out", str(same), "--set", f'output.checkpoint_path="{same}"'
    )
    assert r.exit_code == 2 and "the same file as output.path" in r.output
    assert not same.exists()


# ------------------------------------------------------------- resume checks its files --
def test_resume_refuses_an_output_of_another_run(tmp_path) -> None:
    cfg = tiny(tmp_path, "st", days=0.05)
    assert invoke("run", cfg, "--quiet", "--days", "0.02").exit_code == 0
    kept = tmp_path / "kept.npz"
    os.replace(tmp_path / "st.checkpoint.npz", kept)
    # another run (same configuration, same particle count) replaces st.nc
    assert invoke("run", cfg, "--quiet", "--days", "0.03", "--overwrite").exit_code == 0
    before = (tmp_path / "st.nc").read_bytes()
    r = invoke("resume", str(kept), "--days", "0.04", "--quiet")
    assert r.exit_code == 2 and "written by another run" in r.output and "--out" in r.output
    assert (tmp_path / "st.nc").read_bytes() == before  # left exactly as it was


def test_resume_with_the_output_gone_needs_a_new_file(tmp_path) -> None:
    cfg = tiny(tmp_path, "gone", days=0.05)
    assert invoke("run", cfg, "--quiet", "--days", str(1.0 / 24)).exit_code == 0
    (tmp_path / "gone.nc").unlink()
    checkpoint = str(tmp_path / "gone.checkpoint.npz")
    r = invoke("resume", checkpoint, "--days", "0.05", "--quiet")
    assert r.exit_code == 2 and "missing" in r.output and "--out NEW.nc" in r.output
    new = tmp_path / "new.nc"
    r = invoke("resume", checkpoint, "--days", "0.05", "--quiet", "--out", str(new))
    assert r.exit_code == 0, r.output
    with xr.open_dataset(new) as ds:  # the records from the checkpoint (1 h) on
        times = elapsed_seconds(ds)
    assert times.min() > 3600.0 - 1e-6 and times.max() == pytest.approx(0.05 * DAY)


def test_resume_from_another_folder_continues_the_same_file(tmp_path, monkeypatch) -> None:
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    text = Path(tiny(tmp_path, "x", days=0.05)).read_text()
    (work / "rel.toml").write_text(text.replace(str(tmp_path / "x.nc"), "rel.nc"))
    assert invoke("run", "rel.toml", "--quiet", "--days", str(1.0 / 24)).exit_code == 0
    written = _records(work / "rel.nc")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    r = invoke("resume", str(work / "rel.checkpoint.npz"), "--days", "0.05", "--quiet")
    assert r.exit_code == 0, r.output
    assert not (elsewhere / "rel.nc").exists()
    assert _records(work / "rel.nc") > written


def test_resume_names_where_the_run_is(tmp_path) -> None:
    cfg = tiny(tmp_path, days=0.1)
    assert invoke("run", cfg, "--quiet", "--days", str(1.0 / 24)).exit_code == 0
    r = invoke("resume", str(tmp_path / "tiny.checkpoint.npz"), "--days", "0.01")
    assert r.exit_code == 2
    assert "the run is at t = 0.0416667 d" in r.output and "--days above" in r.output


# ------------------------------------------------------------------------------ signals --
@pytest.mark.parametrize("name, status", [("SIGTERM", 143), ("SIGHUP", 129)])
def test_sigterm_and_sighup_stop_like_ctrl_c(tmp_path, name: str, status: int) -> None:
    cfg = tiny(tmp_path, "term", days=6.0)
    proc = _spawn(tmp_path, "run", cfg, "--quiet")
    checkpoint = tmp_path / "term.checkpoint.npz"
    _wait_for(checkpoint, proc)
    first = checkpoint.stat().st_mtime_ns
    time.sleep(0.5)
    proc.send_signal(getattr(signal, name))
    text = proc.communicate(timeout=120)[0].decode()
    assert proc.returncode == status, text
    assert "Traceback" not in text and f"by {name}" in text and "floedem resume" in text
    with xr.open_dataset(tmp_path / "term.nc") as ds:
        assert ds.attrs["run_status"].startswith(f"interrupted by {name}")
        stopped = float(elapsed_seconds(ds)[-1])
    data = read_checkpoint(checkpoint)  # written at the stop, where the file ends
    assert checkpoint.stat().st_mtime_ns > first
    assert float(data["clock"][0]) == pytest.approx(stopped)


@pytest.mark.parametrize("name, status", [("SIGINT", 130), ("SIGTERM", 143)])
def test_a_signal_while_starting_ends_without_a_traceback(tmp_path, name, status) -> None:
    cfg = tiny(tmp_path, "early", days=0.05)
    proc = _spawn(tmp_path, "run", cfg, "--quiet")
    time.sleep(1.0)  # loading numpy, numba and the compiled kernels
    proc.send_signal(getattr(signal, name))
    text = proc.communicate(timeout=120)[0].decode()
    assert proc.returncode == status, text
    assert "Traceback" not in text and "Aborted" not in text and name in text
    assert not (tmp_path / "early.nc.lock").exists()


def test_a_stop_swallowed_by_a_finaliser_still_stops_the_start_without_a_traceback(
    capsys,
) -> None:
    # numba's first compile frees LLVM objects in __del__ and llvmlite calls back into Python
    # when it writes its cache: a Ctrl-C landing there can only be printed by Python ("Exception
    # ignored in ..."). The start-up must print nothing of it and still stop at once.
    from floedem.cli.commands import _errors_reported

    class Finalised:
        def __del__(self) -> None:
            signal.raise_signal(signal.SIGINT)
            sum(range(1000))  # the handler runs here, inside __del__

    hook = sys.unraisablehook
    handler = signal.getsignal(signal.SIGINT)
    deadline = time.monotonic() + 10.0
    with pytest.raises(SystemExit) as stopped:
        with _errors_reported():
            Finalised()  # freed at once: the signal lands in its finaliser
            while time.monotonic() < deadline:  # the next lines of Python: the stop comes here
                pass
    assert stopped.value.code == 130
    assert time.monotonic() < deadline - 5.0
    text = capsys.readouterr()
    assert "Exception ignored" not in text.err + text.out
    assert "Traceback" not in text.err + text.out
    assert "stopped by SIGINT before the run started" in text.err + text.out
    assert signal.getsignal(signal.SIGINT) is handler
    assert sys.unraisablehook is hook


# --------------------------------------------------------------------- checkpoint files --
def _damaged_copies(good, tmp_path):
    raw = good.read_bytes()
    flipped = bytearray(raw)
    flipped[len(raw) // 2] ^= 0xFF
    copies = {
        "truncated": raw[: len(raw) // 2],
        "flipped": bytes(flipped),
        "empty": b"",
        "text": b"not a checkpoint at all\n",
    }
    for name, content in copies.items():
        (tmp_path / f"{name}.npz").write_bytes(content)
    # a valid archive whose arrays were changed: only the checksum can tell
    data = read_checkpoint(good)
    data["state_mass"] = data["state_mass"] * 1.5
    np.savez(tmp_path / "edited.npz", **data)
    # an archive of Python objects (pickles), never loaded
    np.savez(tmp_path / "pickled.npz", config=np.array([{"a": 1}], dtype=object))
    return [*copies, "edited", "pickled"]


def test_damaged_or_foreign_checkpoints_get_one_clear_line(tmp_path) -> None:
    cfg = tiny(tmp_path, days=0.05)
    assert invoke("run", cfg, "--quiet", "--days", str(1.0 / 24)).exit_code == 0
    good = tmp_path / "tiny.checkpoint.npz"
    assert zipfile.is_zipfile(good)
    for name in _damaged_copies(good, tmp_path):
        r = invoke("resume", str(tmp_path / f"{name}.npz"), "--days", "0.05")
        assert r.exit_code == 2, (name, r.output)
        lines = [line for line in r.output.splitlines() if line.strip()]
        assert len(lines) == 1 and f"{name}.npz" in lines[0], (name, r.output)
        assert "Traceback" not in r.output and "unsafe" not in r.output, name
        assert "pickle" not in r.output.lower() or name == "pickled", name
    words = {"edited": "checksum", "empty": "empty", "pickled": "never loaded"}
    for name, word in words.items():
        r = invoke("resume", str(tmp_path / f"{name}.npz"), "--days", "0.05")
        assert word in r.output, (name, r.output)


# ------------------------------------------------------------------------- paths, TOML --
@pytest.mark.parametrize("name", ["a\tb.nc", 'q"x.nc', "under score + space.nc"])
def test_odd_output_names_are_written_as_given(tmp_path, monkeypatch, name: str) -> None:
    monkeypatch.chdir(tmp_path)
    cfg = tiny(tmp_path, days=0.01)
    r = invoke("run", cfg, "--quiet", "--out", name)
    assert r.exit_code == 0, r.output
    assert (tmp_path / name).is_file()
    with xr.open_dataset(tmp_path / name) as ds:
        assert "path = " in ds.attrs["config"]


def test_a_backslash_in_a_name_is_refused_not_mangled(tmp_path, monkeypatch) -> None:
    """The NetCDF library turns a backslash into a folder separator; say so before the run."""
    monkeypatch.chdir(tmp_path)
    r = invoke("run", tiny(tmp_path, days=0.01), "--quiet", "--out", "out\\run1.nc")
    assert r.exit_code == 2 and "backslash" in r.output
    assert sorted(p.name for p in tmp_path.iterdir()) == ["tiny.toml"]


def test_unwritable_output_places_are_found_before_the_run(tmp_path) -> None:
    cfg = tiny(tmp_path, days=0.05)
    blocker = tmp_path / "plain-file"
    blocker.write_text("")
    r = invoke("run", cfg, "--quiet", "--set", f'output.checkpoint_path="{blocker}/ck.npz"')
    assert r.exit_code == 2 and "is a file, not a folder" in r.output
    assert not (tmp_path / "tiny.nc").exists()  # nothing was computed or written
    r = invoke("run", cfg, "--quiet", "--out", str(tmp_path / ("n" * 300 + ".nc")))
    assert r.exit_code == 2 and "file name too long" in r.output


def test_a_config_with_a_byte_order_mark_runs(tmp_path) -> None:
    tiny(tmp_path, days=0.01)
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + (tmp_path / "tiny.toml").read_bytes())
    r = invoke("run", str(path), "--quiet")
    assert r.exit_code == 0, r.output


# ------------------------------------------------------------------------ runaway runs --
@pytest.mark.parametrize(
    "args, words",
    [
        (["--output-interval", "0.001", "--days", "1000"], "GB"),
        (["--dt", "1e-9"], "time steps"),
        (["--set", "contact.elastic_modulus=1e300"], "time steps"),
    ],
)
def test_runaway_runs_are_refused_with_the_numbers(tmp_path, args, words) -> None:
    cfg = tiny(tmp_path, days=1.0)
    start = time.perf_counter()
    r = invoke("run", cfg, "--quiet", *args)
    assert r.exit_code == 2, r.output
    assert words in r.output and "--force" in r.output
    assert time.perf_counter() - start < 60
    assert not (tmp_path / "tiny.nc").exists() and not (tmp_path / "tiny.nc.lock").exists()


def test_a_density_no_ice_has_is_refused(tmp_path) -> None:
    r = invoke("run", tiny(tmp_path, days=0.01), "--set", "ice.ice_density=1e-300")
    assert r.exit_code == 2 and "ice.ice_density" in r.output and "100" in r.output


def test_a_flag_is_not_a_number(tmp_path) -> None:
    r = invoke("run", tiny(tmp_path, days=0.01), "--set", "time.time_step=true")
    assert r.exit_code == 2 and "time.time_step" in r.output and "true/false" in r.output


# --------------------------------------------------------------------------- killed run --
def test_info_tells_a_killed_run_from_a_running_one(tmp_path) -> None:
    cfg = tiny(tmp_path, "killed", days=6.0)
    proc = _spawn(tmp_path, "run", cfg, "--quiet")
    _wait_for(tmp_path / "killed.checkpoint.npz", proc)
    proc.kill()
    proc.communicate(timeout=60)
    r = invoke("info", str(tmp_path / "killed.nc"))
    assert r.exit_code == 0, r.output
    assert "killed or crashed" in r.output
    # and the killed run's files take a new run once it is resumed
    resumed = invoke("resume", str(tmp_path / "killed.checkpoint.npz"), "--days", "0.2", "--quiet")
    assert resumed.exit_code == 0, resumed.output


@pytest.mark.skipif(os.geteuid() == 0, reason="root may write in any folder")
def test_a_checkpoint_in_an_unwritable_folder_is_found_before_the_run(tmp_path) -> None:
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        r = invoke(
            "run",
            tiny(tmp_path, days=0.05),
            "--quiet",
            "--set",
            f'output.checkpoint_path="{locked}/ck.npz"',
        )
    finally:
        locked.chmod(0o700)
    assert r.exit_code == 2 and "no permission to write in the folder" in r.output
    assert not (tmp_path / "tiny.nc").exists()


def test_a_start_up_signal_lost_in_a_finaliser_still_stops_the_run(tmp_path, monkeypatch) -> None:
    """A stop signal whose exception lands in a ``__del__`` (numba's compiler frees LLVM objects
    there) is printed and dropped by Python; the start-up remembers it and stops before the
    run begins: exit 130, nothing written, the output free for another run."""
    import floedem.runner
    from floedem.cli import commands

    build = floedem.runner.build_simulation

    class Finaliser:
        def __del__(self) -> None:
            commands._stop_during_startup(signal.SIGINT, None)

    def build_and_lose_a_signal(*args, **kwargs):
        built = build(*args, **kwargs)
        Finaliser()  # collected at once: its exception is only printed
        return built

    monkeypatch.setattr(floedem.runner, "build_simulation", build_and_lose_a_signal)
    cfg = tiny(tmp_path, "lost", days=0.05)
    result = invoke("run", cfg, "--quiet")
    assert result.exit_code == 130, result.output
    assert "stopped by SIGINT before the run started" in result.output
    assert not (tmp_path / "lost.nc").exists()
    monkeypatch.setattr(floedem.runner, "build_simulation", build)
    assert invoke("run", cfg, "--quiet").exit_code == 0  # the locks were released


# ------------------------------------------------------ schedules that would cut the step --
@pytest.mark.parametrize(
    "tiny_interval, key",
    [
        (("--set", "output.checkpoint_interval_hours=1e-9"), "output.checkpoint_interval_hours"),
        (("--output-interval", "1e-9"), "output.interval_hours"),
    ],
)
def test_an_interval_below_the_time_step_is_refused_naming_the_key(
    tmp_path, tiny_interval, key
) -> None:
    """The issue's runaway: a 1e-9 h checkpoint interval cut every step to 3.6e-6 s and wrote a
    checkpoint each step, silently. It is refused before the run, --force or not."""
    cfg = tiny(tmp_path, days=1.0)
    r = _run_cli(tmp_path, "run", cfg, "--quiet", *tiny_interval, timeout=240)
    assert r.returncode == 2, r.stdout
    assert key in r.stdout and "shorter than the time step" in r.stdout
    assert not any(tmp_path.glob("tiny*.nc*")) and not any(tmp_path.glob("tiny*.npz*"))
    forced = invoke("run", cfg, "--quiet", "--force", *tiny_interval)
    assert forced.exit_code == 2 and key in forced.output


def test_the_runaway_estimate_counts_every_checkpoint_written(tmp_path) -> None:
    """A checkpoint every 3.6 s (allowed: above dt) for 10 days writes 240,000 checkpoints;
    each replaces the last, but their bytes count against the 10 GB bound."""
    cfg = tiny(tmp_path, "many", days=10.0)
    assert invoke("run", cfg, "--quiet", "--days", "0.01").exit_code == 0
    size = (tmp_path / "many.checkpoint.npz").stat().st_size  # a real checkpoint of this run
    for path in tmp_path.glob("many*.n*"):
        path.unlink()
    every = 0.001  # h
    r = _run_cli(
        tmp_path, "run", cfg, "--quiet", "--set", f"output.checkpoint_interval_hours={every}",
        timeout=240,
    )  # fmt: skip
    assert r.returncode == 2, r.stdout
    assert "--force" in r.stdout and "output.checkpoint_interval_hours" in r.stdout
    found = re.search(r"([0-9.e+]+) GB in ([0-9.e+]+) checkpoints", r.stdout)
    assert found, r.stdout
    count = 10 * 24 / every + 1
    assert float(found[2]) == pytest.approx(count, rel=0.01)
    assert float(found[1]) == pytest.approx(count * size / 1e9, rel=0.1)
    assert not (tmp_path / "many.nc").exists()


def test_a_resumed_run_counts_the_steps_its_schedules_force(tmp_path) -> None:
    """A resumed run is not refused for a short interval (its dt may have grown since it
    started), so the runaway estimate counts a step for every scheduled time."""
    from floedem.runner import build_simulation, config_from_checkpoint, release_files, run_size

    cfg = tiny(tmp_path, "forced", days=1.0)
    assert invoke("run", cfg, "--quiet", "--days", "0.02").exit_code == 0
    config, data = config_from_checkpoint(
        tmp_path / "forced.checkpoint.npz",
        ["time.days=1.0", "output.checkpoint_interval_hours=1e-9"],
    )
    sim, _ = build_simulation(config, checkpoint=data)
    try:
        size = run_size(sim, config)
    finally:
        release_files(sim)
    remaining = (1.0 - 0.02) * DAY
    assert size.steps >= remaining / (1e-9 * 3600.0)
    assert any(
        "time steps" in p and "output.checkpoint_interval_hours" in p for p in size.problems()
    )


# -------------------------------------------------------------- a full disk, a size limit --
def test_a_checkpoint_that_fills_the_disk_leaves_no_partial_file_and_is_named(tmp_path) -> None:
    """The checkpoint on a small disk of its own: the first fits, the second fills the disk.
    Its partial temporary file is removed (the disk is not left full), the message names the
    checkpoint, not the output, and says what is true: the output's records are intact and
    the checkpoint before resumes the run (which the test then does)."""
    cfg = tiny(tmp_path, "full", days=0.1)  # checkpoints at 1 h and 2 h
    assert invoke("run", cfg, "--quiet", "--days", "0.01").exit_code == 0
    size = (tmp_path / "full.checkpoint.npz").stat().st_size  # a real checkpoint of this run
    for path in tmp_path.glob("full*.n*"):
        path.unlink()
    with _small_disk(tmp_path / "disk", int(1.6 * size)) as disk:
        ck = disk / "full.checkpoint.npz"
        r = _run_cli(
            tmp_path, "run", cfg, "--quiet", "--set", f'output.checkpoint_path="{ck}"',
            timeout=300,
        )  # fmt: skip
        assert r.returncode == 3, r.stdout
        assert not ck.with_name(ck.name + ".tmp").exists()
        assert shutil.disk_usage(disk).free > size / 2  # not left full
        first = next(line for line in r.stdout.splitlines() if line.startswith("error:"))
        assert str(ck) in first and "No space left on device" in first
        assert "the output failed" not in r.stdout and "writing the output" not in r.stdout
        assert "writing the checkpoint" in first
        records = _records(tmp_path / "full.nc")
        line = next(line for line in r.stdout.splitlines() if str(tmp_path / "full.nc") in line)
        assert "intact" in line and f"{records:,} records" in line
        kept = float(read_checkpoint(ck)["clock"][0])
        assert kept == pytest.approx(3600.0)
        assert f"t = {kept / DAY:.4g} d" in r.stdout and f"floedem resume {ck}" in r.stdout
        new = tmp_path / "new.nc"
        resumed = invoke("resume", str(ck), "--quiet", "--out", str(new))
        assert resumed.exit_code == 0, resumed.output
    with xr.open_dataset(new) as ds:
        assert float(elapsed_seconds(ds)[-1]) == pytest.approx(0.1 * DAY)


NO_GRID = """
[run]
scenario = "jam"
[time]
days = 0.02
[domain]
width = 6000.0
loose_length = 96000.0
[forcing]
current_speed = 0.3
[output]
path = "{out}"
interval_hours = 1.0
checkpoint_interval_hours = 0.25
"""


def test_under_a_file_size_limit_the_message_claims_no_checkpoint_that_is_not_there(
    tmp_path,
) -> None:
    """RLIMIT_FSIZE (ulimit -f) between the output's size and a checkpoint's: every write of
    the output succeeds and the first checkpoint fails with EFBIG. The message names the
    checkpoint and the limit, says the output is intact, and, as no checkpoint exists, promises
    none."""
    cfg = tmp_path / "limit.toml"
    cfg.write_text(NO_GRID.format(out=tmp_path / "limit.nc"))
    assert invoke("run", str(cfg), "--quiet").exit_code == 0  # the sizes the files reach
    output = (tmp_path / "limit.nc").stat().st_size
    checkpoint = (tmp_path / "limit.checkpoint.npz").stat().st_size
    assert output < checkpoint, (output, checkpoint)
    limit = (output + checkpoint) // 2
    for path in tmp_path.glob("limit*.n*"):
        path.unlink()

    def limited() -> None:
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    r = _run_cli(tmp_path, "run", str(cfg), "--quiet", preexec_fn=limited, timeout=300)
    assert r.returncode == 3, r.stdout
    ck = tmp_path / "limit.checkpoint.npz"
    assert not ck.exists() and not ck.with_name(ck.name + ".tmp").exists()
    first = next(line for line in r.stdout.splitlines() if line.startswith("error:"))
    assert str(ck) in first and "File too large" in first and f"{limit:,} bytes" in first
    assert "floedem resume" not in r.stdout and "can resume" not in r.stdout
    assert "no checkpoint" in r.stdout
    records = _records(tmp_path / "limit.nc")
    line = next(line for line in r.stdout.splitlines() if str(tmp_path / "limit.nc") in line)
    assert "intact" in line and f"{records:,} records" in line

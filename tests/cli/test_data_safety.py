"""A user's files are never lost or mixed: locks, no silent overwrite, checked resumes, signals,
checkpoints that cannot be mistaken, escaped paths, runaway runs, clear messages."""

from __future__ import annotations

import os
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
        (["--output-interval", "1e-9"], "GB"),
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

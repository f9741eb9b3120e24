"""Bad input to the ensemble commands ends in one clear line and exit status 2, never a
traceback: scheduler addresses that are not one or where nothing answers, observations that
cannot be read."""

from __future__ import annotations

import subprocess
import sys
import time

import pytest

from floedem.ensemble.cluster import CONNECT_SECONDS, check_scheduler
from floedem.errors import InputError

from .conftest import free_port, invoke, tiny

START_SECONDS = 300
"""The longest a command may take to start and end here (an upper bound: seconds)."""


def test_bad_scheduler_addresses_are_one_line_errors(tmp_path) -> None:
    """Real commands, run at once: an address without a port, one that is no address, and a
    loopback port where no scheduler listens. Nothing is written into --out."""
    cfg = tiny(tmp_path)
    nobody = f"tcp://127.0.0.1:{free_port()}"
    cases = {"localhost": "not a scheduler address", "not a url": "not a scheduler address",
             nobody: "could not connect to a Dask scheduler at that address"}  # fmt: skip
    running = {}
    for k, address in enumerate(cases):
        out = tmp_path / f"e{k}"
        command = [sys.executable, "-m", "floedem.cli", "ensemble", cfg, "--vary",
                   "contact.restitution=0.3", "--scheduler", address, "--out", str(out),
                   "--quiet"]  # fmt: skip
        proc = subprocess.Popen(
            command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, cwd=tmp_path
        )
        running[address] = (proc, out)
    for address, (proc, out) in running.items():
        text = proc.communicate(timeout=START_SECONDS)[0].decode()
        assert proc.returncode == 2, (address, text)
        assert "Traceback" not in text and "Exception ignored" not in text, text
        errors = [line for line in text.splitlines() if line.startswith("error:")]
        assert len(errors) == 1, text
        flat = " ".join(text.split())
        assert address in flat and cases[address] in flat, text
        assert not out.exists()  # nothing written before the address was checked


def test_no_scheduler_at_an_address_is_said_within_the_connect_timeout() -> None:
    address = f"tcp://127.0.0.1:{free_port()}"
    started = time.monotonic()
    with pytest.raises(InputError, match="could not connect") as info:
        check_scheduler(address, timeout=2)
    assert time.monotonic() - started < 2 + 10  # the timeout, and a margin for a busy machine
    assert address in str(info.value)
    assert CONNECT_SECONDS <= 10  # Dask's own 30 s is too long to wait for a wrong address


TRACKS = "id,time,x,y\nb1,0,30000,30000\nb1,1800,{x},30010\nb2,0,20000,20000\n"
VORTEX = """
[run]
scenario = "vortex"
[time]
days = 0.05
[domain]
diameter = 4000.0
box_size = 60000.0
[output]
path = "{out}"
interval_hours = 0.5
"""


@pytest.mark.parametrize(
    "name, text, words",
    [
        ("cell.csv", TRACKS.format(x="3o100"), ["row 2", "column 'x'", "'3o100'", "not a number"]),
        (
            "time.csv",
            TRACKS.format(x="30100").replace("1800", "soon"),
            ["row 2", "column 'time'", "'soon'"],
        ),
        ("tracks.nc", "id,time,x,y\n", ["cannot be read as NetCDF"]),
    ],
)
def test_unreadable_observations_are_named(tmp_path, name: str, text: str, words) -> None:
    cfg = tmp_path / "vortex.toml"
    cfg.write_text(VORTEX.format(out=tmp_path / "v.nc"))
    path = tmp_path / name
    path.write_text(text)
    for extra in ((), ("--dry-run",)):
        r = invoke("calibrate", str(cfg), "--observations", str(path), "--fit",
                   "drag.air_drag_coefficient", "--out", str(tmp_path / "fit"), *extra)  # fmt: skip
        assert r.exit_code == 2, r.output
        assert isinstance(r.exception, SystemExit)  # a message, not a traceback
        flat = " ".join(r.output.split())
        assert str(path) in flat and all(w in flat for w in words), r.output
        assert not (tmp_path / "fit").exists()


def test_calibrate_with_a_bad_scheduler_address_writes_nothing(tmp_path, monkeypatch) -> None:
    import floedem.ensemble.cluster

    monkeypatch.setattr(floedem.ensemble.cluster, "CONNECT_SECONDS", 1)  # in-process: short
    cfg = tmp_path / "vortex.toml"
    cfg.write_text(VORTEX.format(out=tmp_path / "v.nc"))
    tracks = tmp_path / "tracks.csv"
    tracks.write_text(TRACKS.format(x="30100"))
    for address, words in (
        ("localhost", "not a scheduler address"),
        (f"tcp://127.0.0.1:{free_port()}", "could not connect"),
    ):
        r = invoke("calibrate", str(cfg), "--observations", str(tracks), "--fit",
                   "drag.air_drag_coefficient", "--scheduler", address, "--out",
                   str(tmp_path / "fit"))  # fmt: skip
        assert r.exit_code == 2, r.output
        assert isinstance(r.exception, SystemExit)
        flat = " ".join(r.output.split())
        assert address in flat and words in flat, r.output
        assert not (tmp_path / "fit").exists()


HELPER = """
import warnings
from floedem.cli.ensemble import _collection_warnings
from floedem.ensemble.collection import CollectionWarning

with warnings.catch_warnings(record=True) as shown:
    warnings.simplefilter("always")
    with _collection_warnings() as said:
        warnings.warn(CollectionWarning("member-001 has no grid"))
        warnings.warn(UserWarning("something else"))
assert said == ["member-001 has no grid"], said
assert [str(w.message) for w in shown] == ["something else"], shown
print("ok")
"""


def test_collection_warnings_are_said_and_others_passed_on() -> None:
    """The commands say the collection's warnings as warning: lines and pass the others on,
    once (in a process of its own, with a time limit: passing them on inside the recording
    once looped for ever)."""
    done = subprocess.run([sys.executable, "-c", HELPER], capture_output=True, timeout=60)
    assert done.returncode == 0 and done.stdout.decode().strip() == "ok", done.stderr.decode()

"""The user's workflow: configs, validation errors, run, resume, Ctrl-C."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
import tomllib

import numpy as np
import pytest
import xarray as xr

from floedem.config import ConfigError, default_config, load_config
from floedem.timeaxis import elapsed_seconds

from .conftest import invoke, tiny


@pytest.mark.parametrize(
    "scenario, preset",
    [
        ("channel", None),
        ("channel", "ca-0.0015"),
        ("vortex", None),
        ("jam", None),
        ("bohai-example", None),
        ("bohai-winter", None),
    ],
)
def test_show_config_round_trip(tmp_path, scenario: str, preset: str | None) -> None:
    args = ["show-config", scenario] + (["--preset", preset] if preset else [])
    result = invoke(*args)
    assert result.exit_code == 0, result.output
    text = result.output
    assert "[drag]" in text and "# " in text  # commented
    parsed = tomllib.loads(text)
    run = {"scenario": scenario, **({"preset": preset} if preset else {})}
    assert parsed == load_config({"run": run}).as_dict()
    # and it holds every default (the defaults are a subset of it)
    for section, values in default_config(scenario, preset).items():
        for key, value in values.items():
            assert parsed[section][key] == (list(value) if isinstance(value, tuple) else value)
    path = tmp_path / "c.toml"
    path.write_text(text)
    config = load_config(path)
    assert config.to_toml() == text  # the printed config is a fixed point


def test_printed_config_runs_unchanged(tmp_path) -> None:
    text = invoke("show-config", "jam").output.replace(
        'path = "jam.nc"', f'path = "{tmp_path / "j.nc"}"'
    )
    text = text.replace("days = 3.0", "days = 0.02")
    path = tmp_path / "jam.toml"
    path.write_text(text)
    result = invoke("run", str(path), "--quiet")
    assert result.exit_code == 0, result.output
    with xr.open_dataset(tmp_path / "j.nc") as ds:
        assert tomllib.loads(ds.attrs["config"])["run"]["scenario"] == "jam"


@pytest.mark.parametrize(
    "override, words",
    [
        ("contact.restitution=1.5", ["contact.restitution = 1.5", "less than or equal to 1"]),
        ("contact.restitutio=0.5", ["contact.restitutio", "unknown key"]),
        ("time.days='soon'", ["time.days", "valid number"]),
        ("time.days=-1", ["time.days = -1", "greater than 0"]),
        ("time.time_step=-2", ["time.time_step", "> 0"]),
        ("ice.max_concentration=1.5", ["ice.max_concentration", "less than or equal to 1"]),
        ("domain.concentration=0.95", ["domain.concentration", "ice.max_concentration"]),
        ("drag.drag_area='wet'", ["drag.drag_area", "'particle' or 'floes'"]),
        ("domain.lattice='round'", ["domain.lattice", "'square' or 'hexagonal'"]),
        ("output.interval_hours=0", ["output.interval_hours", "greater than 0"]),
        ("run.search='grid'", ["run.search", "'cells' or 'direct'"]),
        ("forcing.latitude=100", ["forcing.latitude", "less than or equal to 90"]),
        ("weather.wind=3", ["weather", "unknown section"]),
    ],
)
def test_validation_errors_name_key_value_and_range(tmp_path, override, words) -> None:
    extra = ["--set", "ice.max_concentration=0.9"] if "domain.concentration" in override else []
    result = invoke("run", tiny(tmp_path), "--set", override, *extra)
    assert result.exit_code == 2
    for word in words:
        assert word in result.output, result.output
    assert "Traceback" not in result.output


def test_every_problem_is_reported_at_once(tmp_path) -> None:
    result = invoke(
        "run",
        tiny(tmp_path),
        "--set",
        "contact.restitution=2",
        "--set",
        "time.days=0",
        "--set",
        "drag.air_drag_coefficient=-1",
    )
    assert result.exit_code == 2
    assert result.output.count("error:") == 3


def test_unclosed_polygon_and_unstable_step(tmp_path) -> None:
    path = tmp_path / "walls.toml"
    path.write_text(
        open(tiny(tmp_path)).read()
        + """
[[domain.extra_walls]]
kind = "polygon"
points = [[-5000.0, -500.0], [-4000.0, -500.0], [-4000.0, 500.0]]
"""
    )
    result = invoke("run", str(path))
    assert result.exit_code == 2
    assert "does not close" in result.output and "domain.extra_walls.0" in result.output
    result = invoke("run", tiny(tmp_path), "--dt", "500")
    assert result.exit_code == 2
    assert "time.time_step" in result.output and "unstable" in result.output


def test_bad_set_syntax_and_files(tmp_path) -> None:
    r = invoke("run", tiny(tmp_path), "--set", "days")
    assert r.exit_code == 2 and "section.key=value" in r.output
    r = invoke("run", str(tmp_path / "missing.toml"))
    assert r.exit_code == 2 and "no such file" in r.output
    bad = tmp_path / "bad.toml"
    bad.write_text("[run\nscenario=")
    r = invoke("run", str(bad))
    assert r.exit_code == 2 and "not valid TOML" in r.output
    r = invoke("run", "glacier")
    assert r.exit_code == 2 and "neither a scenario" in r.output
    with pytest.raises(ConfigError, match=r"run\.scenario: missing"):
        load_config({"time": {"days": 1.0}})


def test_run_info_plot_animate_end_to_end(tmp_path) -> None:
    cfg = tiny(tmp_path)
    result = invoke("run", cfg, "--quiet")
    assert result.exit_code == 0, result.output
    out = tmp_path / "tiny.nc"
    with xr.open_dataset(out) as ds:
        assert ds.sizes["time"] == 6  # 0, 0.5, 1, 1.5, 2 h and the end at 2.4 h
        assert ds.attrs["run_status"] == "finished"
    with xr.open_dataset(tmp_path / "tiny_grid.nc") as grid:
        assert grid.thickness.dims == ("time", "y", "x")
        assert grid.sizes["time"] == 6
    assert (tmp_path / "tiny.checkpoint.npz").exists()
    assert invoke("info", str(out)).exit_code == 0
    png = tmp_path / "f.png"
    assert invoke("plot", str(out), "--time", "1h", "--out", str(png)).exit_code == 0
    assert png.stat().st_size > 1000
    gif = tmp_path / "a.gif"
    assert invoke("animate", str(out), "--out", str(gif)).exit_code == 0
    assert gif.stat().st_size > 1000


FIELDS = ("x", "y", "u", "v", "diameter", "concentration", "thickness", "mass")


def test_resume_equals_uninterrupted_run(tmp_path) -> None:
    full = tiny(tmp_path, "full", days=0.1)
    assert invoke("run", full, "--quiet").exit_code == 0
    part = tiny(tmp_path, "part", days=0.1)
    # stop at the first checkpoint (1 h), then resume to the end
    assert invoke("run", part, "--quiet", "--days", str(1.0 / 24)).exit_code == 0
    result = invoke("resume", str(tmp_path / "part.checkpoint.npz"), "--days", "0.1", "--quiet")
    assert result.exit_code == 0, result.output
    with xr.open_dataset(tmp_path / "full.nc") as a, xr.open_dataset(tmp_path / "part.nc") as b:
        assert np.array_equal(a.time.values, b.time.values)
        for name in FIELDS:
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name
        assert a.attrs["number_of_steps"] == b.attrs["number_of_steps"]
    with (
        xr.open_dataset(tmp_path / "full_grid.nc") as a,
        xr.open_dataset(tmp_path / "part_grid.nc") as b,
    ):
        assert np.array_equal(a.thickness.values, b.thickness.values, equal_nan=True)


def test_resume_needs_a_later_stop(tmp_path) -> None:
    cfg = tiny(tmp_path, days=0.05)
    assert invoke("run", cfg, "--quiet").exit_code == 0
    r = invoke("resume", str(tmp_path / "tiny.checkpoint.npz"))
    assert r.exit_code == 2 and "--days" in r.output
    r = invoke("resume", str(tmp_path / "nothing.npz"))
    assert r.exit_code == 2 and "no such file" in r.output


def test_ctrl_c_keeps_output_and_resumes_exactly(tmp_path) -> None:
    long_run = tiny(tmp_path, "sig", days=6.0)
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    proc = subprocess.Popen(
        [sys.executable, "-m", "floedem.cli", "run", long_run, "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        env=env,
        cwd=tmp_path,
    )
    out = tmp_path / "sig.nc"
    checkpoint = tmp_path / "sig.checkpoint.npz"
    deadline = time.time() + 120
    while not checkpoint.exists() and time.time() < deadline:  # the run is under way
        time.sleep(0.2)
    time.sleep(1.0)
    assert proc.poll() is None, "the run ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    text = proc.communicate(timeout=120)[0].decode()
    assert proc.returncode == 130, text
    assert "interrupted" in text and "floedem resume" in text
    with xr.open_dataset(out) as ds:
        assert ds.sizes["time"] >= 3
        assert ds.attrs["run_status"].startswith("interrupted")
        stopped = float(elapsed_seconds(ds)[-1])
    assert stopped < 6.0 * 86400
    # resume, but only to 0.05 d past the interruption, to keep the test short
    end = (stopped + 0.05 * 86400) / 86400
    r = invoke("resume", str(checkpoint), "--quiet", "--days", repr(end))
    assert r.exit_code == 0, r.output
    ref = tiny(tmp_path, "ref", days=end)
    assert invoke("run", ref, "--quiet").exit_code == 0
    # the whole resumed file equals the uninterrupted run's: same records, same bits (the
    # off-schedule snapshot written at the interruption is dropped on resuming)
    raw = {"decode_times": False}  # seconds as stored, to compare them exactly
    with xr.open_dataset(tmp_path / "ref.nc", **raw) as a, xr.open_dataset(out, **raw) as b:
        assert float(a.time[-1]) == float(b.time[-1]) == end * 86400
        assert np.array_equal(a.time.values, b.time.values)
        for name in FIELDS:
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name
    with (
        xr.open_dataset(tmp_path / "ref_grid.nc") as a,
        xr.open_dataset(tmp_path / "sig_grid.nc") as b,
    ):
        assert np.array_equal(a.time.values, b.time.values)
        assert np.array_equal(a.thickness.values, b.thickness.values, equal_nan=True)


def test_none_unsets_an_optional_key(tmp_path) -> None:
    cfg = tiny(tmp_path, "nock", days=0.05)
    r = invoke("run", cfg, "--quiet", "--set", 'output.checkpoint_interval_hours="none"')
    assert r.exit_code == 0, r.output
    assert not (tmp_path / "nock.checkpoint.npz").exists()
    # "none" stays a value where it is one (the tilt mode)
    config = load_config(cfg, ['forcing.tilt="none"'])
    assert config.forcing.tilt == "none"


@pytest.mark.parametrize(
    "overrides, words",
    [
        (["forcing.tilt_gradient=[1e-6, 0.0]"], "only with tilt = 'gradient'"),
        (['forcing.tilt="geostrophic"'], "needs a Coriolis parameter"),
        (["forcing.latitude=40", "forcing.coriolis_parameter=1e-4"], "not both"),
        (["forcing.wind_speed=10"], "no air drag by default"),
        (["domain.jitter=300"], "below a quarter of the diameter"),
        (["contact.elastic_modulus=inf"], "finite number"),
    ],
)
def test_inconsistent_settings_are_refused(tmp_path, overrides, words) -> None:
    args = [a for o in overrides for a in ("--set", o)]
    r = invoke("run", tiny(tmp_path), *args)
    assert r.exit_code == 2 and words in r.output, r.output


def test_unreadable_inputs_are_clear_errors(tmp_path) -> None:
    binary = tmp_path / "x.toml"
    binary.write_bytes(b"\x89HDF\r\n\x1a\n\x00\x00")
    r = invoke("run", str(binary))
    assert r.exit_code == 2 and "not valid TOML" in r.output
    r = invoke("run", str(tmp_path))
    assert r.exit_code == 2 and "Traceback" not in r.output
    np_file = tmp_path / "a.npy"
    np.save(np_file, np.zeros(3))
    r = invoke("resume", str(np_file))
    assert r.exit_code == 2 and "not a floedem checkpoint" in r.output


def test_wall_time_limit_stops_and_resumes_exactly(tmp_path) -> None:
    """time.wall_hours: the run stops cleanly (exit 4) with its checkpoint; resumed with a
    larger limit it ends as the uninterrupted run does."""
    full = tiny(tmp_path, "whole", days=0.1)
    assert invoke("run", full, "--quiet").exit_code == 0
    part = tiny(tmp_path, "parts", days=0.1)
    r = invoke("run", part, "--quiet", "--set", "time.wall_hours=1e-9")
    assert r.exit_code == 4, r.output
    assert "wall-time limit" in r.output and "floedem resume" in r.output
    with xr.open_dataset(tmp_path / "parts.nc") as ds:
        assert ds.attrs["run_status"].startswith("stopped at the wall-time limit")
    ck = str(tmp_path / "parts.checkpoint.npz")
    r = invoke("resume", ck, "--quiet", "--wall-hours", "100")
    assert r.exit_code == 0, r.output
    with xr.open_dataset(tmp_path / "whole.nc") as a, xr.open_dataset(tmp_path / "parts.nc") as b:
        assert b.attrs["run_status"] == "finished"
        assert np.array_equal(a.time.values, b.time.values)
        for name in FIELDS:
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name

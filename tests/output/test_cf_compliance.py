"""Both output files of short runs pass the IOOS compliance checker's CF-1.10 suite.

Needs the test extra ``compliance-checker`` (skipped without it). No error is allowed; the one
warning the particle file may carry (its (time,) run variables read as time series inside a
trajectory file) is documented in docs/output.md.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from floedem import Model, ParticleState, UniformField, Walls
from floedem.cli import main
from floedem.output.gridded import GriddedWriter
from floedem.output.netcdf import NetCDFWriter
from floedem.output.schema import BOND_RUN_VARIABLES
from floedem.plotting import snapshot_figure
from floedem.setup.initial_ice import lattice_positions
from floedem.setup.projection import MapProjection
from floedem.simulation import Simulation, TimeInterval
from floedem.timeaxis import elapsed_seconds, time_label

checker = pytest.importorskip("compliance_checker.runner")

ALLOWED = {
    # the (time,) run variables of a trajectory file read as time series
    "is not a trajectory, it is detected as a timeseries": (
        "step",
        "time_step",
        "mass_left",
        "kinetic_energy",
        "particles_left",
        "particles_merged",
        "particles_removed",
        *BOND_RUN_VARIABLES,
    ),
    # with a map, lat/lon(time, particle) make the checker read a grid (docs/output.md)
    "is not a trajectory, it is detected as a mapped-grid": (
        "x",
        "y",
        "u",
        "v",
        "diameter",
        "concentration",
        "thickness",
        "mass",
    ),
}

JAM = """
[run]
scenario = "jam"
[time]
days = 0.004
[domain]
width = 3000.0
loose_length = 6000.0
[forcing]
current_speed = 0.3
[refreezing]
enabled = true
initial = true
floe_ids = true
[output]
path = "{out}"
interval_hours = 0.05
grid_spacing = 1000.0
"""


def cf_report(path: Path, tmp_path: Path) -> dict[str, list[str]]:
    """The checker's messages for ``path``: {"errors": [...], "warnings": [...], "info": [...]}."""
    checker.CheckSuite.load_all_available_checkers()
    out = tmp_path / f"{path.stem}.cf.json"
    checker.ComplianceChecker.run_checker(
        str(path), ["cf:1.10"], 0, "normal", output_filename=str(out), output_format="json"
    )
    result = json.loads(out.read_text())["cf:1.10"]
    levels = {"errors": "high_priorities", "warnings": "medium_priorities"}
    levels["info"] = "low_priorities"
    return {
        level: [f"{p['name']}: {m}" for p in result[key] for m in p["msgs"]]
        for level, key in levels.items()
    }


def assert_compliant(path: Path, tmp_path: Path) -> None:
    report = cf_report(path, tmp_path)
    assert report["errors"] == [], report
    for w in report["warnings"]:
        name = w.split(": ", 1)[1].split()[0]
        assert any(text in w and name in names for text, names in ALLOWED.items()), report


@pytest.fixture(scope="module")
def jam_files(tmp_path_factory) -> tuple[Path, Path]:
    """A tiny jam run through the command line, with bonds: particle and gridded file, no
    date."""
    tmp = tmp_path_factory.mktemp("cfjam")
    config = tmp / "jam.toml"
    config.write_text(JAM.format(out=tmp / "jam.nc"))
    result = CliRunner().invoke(main, ["run", str(config)])
    assert result.exit_code == 0, result.output
    return tmp / "jam.nc", tmp / "jam_grid.nc"


@pytest.fixture(scope="module")
def map_files(tmp_path_factory) -> tuple[Path, Path]:
    """A run on a map with a start date: lon/lat, crs, siu/siv, dated time."""
    tmp = tmp_path_factory.mktemp("cfmap")
    model = Model(
        ParticleState.from_floes(lattice_positions(0, 6e3, 0, 3e3, 1000.0), 1000.0, 0.8, 0.2),
        walls=Walls.box(-1e3, -1e3, 8e3, 5e3),
        wind=UniformField(10.0, 4.0),
        projection=MapProjection(lon_0=121.0, lat_0=39.5),
    )
    sim = Simulation(model, stop_time=1200.0)
    meta = {"scenario": "test-map", "start": "2021-01-15T06:00:00"}
    sim.add_writer(NetCDFWriter(tmp / "map.nc", meta, "[run]\n"), TimeInterval(600.0))
    sim.add_writer(GriddedWriter(tmp / "map_grid.nc", 1000.0), TimeInterval(600.0))
    sim.run()
    return tmp / "map.nc", tmp / "map_grid.nc"


def test_jam_files_pass_the_cf_checker(jam_files, tmp_path) -> None:
    for path in jam_files:
        assert_compliant(path, tmp_path)


def test_map_files_pass_the_cf_checker(map_files, tmp_path) -> None:
    for path in map_files:
        assert_compliant(path, tmp_path)


def test_nominal_time_axis(jam_files) -> None:
    for path in jam_files:
        with xr.open_dataset(path) as ds:
            assert np.issubdtype(ds.time.dtype, np.datetime64)
            assert ds.time.encoding["units"] == "seconds since 2000-01-01 00:00:00"
            assert ds.time.attrs["standard_name"] == "time" and ds.time.attrs["axis"] == "T"
            assert ds.attrs["time_origin_nominal"] == "yes"
            assert "nominal" in ds.time.attrs["comment"]
            t = elapsed_seconds(ds)
            assert t[0] == 0.0 and t[1] == pytest.approx(180.0, abs=1e-6)
            assert time_label(ds, 0.25 * 86400.0) == "t = 0.25 d"
            for key in ("history", "source", "config"):
                assert ds.attrs[key]
            assert "[run]" in ds.attrs["config"]
    with xr.open_dataset(jam_files[0]) as ds:
        assert ds.attrs["featureType"] == "trajectory"
        assert ds.particle.attrs["cf_role"] == "trajectory_id"
        assert ds.x.encoding["coordinates"] == "time y"  # xarray moves it to the encoding
        assert ds.u.encoding["coordinates"] == "time y x"
        assert "standard_name" not in ds.concentration.attrs
        assert "floe coverage" in ds.concentration.attrs["long_name"]


def test_dated_time_axis_and_map_fields(map_files) -> None:
    particles, gridded = map_files
    with xr.open_dataset(particles) as ds:
        assert ds.time.encoding["units"] == "seconds since 2021-01-15 06:00:00"
        assert str(ds.time.values[1])[:19] == "2021-01-15T06:10:00"
        np.testing.assert_array_equal(elapsed_seconds(ds), [0.0, 600.0, 1200.0])
        assert time_label(ds, 6 * 3600.0) == "2021-01-15 12:00 (t = 0.25 d)"
        for name in ("x", "y", "u", "v", "thickness", "mass"):
            assert ds[name].attrs["grid_mapping"] == "crs", name
            assert ds[name].encoding["coordinates"] == "time lat lon", name
        fig = snapshot_figure(ds, 600.0, "thickness")
        assert fig.axes[0].get_title().endswith("thickness, 2021-01-15 06:10 (t = 0.01 d)")
    with xr.open_dataset(gridded) as g:
        assert g.time.encoding["units"] == "seconds since 2021-01-15 06:00:00"
        assert g.attrs["start"] == "2021-01-15T06:00:00"
        assert "[run]" in g.attrs["config"]  # taken from the particle writer
        for name in ("siconc", "sithick", "sivol", "siu", "siv", "sidivvel", "sishevel"):
            assert g[name].attrs["grid_mapping"] == "crs", name
        assert g.sistressave.attrs["units"] == "N m-1"
        # a wind 10 m/s east (x is east at the projection centre) moves the ice east
        inside = np.isfinite(g.siu.values[-1])
        siu, siv = g.siu.values[-1][inside], g.siv.values[-1][inside]
        u, v = g.u.values[-1][inside], g.v.values[-1][inside]
        np.testing.assert_allclose(siu, u, rtol=1e-3)  # near the centre x is nearly east
        np.testing.assert_allclose(np.hypot(siu, siv), np.hypot(u, v), rtol=1e-5)  # a rotation

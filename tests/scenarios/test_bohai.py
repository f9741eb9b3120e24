"""The real-sea example: everything from files, a short span in CI."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from floedem.cli import main
from floedem.config import ConfigError, load_config
from floedem.scenarios.bohai import BohaiDomain, example_file
from floedem.setup.geography import Coastline
from floedem.setup.projection import MapProjection

SHORT_DAYS = 0.02


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bohai") / "bohai.nc"
    result = CliRunner().invoke(
        main,
        ["run", "bohai-example", "--days", str(SHORT_DAYS), "--out", str(out), "--quiet"],
    )
    assert result.exit_code == 0, result.output
    with xr.open_dataset(out) as ds:
        yield ds.load()


def test_example_runs_and_carries_map_coordinates(short_run):
    ds = short_run
    domain = BohaiDomain()
    projection = MapProjection(lon_0=domain.lon_0, lat_0=domain.lat_0)
    lon, lat = projection.to_lonlat(ds.x.values[-1], ds.y.values[-1])
    ok = np.isfinite(ds.x.values[-1])
    np.testing.assert_allclose(ds.lon.values[-1][ok], lon[ok], atol=1e-9)
    np.testing.assert_allclose(ds.lat.values[-1][ok], lat[ok], atol=1e-9)
    assert float(ds.time[-1]) == pytest.approx(SHORT_DAYS * 86400.0)
    assert ds.sizes["particle"] > 500


def test_example_keeps_ice_at_sea_and_mass(short_run):
    ds = short_run
    domain = BohaiDomain()
    projection = MapProjection(lon_0=domain.lon_0, lat_0=domain.lat_0)
    coast = Coastline.from_file(example_file("coast.geojson"), projection)
    for k in range(ds.sizes["time"]):
        x, y = ds.x.values[k], ds.y.values[k]
        ok = np.isfinite(x)
        assert not coast.on_land(x[ok], y[ok]).any()
    mass = ds.mass.values
    total0 = np.nansum(mass[0])
    # mass in the model plus mass that left, per record (particles that left are NaN)
    for k in range(ds.sizes["time"]):
        inside = np.nansum(mass[k])
        left = float(ds.mass_left.values[k])
        assert inside + left == pytest.approx(total0, rel=1e-12)


def test_example_ice_moves_with_the_forcing(short_run):
    """Ice starts at rest; within 0.02 d the pack drifts (wind ~10 m/s, tide ~0.45 m/s)."""
    ds = short_run
    speed = np.hypot(ds.u.values[-1], ds.v.values[-1])
    assert np.nanmedian(speed) > 0.05


def test_bad_forcing_file_is_named(tmp_path):
    data = {
        "run": {"scenario": "bohai-example"},
        "forcing": {"wind_file": {"files": str(tmp_path / "missing_*.nc")}},
    }
    with pytest.raises(ConfigError, match="missing_"):
        load_config(data).build()


def test_no_current_means_ocean_at_rest():
    config = load_config(
        {"run": {"scenario": "bohai-example"}, "forcing": {"current_file": "none"}}
    )
    assert config.forcing.current_file is None
    case = config.build()
    assert case.model.current.describe()["type"] == "uniform"
    assert case.model.tilt.mode == "none"


def test_ice_from_a_lonlat_polygon_with_uniform_values():
    corners = [(121.2, 40.2), (121.8, 40.2), (121.8, 40.6), (121.2, 40.6)]
    config = load_config(
        {
            "run": {"scenario": "bohai-example"},
            "domain": {
                "ice_file": "none",
                "ice_polygon": corners,
                "ice_concentration": 0.7,
                "ice_thickness": 0.3,
            },
        }
    )
    model = config.build().model
    state = model.state
    lon, lat = model.projection.to_lonlat(*state.position.T)
    assert (lon > 121.2).all() and (lon < 121.8).all()
    assert (lat > 40.2).all() and (lat < 40.6).all()
    np.testing.assert_allclose(state.concentration, 0.7)
    np.testing.assert_allclose(state.thickness, 0.3)
    # the box is about 51 km x 44 km; a square lattice of 3 km disks, minus the rim
    width = 0.6 * 111.2e3 * np.cos(np.radians(40.4))
    height = 0.4 * 111.2e3
    expected = (width // 3000.0) * (height // 3000.0)
    assert abs(state.size - expected) <= 0.15 * expected


def test_two_ice_sources_are_refused():
    data = {
        "run": {"scenario": "bohai-example"},
        "domain": {"ice_polygon": [(121.2, 40.2), (121.8, 40.2), (121.8, 40.6)]},
    }
    with pytest.raises(ConfigError, match="either as ice_file or as ice_polygon"):
        load_config(data)


def test_resumed_example_equals_the_uninterrupted_run(tmp_path):
    """Stopped at a checkpoint and resumed, the gridded-forcing run gives the same bits."""
    fields = ("x", "y", "u", "v", "diameter", "concentration", "thickness")
    common = [
        "--quiet",
        "--output-interval",
        "0.12",
        "--set",
        "output.checkpoint_interval_hours=0.24",
    ]

    def run(name: str, days: float):
        out = tmp_path / f"{name}.nc"
        args = ["run", "bohai-example", "--days", str(days), "--out", str(out), *common]
        result = CliRunner().invoke(main, args)
        assert result.exit_code == 0, result.output
        return out

    full = run("full", 2 * SHORT_DAYS)
    part = run("part", SHORT_DAYS)
    checkpoint = part.with_name("part.checkpoint.npz")
    assert checkpoint.exists()
    result = CliRunner().invoke(
        main, ["resume", str(checkpoint), "--days", str(2 * SHORT_DAYS), "--quiet"]
    )
    assert result.exit_code == 0, result.output
    with xr.open_dataset(full) as a, xr.open_dataset(part) as b:
        assert a.sizes["time"] > 2
        assert np.array_equal(a.time.values, b.time.values)
        for name in fields:
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name

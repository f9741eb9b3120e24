"""The real-sea example: everything from files, a short span in CI."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import shapely
import xarray as xr
from click.testing import CliRunner
from shapely.geometry import Polygon

from floedem.cli import main
from floedem.config import ConfigError, load_config
from floedem.scenarios.bohai import BohaiDomain, example_file
from floedem.setup.geography import Coastline
from floedem.setup.projection import MapProjection
from floedem.timeaxis import elapsed_seconds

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
    assert float(elapsed_seconds(ds)[-1]) == pytest.approx(SHORT_DAYS * 86400.0)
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


def test_units_declared_in_the_config_for_files_without(tmp_path):
    """The example's ice thickness rewritten in cm and its wind in km/h, both without units
    attributes: refused until declared, then the same ice and wind as the shipped files."""
    with xr.open_dataset(example_file("ice.nc")) as ds:
        ice = ds.load()
    ice["sithick"] = 100.0 * ice.sithick
    ice.sithick.attrs = {"standard_name": "sea_ice_thickness"}
    ice.to_netcdf(tmp_path / "ice_cm.nc")
    with xr.open_dataset(example_file("era5_wind.nc")) as ds:
        wind = ds.load()
    for name in ("u10", "v10"):
        wind[name] = 3.6 * wind[name]
        wind[name].attrs = {}
    wind.to_netcdf(tmp_path / "wind_kmh.nc")
    data = {
        "run": {"scenario": "bohai-example"},
        "domain": {"ice_file": str(tmp_path / "ice_cm.nc")},
        "forcing": {"wind_file": {"files": str(tmp_path / "wind_kmh.nc")}},
    }
    with pytest.raises(ConfigError, match=r"variable 'sithick': no 'units'.*domain\.ice_units"):
        load_config(data).build()
    data["domain"]["ice_units"] = {"thickness": "cm"}
    with pytest.raises(ConfigError, match=r"variable 'u10': no 'units'.*units = \{u = "):
        load_config(data).build()
    data["forcing"]["wind_file"]["units"] = {"u": "km h-1", "v": "km h-1"}
    model = load_config(data).build().model
    shipped = load_config({"run": {"scenario": "bohai-example"}}).build().model
    np.testing.assert_array_equal(model.state.position, shipped.state.position)
    np.testing.assert_allclose(model.state.thickness, shipped.state.thickness, rtol=1e-6)
    x, y = model.state.position.T
    np.testing.assert_allclose(
        model.wind.sample(x, y, 3600.0), shipped.wind.sample(x, y, 3600.0), rtol=1e-6
    )


def test_an_invalid_coastline_is_refused_unless_repair_is_asked_for(tmp_path):
    """A self-intersecting island in the ice of the example: refused, or repaired with
    shapely.make_valid (domain.repair_coastline), and then no ice on either of its halves."""
    coast = json.loads(Path(example_file("coast.geojson")).read_text())
    bowtie = [[121.3, 40.5], [121.6, 40.7], [121.6, 40.5], [121.3, 40.7], [121.3, 40.5]]
    coast["features"].append(
        {
            "type": "Feature",
            "properties": {"name": "bow"},
            "geometry": {"type": "Polygon", "coordinates": [bowtie]},
        }
    )
    path = tmp_path / "coast.geojson"
    path.write_text(json.dumps(coast))
    data = {"run": {"scenario": "bohai-example"}, "domain": {"coastline": str(path)}}
    with pytest.raises(
        ConfigError, match=r"coast\.geojson', feature 3 \('bow'\): invalid land polygon"
    ):
        load_config(data).build()
    data["domain"]["repair_coastline"] = True
    model = load_config(data).build().model
    lon, lat = model.projection.to_lonlat(*model.state.position.T)
    repaired = shapely.make_valid(Polygon(bowtie))
    assert repaired.area == pytest.approx(2 * 0.5 * 0.15 * 0.2)  # the two triangles
    assert not shapely.contains_xy(repaired, lon, lat).any()
    near = (np.abs(lon - 121.45) < 0.3) & (np.abs(lat - 40.6) < 0.25)
    assert near.sum() > 20  # ice all around the island


def _shipped_ice() -> xr.Dataset:
    with xr.open_dataset(example_file("ice.nc")) as ds:
        return ds.load()


def test_a_cice_history_file_gives_floes_of_hi_over_aice(tmp_path):
    """CICE's hi is ice volume per cell area: hi = 0.5 m x aice is ice 0.5 m thick (read as a
    thickness, as before, the floes would be 0.5 aice thick). aice is a fraction of the sea:
    where it exceeds the pi/4 that a square lattice's disks cover, N is 1 and the floes are
    thicker, so that the particles hold hi per unit sea area."""
    ice = _shipped_ice()
    cice = xr.Dataset(
        {
            "aice": (ice.siconc.dims, ice.siconc.values, {"units": "1"}),
            "hi": (ice.siconc.dims, 0.5 * ice.siconc.values, {"units": "m"}),
        },
        coords=ice.coords,
    )
    cice.to_netcdf(tmp_path / "iceh.nc")
    data = {"run": {"scenario": "bohai-example"}, "domain": {"ice_file": str(tmp_path / "iceh.nc")}}
    case = load_config(data).build()
    state = case.model.state
    free = state.concentration < 1.0
    assert 0 < free.sum() < state.size
    np.testing.assert_allclose(state.thickness[free], 0.5, rtol=1e-6)
    per_sea_area = state.concentration * state.thickness * np.pi / 4
    aice = np.where(free, state.concentration * np.pi / 4, 2 * state.thickness * np.pi / 4)
    np.testing.assert_allclose(per_sea_area, 0.5 * aice, rtol=1e-6)
    assert state.concentration.min() < 0.9  # so that h x N differs from h
    assert (
        "hi in" in case.metadata["ice_thickness"]
        and "volume per area" in case.metadata["ice_thickness"]
    )


def test_a_concentration_chart_with_a_thickness_and_the_record_nearest_the_start(tmp_path):
    ice = _shipped_ice()
    times = np.array(["2026-01-09T00", "2026-01-10T06", "2026-01-11T00"], dtype="datetime64[ns]")
    factors = np.array([0.5, 0.9, 0.7])
    chart = xr.Dataset(
        {
            "ice_conc": (
                ("time", *ice.siconc.dims),
                100.0 * factors[:, None, None] * ice.siconc.values[None],
                {"units": "%"},
            )
        },
        coords={"time": times, **ice.coords},
    )
    chart.to_netcdf(tmp_path / "osisaf.nc")
    data = {
        "run": {"scenario": "bohai-example"},
        "domain": {"ice_file": str(tmp_path / "osisaf.nc"), "ice_concentration_of": "disk"},
    }
    with pytest.raises(ConfigError, match="no thickness variable"):
        load_config(data).build()
    data["domain"]["thickness"] = 0.25
    data["domain"]["concentration_threshold"] = 0.0
    case = load_config(data).build()
    per_disk = {"concentration_threshold": 0.0, "ice_concentration_of": "disk"}
    shipped = load_config({"run": {"scenario": "bohai-example"}, "domain": per_disk}).build()
    np.testing.assert_allclose(case.model.state.thickness, 0.25)
    np.testing.assert_array_equal(case.model.state.position, shipped.model.state.position)
    np.testing.assert_allclose(
        case.model.state.concentration, 0.9 * shipped.model.state.concentration, rtol=1e-6
    )
    assert case.metadata["ice_record"] == "2026-01-10T06:00:00, record 2 of 3"
    data["domain"]["ice_time"] = "2026-01-10T20:00"
    assert load_config(data).build().metadata["ice_record"].startswith("2026-01-11T00:00:00")


def test_a_polar_stereographic_wind_file_in_the_toml(tmp_path):
    """A CMEMS-Arctic-like wind over the example's sea on a polar-stereographic grid (x/y in km,
    a CF grid_mapping, 2-D lat/lon): the TOML names the file and nothing else; the wind at the
    ice is the analytic eastward/northward one turned into the plane, and the run goes."""
    import pyproj

    cf = {
        "grid_mapping_name": "polar_stereographic",
        "straight_vertical_longitude_from_pole": -45.0,
        "latitude_of_projection_origin": 90.0,
        "standard_parallel": 70.0,
        "semi_major_axis": 6378137.0,
        "inverse_flattening": 298.257223563,
    }
    crs = pyproj.CRS.from_cf(cf)
    gx, gy = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True).transform(
        [117.5, 124.0, 117.5, 124.0], [37.0, 37.0, 42.5, 42.5]
    )
    xk = np.arange(np.floor(min(gx) / 1e4), np.ceil(max(gx) / 1e4) + 1) * 10.0  # km
    yk = np.arange(np.floor(min(gy) / 1e4), np.ceil(max(gy) / 1e4) + 1)[::-1] * 10.0
    lon, lat = pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True).transform(
        *np.meshgrid(1e3 * xk, 1e3 * yk)
    )

    def east(lon, lat):
        return 6.0 + 0.3 * (lon - 120.5)

    def north(lon, lat):
        return -2.0 + 0.4 * (lat - 40.0)

    times = np.datetime64("2026-01-10T00:00", "ns") + np.arange(17) * np.timedelta64(6, "h")
    shape = (len(times), 1, 1)
    xr.Dataset(
        {
            "u10": (("time", "y", "x"), np.tile(east(lon, lat), shape), {
                "units": "m s-1", "standard_name": "eastward_wind", "grid_mapping": "crs"}),
            "v10": (("time", "y", "x"), np.tile(north(lon, lat), shape), {
                "units": "m s-1", "standard_name": "northward_wind", "grid_mapping": "crs"}),
            "crs": ((), 0, cf),
        },
        coords={
            "time": times,
            "x": ("x", xk, {"units": "km", "standard_name": "projection_x_coordinate"}),
            "y": ("y", yk, {"units": "km", "standard_name": "projection_y_coordinate"}),
            "lat": (("y", "x"), lat, {"units": "degrees_north"}),
            "lon": (("y", "x"), lon, {"units": "degrees_east"}),
        },
    ).to_netcdf(tmp_path / "arctic_wind.nc")  # fmt: skip
    toml = tmp_path / "stereo.toml"
    toml.write_text(
        f'[run]\nscenario = "bohai-example"\n\n[forcing.wind_file]\n'
        f'files = "{tmp_path / "arctic_wind.nc"}"\n'
    )
    model = load_config(toml).build().model
    assert model.wind.grid == "projected" and model.wind.frame == "east_north"
    x, y = model.state.position.T
    plon, plat = model.projection.to_lonlat(x, y)
    p = model.projection
    tmerc = f"+proj=tmerc +lat_0={p.lat_0} +lon_0={p.lon_0} +k=1 +ellps=WGS84 +units=m"
    g = np.radians(pyproj.Proj(tmerc).get_factors(plon, plat).meridian_convergence)
    e, n = east(plon, plat), north(plon, plat)
    expected = np.column_stack([e * np.cos(g) - n * np.sin(g), e * np.sin(g) + n * np.cos(g)])
    # 10 km cells ~5600 km from the pole: bilinear interpolation of lon/lat errs by ~1e-5 m/s
    np.testing.assert_allclose(model.wind.sample(x, y, 3600.0), expected, rtol=0, atol=1e-4)
    out = tmp_path / "stereo.nc"
    result = CliRunner().invoke(
        main, ["run", str(toml), "--days", str(SHORT_DAYS), "--out", str(out), "--quiet"]
    )
    assert result.exit_code == 0, result.output
    with xr.open_dataset(out) as ds:
        wind = json.loads(ds.attrs["model"])["wind"]
    assert (wind["grid"], wind["grid_mapping"]) == ("projected", "crs (polar_stereographic)")

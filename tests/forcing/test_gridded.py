"""Forcing files: name detection, errors naming the file/variable, settings, thread count."""

from __future__ import annotations

import numba
import numpy as np
import pytest
import xarray as xr
from pydantic import ValidationError

from floedem import Model, ParticleState, Walls
from floedem.errors import InputError
from floedem.forcing.gridded import GriddedField, SeaSurfaceHeightTilt
from floedem.forcing.settings import CurrentFileSettings, ForcingStart, WindFileSettings
from floedem.setup.initial_ice import lattice_positions
from floedem.setup.projection import MapProjection
from floedem.simulation import Simulation
from floedem.units import HOUR

from ..conftest import parameters
from .conftest import si_units

TIMES = np.datetime64("2021-01-15T00:00", "ns") + np.arange(3) * np.timedelta64(1, "h")
PROJECTION = MapProjection(lon_0=120.0, lat_0=39.0)
LON = np.arange(118.0, 122.01, 0.5)
LAT = np.arange(37.0, 41.01, 0.5)


def lonlat_dataset(
    values: dict,
    time_name="time",
    lat=LAT,
    lon=LON,
    lon_name="longitude",
    lat_name="latitude",
    coordinate_attrs=True,
    extra=None,
) -> xr.Dataset:
    """Variables over (time, [extra], lat, lon); ``values[name] = (function(LON, LAT), attrs)``.

    A variable gets the units of :func:`si_units` unless its attrs give units (None: none)."""
    LONS, LATS = np.meshgrid(lon, lat)
    data = {}
    for name, (f, given) in values.items():
        attrs = {"units": si_units(name), **given}
        if attrs["units"] is None:
            del attrs["units"]
        field = np.broadcast_to(f(LONS, LATS), (len(TIMES), len(lat), len(lon)))
        dims = (time_name, lat_name, lon_name)
        if extra is not None:
            dim, levels = extra
            field = np.stack([field + k for k in range(len(levels))], axis=1)
            dims = (time_name, dim, lat_name, lon_name)
        data[name] = (dims, np.array(field), attrs)
    coords = {
        time_name: (time_name, TIMES, {"standard_name": "time"}),
        lat_name: (lat_name, lat, {"units": "degrees_north"} if coordinate_attrs else {}),
        lon_name: (lon_name, lon, {"units": "degrees_east"} if coordinate_attrs else {}),
    }
    if extra is not None:
        dim, levels = extra
        coords[dim] = (dim, levels, {"positive": "down", "units": "m"})
    return xr.Dataset(data, coords=coords)


def at(field: GriddedField, lon: float, lat: float, t: float = 0.0) -> np.ndarray:
    x, y = PROJECTION.to_plane(np.array([lon]), np.array([lat]))
    return field.sample(x, y, t)[0]


def east(value):
    return lambda LON, LAT: np.full_like(LON, value)


# -------------------------------------------------------------------- names --
def test_era5_names_valid_time_and_descending_latitude(tmp_path) -> None:
    path = tmp_path / "era5.nc"
    ds = lonlat_dataset(
        {"u10": (lambda LON, LAT: LAT - 39.0, {}), "v10": (east(0.0), {})},
        time_name="valid_time",
        lat=LAT[::-1],
    )
    ds.to_netcdf(path)
    field = GriddedField.from_files(path, "wind", projection=PROJECTION)
    assert field.variables == ("u10", "v10")
    assert field.coordinates["time"] == "valid_time" and field.flip_y
    # on the central meridian east is the plane's x: u = lat - 39 there
    for lat in (37.25, 39.0, 40.6):
        np.testing.assert_allclose(at(field, 120.0, lat), [lat - 39.0, 0.0], atol=1e-5)


def test_cmems_names_take_the_surface_level(tmp_path) -> None:
    path = tmp_path / "cmems.nc"
    ds = lonlat_dataset(
        {
            "uo": (east(0.2), {"standard_name": "eastward_sea_water_velocity"}),
            "vo": (east(-0.1), {"standard_name": "northward_sea_water_velocity"}),
            "zos": (east(0.0), {"standard_name": "sea_surface_height_above_geoid"}),
        },
        extra=("depth", np.array([10.0, 0.494, 5.0])),  # level k holds value + k
    )
    ds.to_netcdf(path)
    field = GriddedField.from_files(path, "current", projection=PROJECTION)
    assert field.variables == ("uo", "vo")
    np.testing.assert_allclose(at(field, 120.0, 39.0), [0.2 + 1, -0.1 + 1], atol=1e-5)
    tilt = SeaSurfaceHeightTilt.from_files(path, projection=PROJECTION)
    assert tilt.field.variables == ("zos",)


def test_standard_names_only(tmp_path) -> None:
    path = tmp_path / "odd.nc"
    ds = lonlat_dataset(
        {
            "a": (east(3.0), {"standard_name": "eastward_wind"}),
            "b": (east(4.0), {"standard_name": "northward_wind"}),
            "c": (east(1.0), {"standard_name": "sea_surface_height_above_sea_level", "units": "m"}),
        },
        time_name="tt",
        lon_name="xc",
        lat_name="yc",
    )
    ds.to_netcdf(path)
    field = GriddedField.from_files(path, "wind", projection=PROJECTION)
    assert field.variables == ("a", "b") and field.lonlat
    assert field.coordinates == {"time": "tt", "x": "xc", "y": "yc", "grid": "lonlat", "depth": ""}
    np.testing.assert_allclose(at(field, 120.0, 39.0), [3.0, 4.0], atol=1e-5)
    assert SeaSurfaceHeightTilt.from_files(path, projection=PROJECTION).field.variables == ("c",)


def test_user_given_names(tmp_path) -> None:
    path = tmp_path / "user.nc"
    ds = lonlat_dataset(
        {"wu": (east(1.5), {}), "wv": (east(-2.5), {}), "u10": (east(99.0), {})},
        lon_name="X",
        lat_name="Y",
        coordinate_attrs=False,
    )
    ds.to_netcdf(path)
    names = {"u": "wu", "v": "wv", "x": "X", "y": "Y"}
    with pytest.raises(InputError, match="horizontal coordinates"):
        GriddedField.from_files(path, "wind", projection=PROJECTION, names={"u": "wu", "v": "wv"})
    # X/Y carry no units: given explicitly they are projected, in units the user must declare
    with pytest.raises(
        InputError, match=r"projected coordinate 'X': no 'units'.*units=\{'x': 'm'\}"
    ):
        GriddedField.from_files(path, "wind", names=names)
    field = GriddedField.from_files(path, "wind", names=names, units={"x": "m", "y": "km"})
    assert field.variables == ("wu", "wv") and not field.lonlat
    np.testing.assert_allclose(field.x_axis, LON)
    np.testing.assert_allclose(field.y_axis, 1000.0 * LAT)


def test_projected_grid_by_standard_name(tmp_path) -> None:
    x = np.linspace(0.0, 10e3, 6)
    y = np.linspace(0.0, 8e3, 5)
    ds = xr.Dataset(
        {
            "uo": (("time", "yy", "xx"), np.ones((3, 5, 6)), {"units": "m s-1"}),
            "vo": (("time", "yy", "xx"), np.zeros((3, 5, 6)), {"units": "m s-1"}),
        },
        coords={
            "time": TIMES,
            "xx": ("xx", x, {"standard_name": "projection_x_coordinate", "units": "m"}),
            "yy": ("yy", y, {"standard_name": "projection_y_coordinate", "units": "m"}),
        },
    )
    ds.to_netcdf(tmp_path / "p.nc")
    field = GriddedField.from_files(tmp_path / "p.nc", "current")
    assert not field.lonlat and field.coordinates["x"] == "xx"
    np.testing.assert_allclose(field.sample(np.array([5e3]), np.array([4e3]), HOUR), [[1.0, 0.0]])


# ------------------------------------------------------------------- errors --
def write_era5(path, **kwargs) -> None:
    lonlat_dataset({"u10": (east(5.0), {}), "v10": (east(0.0), {})}, **kwargs).to_netcdf(path)


def one_particle_at(lon: float, lat: float) -> ParticleState:
    x, y = PROJECTION.to_plane(np.array([lon]), np.array([lat]))
    return ParticleState.from_floes(np.column_stack([x, y]), 1000.0, 0.8, 0.2)


def test_missing_and_unreadable_files(tmp_path) -> None:
    with pytest.raises(InputError, match=r"wind files: '.*nothere.nc' not found"):
        GriddedField.from_files(tmp_path / "nothere.nc", "wind", projection=PROJECTION)
    with pytest.raises(InputError, match="no file matches"):
        GriddedField.from_files(str(tmp_path / "*.nc"), "wind", projection=PROJECTION)
    bad = tmp_path / "bad.nc"
    bad.write_bytes(b"this is not netcdf")
    with pytest.raises(InputError, match=r"cannot read '.*bad.nc' as NetCDF"):
        GriddedField.from_files(bad, "wind", projection=PROJECTION)


def test_variable_not_found_lists_the_files_variables(tmp_path) -> None:
    path = tmp_path / "t2m.nc"
    lonlat_dataset({"t2m": (east(270.0), {}), "msl": (east(1e5), {})}).to_netcdf(path)
    with pytest.raises(InputError, match=r"no wind u variable.*variables are: t2m, msl"):
        GriddedField.from_files(path, "wind", projection=PROJECTION)
    with pytest.raises(InputError, match=r"no variable 'uu'.*variables are: t2m, msl"):
        GriddedField.from_files(path, "wind", projection=PROJECTION, names={"u": "uu"})
    with pytest.raises(InputError, match="unknown names key"):
        GriddedField.from_files(path, "wind", projection=PROJECTION, names={"speed": "x"})


def test_lonlat_grid_needs_a_projection(tmp_path) -> None:
    write_era5(tmp_path / "w.nc")
    with pytest.raises(InputError, match="needs the model's map projection"):
        GriddedField.from_files(tmp_path / "w.nc", "wind")


def test_run_outside_the_forcing_times(tmp_path) -> None:
    write_era5(tmp_path / "w.nc")
    wind = GriddedField.from_files(tmp_path / "w.nc", "wind", projection=PROJECTION)
    model = Model(one_particle_at(120.0, 39.0), parameters(), wind=wind, projection=PROJECTION)
    sim = Simulation(model, stop_time=3 * HOUR)
    with pytest.raises(InputError, match=r"reaches 2021-01-15T03:00:00.*records 2021-01-15T00:00"):
        sim.run(handle_interrupt=False)
    with pytest.raises(InputError, match="outside the forcing records"):
        model.step(1, 10.0, -HOUR)
    late = GriddedField.from_files(
        tmp_path / "w.nc", "wind", projection=PROJECTION, origin="2021-01-14T23:00"
    )
    model = Model(one_particle_at(120.0, 39.0), parameters(), wind=late, projection=PROJECTION)
    with pytest.raises(InputError, match=r"reaches 2021-01-14T23:00:00"):
        model.step(1, 10.0, 0.0)


def test_particles_outside_the_grid_at_the_start(tmp_path) -> None:
    write_era5(tmp_path / "w.nc")
    wind = GriddedField.from_files(tmp_path / "w.nc", "wind", projection=PROJECTION)
    with pytest.raises(InputError, match=r"wind: 1 particles at the start lie outside.*lat 42"):
        Model(one_particle_at(120.0, 42.0), parameters(), wind=wind, projection=PROJECTION)


def test_particle_leaving_the_grid_mid_run(tmp_path) -> None:
    write_era5(tmp_path / "w.nc")
    wind = GriddedField.from_files(tmp_path / "w.nc", "wind", projection=PROJECTION)
    state = one_particle_at(120.0, 40.95)
    state.velocity[:] = (0.0, 2.0)  # north, out of the grid (edge at 41 N) within an hour
    model = Model(state, parameters(), wind=wind, projection=PROJECTION)
    sim = Simulation(model, stop_time=2 * HOUR)
    with pytest.raises(InputError, match=r"wind \(u10, v10\): a particle at .* is outside the"):
        sim.run(handle_interrupt=False)
    assert sim.clock.time <= HOUR


def test_nan_forcing_under_the_ice_names_field_time_and_place(tmp_path) -> None:
    path = tmp_path / "cmems.nc"
    ds = lonlat_dataset({"uo": (east(0.1), {}), "vo": (east(0.0), {})})
    ds["uo"][2, :, LON > 119.9] = np.nan  # land appears at the third record (02:00), east of 119.9
    ds.to_netcdf(path)
    current = GriddedField.from_files(path, "current", projection=PROJECTION)
    model = Model(
        one_particle_at(120.2, 39.0), parameters(), current=current, projection=PROJECTION
    )
    sim = Simulation(model, stop_time=2 * HOUR)
    with pytest.raises(
        InputError,
        match=r"current \(uo, vo\): NaN forcing under the ice at .*lon 120\.2.* at 2021-01-15T01:",
    ):
        sim.run(handle_interrupt=False)


def test_inconsistent_model_and_fields(tmp_path) -> None:
    write_era5(tmp_path / "w.nc")
    wind = GriddedField.from_files(tmp_path / "w.nc", "wind", projection=PROJECTION)
    other = MapProjection(lon_0=121.0, lat_0=39.0)
    with pytest.raises(InputError, match="pass the same projection"):
        Model(one_particle_at(120.0, 39.0), parameters(), wind=wind, projection=other)
    current = GriddedField.from_files(
        tmp_path / "w.nc", "wind", projection=PROJECTION, origin="2021-01-15T00:30"
    )
    with pytest.raises(InputError, match="start at different times"):
        Model(
            one_particle_at(120.0, 39.0),
            parameters(),
            wind=wind,
            current=current,
            projection=PROJECTION,
        )
    with pytest.raises(InputError, match="'latitude' needs projection"):
        Model(one_particle_at(120.0, 39.0), coriolis="latitude")


# ----------------------------------------------------------------- settings --
def test_settings_build_fields_and_name_bad_keys(tmp_path) -> None:
    path = tmp_path / "c.nc"
    lonlat_dataset(
        {"cu": (east(0.3), {}), "cv": (east(0.0), {}), "eta": (east(0.0), {"units": "m"})}
    ).to_netcdf(path)
    settings = CurrentFileSettings(files=str(path), u="cu", v="cv", ssh="eta")
    current = settings.field(PROJECTION)
    tilt = settings.surface_tilt(PROJECTION)
    assert current.variables == ("cu", "cv") and tilt.field.variables == ("eta",)
    assert CurrentFileSettings(files=str(path), tilt="geostrophic").surface_tilt().mode == (
        "geostrophic"
    )
    with pytest.raises(ValidationError, match="scale"):
        WindFileSettings(files="a.nc", scale=0.0)
    with pytest.raises(ValidationError, match="files"):
        WindFileSettings(files=[])
    with pytest.raises(ValidationError, match="speed"):
        WindFileSettings(files="a.nc", speed=3)
    with pytest.raises(ValidationError, match="used only with tilt = 'ssh'"):
        CurrentFileSettings(files="a.nc", tilt="none", ssh="zos")
    with pytest.raises(ValidationError, match="not a date"):
        ForcingStart(start="yesterday")


# ------------------------------------------------------------------ threads --
@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_gridded_forcing_bitwise_identical_on_one_and_two_threads(tmp_path) -> None:
    path = tmp_path / "all.nc"
    lonlat_dataset(
        {
            "u10": (lambda LON, LAT: 8.0 + (LON - 120.0), {}),
            "v10": (lambda LON, LAT: 2.0 - (LAT - 39.0), {}),
            "uo": (lambda LON, LAT: 0.1 * np.sin(LON), {}),
            "vo": (lambda LON, LAT: 0.1 * np.cos(LAT), {}),
            "zos": (lambda LON, LAT: 0.01 * (LON - 120.0) ** 2, {}),
        }
    ).to_netcdf(path)
    x0, y0 = PROJECTION.to_plane(120.0, 39.0)
    pos = lattice_positions(x0 - 10e3, x0 + 10e3, y0 - 5e3, y0 + 5e3, 1000.0, "hexagonal", 20.0, 3)
    results = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        state = ParticleState.from_floes(pos, 1000.0, 0.8, 0.2)
        model = Model(
            state,
            parameters(air_drag=0.0012, water_drag=0.0045),
            walls=Walls.box(x0 - 10.01e3, y0 - 5.01e3, x0 + 15e3, y0 + 5.01e3),
            wind=GriddedField.from_files(path, "wind", projection=PROJECTION),
            current=GriddedField.from_files(path, "current", projection=PROJECTION),
            tilt=SeaSurfaceHeightTilt.from_files(path, projection=PROJECTION),
            coriolis="latitude",
            projection=PROJECTION,
        )
        model.single_thread_below = 0  # a small model: on the threads asked for, not on one
        Simulation(model, stop_time=0.5 * HOUR, batch_steps=200).run(handle_interrupt=False)
        results.append(state)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    one, two = results
    assert np.abs(one.velocity).max() > 0.01
    for name in ("position", "velocity", "angular_velocity", "diameter", "thickness"):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name

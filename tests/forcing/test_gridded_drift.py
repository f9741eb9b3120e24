"""Forcing from NetCDF files: interpolation in space and time, tilt, Coriolis, through the step."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from floedem import Model, ParticleState
from floedem.forcing.fields import EARTH_ROTATION_RATE, SurfaceTilt
from floedem.forcing.gridded import GriddedField, SeaSurfaceHeightTilt
from floedem.setup.projection import MapProjection
from floedem.simulation import Simulation
from floedem.units import HOUR

from ..conftest import parameters
from .conftest import START, hours, linear_u, linear_v, si_units, write_plane

PROJECTION = MapProjection(lon_0=120.0, lat_0=39.0)
C_W = 0.0045
C_A = 0.0012


def write_lonlat(path, lon, lat, times, time_name="time", **variables) -> None:
    """A lon/lat file (ERA5 layout); each variable is a function f(LON, LAT, t_seconds)."""
    t = (times - START) / np.timedelta64(1, "s")
    T, LAT, LON = np.meshgrid(t, lat, lon, indexing="ij")
    data = {
        name: ((time_name, "latitude", "longitude"), f(LON, LAT, T), {"units": si_units(name)})
        for name, f in variables.items()
    }
    ds = xr.Dataset(
        data,
        coords={
            time_name: times,
            "latitude": ("latitude", lat, {"units": "degrees_north"}),
            "longitude": ("longitude", lon, {"units": "degrees_east"}),
        },
    )
    ds.to_netcdf(path)


def separated_particles(positions) -> ParticleState:
    return ParticleState.from_floes(np.asarray(positions, float), 1000.0, 0.8, 0.2)


# --------------------------------------------------------------------- projected grid --
def test_projected_grid_reproduces_a_field_linear_in_x_y_t(plane_current, rng) -> None:
    field = GriddedField.from_files(plane_current, "current")
    assert field.variables == ("uo", "vo") and not field.lonlat
    x = rng.uniform(-50e3, 50e3, 300)
    y = rng.uniform(-40e3, 40e3, 300)
    for t in (0.0, 1234.5, HOUR, 2.7 * HOUR, 3 * HOUR):
        got = field.sample(x, y, t)
        np.testing.assert_allclose(got[:, 0], linear_u(x, y, t), rtol=0, atol=1e-13)
        np.testing.assert_allclose(got[:, 1], linear_v(x, y, t), rtol=0, atol=1e-13)


def test_gridded_current_acts_in_the_step_as_the_analytic_field(plane_current, rng) -> None:
    """From rest, water drag only, f = 0: one implicit step gives v' = dt k s V / (m + dt k s)
    with V the current, s = |V| and k = rho_w C_w A (the scheme of integrate.momentum_update)."""
    field = GriddedField.from_files(plane_current, "current")
    positions = np.column_stack([np.linspace(-45e3, 45e3, 10), rng.uniform(-35e3, 35e3, 10)])
    model = Model(separated_particles(positions), parameters(water_drag=C_W), current=field)
    s = model.state
    dt = 20.0
    t0 = 1.5 * HOUR
    model.step(1, dt, t0)
    u = linear_u(positions[:, 0], positions[:, 1], t0)
    v = linear_v(positions[:, 0], positions[:, 1], t0)
    speed = np.hypot(u, v)
    area = 0.25 * math.pi * s.diameter**2  # drag_area = "particle" (the default)
    k = model.parameters.ice.water_density * C_W * area
    factor = dt * k * speed / (s.mass + dt * k * speed)
    np.testing.assert_allclose(s.velocity[:, 0], factor * u, rtol=1e-12)
    np.testing.assert_allclose(s.velocity[:, 1], factor * v, rtol=1e-12)


def test_time_interpolation_across_a_file_boundary(tmp_path) -> None:
    """SSH xi = (a + b t) x in two files (0-1 h, 2-3 h); zero drag, f = 0: the tilt -g dxi/dx
    integrated by the steps, v = -g sum_k dt (a + b t_k), crosses from the first file into the
    second (the 1-2 h interval is interpolated between the two files)."""
    a, b = 1.0e-7, 4.0e-11
    x = np.linspace(-50e3, 50e3, 6)
    y = np.linspace(-50e3, 50e3, 5)
    for name, times in (("ssh_a.nc", hours(0, 1)), ("ssh_b.nc", hours(2, 3))):
        write_plane(tmp_path / name, x, y, times, zos=lambda X, Y, T: (a + b * T) * X)
    tilt = SeaSurfaceHeightTilt.from_files(str(tmp_path / "ssh_*.nc"))
    assert len(tilt.field.files) == 2
    model = Model(separated_particles([[0.0, 0.0]]), parameters(), tilt=tilt)
    limits = model.time_step_limits()
    per_hour = math.ceil(HOUR / limits.automatic)
    dt = HOUR / per_hour
    sim = Simulation(model, dt=dt, stop_time=3 * HOUR)
    sim.run(handle_interrupt=False)
    n = 3 * per_hour
    assert sim.clock.iteration == n
    g = model.parameters.ice.gravity
    t_k = dt * np.arange(n)
    expected = -g * dt * np.sum(a + b * t_k)
    assert model.state.velocity[0, 0] == pytest.approx(expected, rel=1e-11)
    assert model.state.velocity[0, 1] == pytest.approx(0.0, abs=1e-15)


def test_ssh_tilt_balances_coriolis_for_ice_moving_with_a_geostrophic_current(tmp_path) -> None:
    """f k x V = -g grad(xi): ice moving with the current feels no drag and no net force."""
    f = 1.0e-4
    current = (0.2, -0.1)
    x = np.linspace(-60e3, 60e3, 13)
    y = np.linspace(-60e3, 60e3, 7)
    g = 9.81
    path = tmp_path / "geo.nc"
    write_plane(
        path,
        x,
        y,
        hours(0, 1, 2),
        uo=lambda X, Y, T: np.full_like(X, current[0]),
        vo=lambda X, Y, T: np.full_like(X, current[1]),
        zos=lambda X, Y, T: (f / g) * (current[1] * X - current[0] * Y),
    )
    state = separated_particles([[-20e3, 0.0], [0.0, 10e3], [25e3, -15e3]])
    state.velocity[:] = current
    model = Model(
        state,
        parameters(water_drag=C_W),
        current=GriddedField.from_files(path, "current"),
        tilt=SeaSurfaceHeightTilt.from_files(path),
        coriolis=f,
    )
    assert model.parameters.ice.gravity == g
    start = state.position.copy()
    dt = 30.0
    model.step(200, dt)
    np.testing.assert_allclose(state.velocity, np.broadcast_to(current, (3, 2)), rtol=0, atol=1e-14)
    np.testing.assert_allclose(
        state.position - start, 200 * dt * np.asarray([current] * 3), rtol=1e-12
    )


def test_ssh_tilt_with_the_wrong_sign_is_not_balanced(tmp_path) -> None:
    """Control for the test above: the opposite slope doubles the Coriolis force instead."""
    f = 1.0e-4
    x = np.linspace(-60e3, 60e3, 5)
    y = np.linspace(-60e3, 60e3, 5)
    path = tmp_path / "geo.nc"
    write_plane(path, x, y, hours(0, 1), zos=lambda X, Y, T: -(f / 9.81) * (-0.1 * X - 0.2 * Y))
    state = separated_particles([[0.0, 0.0]])
    state.velocity[:] = (0.2, -0.1)
    model = Model(state, parameters(), tilt=SeaSurfaceHeightTilt.from_files(path), coriolis=f)
    model.step(1, 30.0)
    assert np.abs(state.velocity[0] - (0.2, -0.1)).max() > 1e-4


# --------------------------------------------------------------------- lon/lat grid --
def era5_u(LON, LAT, T):
    return 5.0 + 0.8 * (LON - 120.0) - 0.6 * (LAT - 39.0) + 1.0e-4 * T


def era5_v(LON, LAT, T):
    return -3.0 + 0.5 * (LON - 120.0) + 1.1 * (LAT - 39.0) - 2.0e-4 * T


@pytest.fixture
def era5_file(tmp_path):
    path = tmp_path / "era5.nc"
    lon = np.arange(117.0, 123.01, 0.25)
    lat = np.arange(41.0, 36.99, -0.25)  # ERA5: latitude descending
    write_lonlat(path, lon, lat, hours(0, 1, 2), time_name="valid_time", u10=era5_u, v10=era5_v)
    return path


LONLAT_TOLERANCE = 1.0e-5
"""m/s for winds of 2-10 m/s: the error of the lookup table (forcing_files docstring)."""


def test_lonlat_grid_reproduces_a_field_linear_in_lon_lat(era5_file, rng) -> None:
    field = GriddedField.from_files(era5_file, "wind", projection=PROJECTION)
    assert field.variables == ("u10", "v10") and field.lonlat and field.flip_y
    lon = rng.uniform(117.3, 122.7, 400)
    lat = rng.uniform(37.3, 40.7, 400)
    x, y = PROJECTION.to_plane(lon, lat)
    for t in (0.0, 0.4 * HOUR, 2 * HOUR):
        got = field.sample(x, y, t)
        east, north = era5_u(lon, lat, t), era5_v(lon, lat, t)
        ex, ey = PROJECTION.rotate_to_plane(lon, lat, east, north)
        np.testing.assert_allclose(got[:, 0], ex, rtol=0, atol=LONLAT_TOLERANCE)
        np.testing.assert_allclose(got[:, 1], ey, rtol=0, atol=LONLAT_TOLERANCE)


def test_lonlat_wind_in_the_step(era5_file, rng) -> None:
    """As the current test above, with air drag only: v' = dt k s V / (m + dt k s)."""
    lon = rng.uniform(118.0, 122.0, 8)
    lat = np.linspace(37.5, 40.5, 8)
    x, y = PROJECTION.to_plane(lon, lat)
    wind = GriddedField.from_files(era5_file, "wind", projection=PROJECTION)
    model = Model(
        separated_particles(np.column_stack([x, y])),
        parameters(air_drag=C_A),
        wind=wind,
        projection=PROJECTION,
    )
    s = model.state
    dt, t0 = 10.0, 0.75 * HOUR
    model.step(1, dt, t0)
    u, v = PROJECTION.rotate_to_plane(lon, lat, era5_u(lon, lat, t0), era5_v(lon, lat, t0))
    speed = np.hypot(u, v)
    area = 0.25 * math.pi * s.diameter**2  # drag_area = "particle" (the default)
    k = model.parameters.ice.air_density * C_A * area
    factor = dt * k * speed / (s.mass + dt * k * speed)
    np.testing.assert_allclose(
        s.velocity[:, 0], factor * u, rtol=0, atol=LONLAT_TOLERANCE * factor.max()
    )
    np.testing.assert_allclose(
        s.velocity[:, 1], factor * v, rtol=0, atol=LONLAT_TOLERANCE * factor.max()
    )


def test_coriolis_follows_each_particles_latitude() -> None:
    lat = np.array([37.5, 39.0, 40.5])
    x, y = PROJECTION.to_plane(np.array([119.0, 120.0, 121.5]), lat)
    model = Model(
        separated_particles(np.column_stack([x, y])),
        parameters(),
        coriolis="latitude",
        projection=PROJECTION,
    )
    np.testing.assert_allclose(model.coriolis, 2 * EARTH_ROTATION_RATE * np.sin(np.radians(lat)))
    # moved by hand, the particles get the Coriolis parameter of their new latitude next batch
    new_lat = np.array([38.0, 38.5, 41.0])
    model.state.position[:] = np.column_stack(
        PROJECTION.to_plane(np.array([119.0, 120.0, 121.5]), new_lat)
    )
    model.rebuild()
    model.step(1, 1.0)
    np.testing.assert_allclose(
        model.coriolis, 2 * EARTH_ROTATION_RATE * np.sin(np.radians(new_lat))
    )


def test_lonlat_ssh_balances_coriolis_from_latitude(tmp_path) -> None:
    """Eastward current U with d xi/d lat = -(2 Omega U / g) M(lat) sin(lat), M the meridional
    radius of curvature of the WGS 84 ellipsoid: -g grad(xi) = f(lat) k x V at every latitude, so
    ice moving with the current keeps its velocity (to the accuracy of the central differences
    of the SSH on a 0.1 degree grid, the tmerc scale factor and the lookup)."""
    speed = 0.3
    g = 9.81
    semi_major, flattening = 6378137.0, 1 / 298.257223563
    e2 = flattening * (2 - flattening)
    fine = np.radians(np.linspace(36.0, 42.0, 60001))
    meridional = semi_major * (1 - e2) / (1 - e2 * np.sin(fine) ** 2) ** 1.5
    slope = -2 * EARTH_ROTATION_RATE * speed / g * meridional * np.sin(fine)
    xi_fine = np.concatenate([[0.0], np.cumsum(0.5 * (slope[1:] + slope[:-1]) * np.diff(fine))])

    def ssh(LON, LAT, T):
        return np.interp(np.radians(LAT), fine, xi_fine)

    lon = np.arange(118.0, 122.01, 0.1)
    lat = np.arange(37.0, 41.01, 0.1)
    path = tmp_path / "cmems.nc"
    write_lonlat(
        path,
        lon,
        lat,
        hours(0, 1),
        uo=lambda LON, LAT, T: np.full_like(LON, speed),
        vo=lambda LON, LAT, T: np.zeros_like(LON),
        zos=ssh,
    )
    plat = np.array([37.8, 39.0, 40.2])
    plon = np.array([119.0, 120.0, 121.0])
    x, y = PROJECTION.to_plane(plon, plat)
    state = separated_particles(np.column_stack([x, y]))
    state.velocity[:] = np.column_stack(
        PROJECTION.rotate_to_plane(plon, plat, speed + 0 * plon, 0 * plon)
    )
    v0 = state.velocity.copy()
    model = Model(
        state,
        parameters(water_drag=C_W),
        current=GriddedField.from_files(path, "current", projection=PROJECTION),
        tilt=SeaSurfaceHeightTilt.from_files(path, projection=PROJECTION),
        coriolis="latitude",
        projection=PROJECTION,
    )
    dt, n = 30.0, 120
    model.step(n, dt)
    # an unbalanced Coriolis force would change the velocity by f U n dt ~ 0.1 m/s here; what
    # is left (8e-5 of it) is the tmerc scale factor k - 1 ~ 1e-4 at 1 degree off the meridian
    imbalance = np.abs(state.velocity - v0).max() / (1e-4 * speed * n * dt)
    assert imbalance < 2e-4


def test_geostrophic_tilt_mode_works_with_a_gridded_current(plane_current) -> None:
    state = separated_particles([[0.0, 0.0]])
    model = Model(
        state,
        parameters(),
        current=GriddedField.from_files(plane_current, "current"),
        tilt=SurfaceTilt("geostrophic"),
        coriolis=1e-4,
    )
    model.step(1, 10.0, 0.0)
    # from rest, no drag: one centred step of the tilt f k x V_w with V_w at the origin
    u, v = linear_u(0.0, 0.0, 0.0), linear_v(0.0, 0.0, 0.0)
    f, dt = 1e-4, 10.0
    b = 0.5 * f * dt
    ax, ay = -f * v * dt, f * u * dt
    expected = ((ax + b * ay) / (1 + b * b), (ay - b * ax) / (1 + b * b))
    np.testing.assert_allclose(state.velocity[0], expected, rtol=1e-12)

"""Forcing on the grids of the Arctic products: a polar-stereographic grid with a CF grid_mapping
(CMEMS Arctic, OSI-SAF: x/y in km, 2-D lat/lon) and an ocean model's curvilinear grid (NEMO's
2-D nav_lon/nav_lat), each compared with fields computed independently here (pyproj's meridian
convergence for the rotations, pyproj transforms for the gradients)."""

from __future__ import annotations

import numpy as np
import pyproj
import pytest
import xarray as xr
from scipy.interpolate import RegularGridInterpolator

from floedem import Model, ParticleState
from floedem.errors import InputError
from floedem.forcing.fields import GRID_LOOKUP, STATUS_OK, STATUS_OUTSIDE
from floedem.forcing.gridded import GriddedField, SeaSurfaceHeightTilt
from floedem.setup.projection import MapProjection

from ..conftest import parameters
from .conftest import hours

STEREO_CF = {  # EPSG:3413, NSIDC's sea-ice polar stereographic north, as CF writes it
    "grid_mapping_name": "polar_stereographic",
    "straight_vertical_longitude_from_pole": -45.0,
    "latitude_of_projection_origin": 90.0,
    "standard_parallel": 70.0,
    "false_easting": 0.0,
    "false_northing": 0.0,
    "semi_major_axis": 6378137.0,
    "inverse_flattening": 298.257223563,
}
STEREO = pyproj.CRS.from_cf(STEREO_CF)
TO_STEREO = pyproj.Transformer.from_crs("EPSG:4326", STEREO, always_xy=True)
FROM_STEREO = pyproj.Transformer.from_crs(STEREO, "EPSG:4326", always_xy=True)
STEREO_LON_0 = -45.0

PLANE_PROJ = "+proj=tmerc +lat_0=77 +lon_0=25 +k=1 +x_0=0 +y_0=0 +ellps=WGS84 +units=m +no_defs"
ARCTIC = MapProjection(lon_0=25.0, lat_0=77.0)  # the model plane: the same tmerc as PLANE_PROJ
PLANE_FACTORS = pyproj.Proj(PLANE_PROJ)
PLANE_TO_STEREO = pyproj.Transformer.from_crs(PLANE_PROJ, STEREO, always_xy=True)

# a 800 km square of 25 km cells over the Barents Sea (x, y of 25 E, 77 N: 1329, -484 km);
# y descending, as OSI-SAF writes it
XK = np.arange(929.0, 1730.0, 25.0)
YK = np.arange(-84.0, -885.0, -25.0)
X, Y = np.meshgrid(1e3 * XK, 1e3 * YK)
LON, LAT = FROM_STEREO.transform(X, Y)
X_C, Y_C = 1329e3, -484e3
CELL = 25e3


def write_stereo(path, variables, xy_units="km", mapping="crs", mapping_attrs=STEREO_CF) -> None:
    """A CMEMS-Arctic-like file: ``variables[name] = (values (ny, nx), attrs)`` on two records,
    each with ``grid_mapping = mapping``, x/y in ``xy_units`` (the values in km), 2-D lat/lon."""
    data = {
        name: (("time", "y", "x"), np.stack([values, values]), {"grid_mapping": mapping, **attrs})
        for name, (values, attrs) in variables.items()
    }
    data["crs"] = ((), 0, mapping_attrs)
    xr.Dataset(
        data,
        coords={
            "time": hours(0, 1),
            "x": ("x", XK, {"units": xy_units, "standard_name": "projection_x_coordinate"}),
            "y": ("y", YK, {"units": xy_units, "standard_name": "projection_y_coordinate"}),
            "latitude": (("y", "x"), LAT, {"units": "degrees_north"}),
            "longitude": (("y", "x"), LON, {"units": "degrees_east"}),
        },
    ).to_netcdf(path)


def east_north_to_plane(lon, lat, east, north):
    """Plane x/y of vectors given east/north, by the tmerc's meridian convergence gamma (grid
    north is turned by -gamma from true north: east = (cos g, sin g), north = (-sin g, cos g))."""
    g = np.radians(PLANE_FACTORS.get_factors(lon, lat).meridian_convergence)
    return east * np.cos(g) - north * np.sin(g), east * np.sin(g) + north * np.cos(g)


def stereo_to_east_north(lon, ux, uy):
    """East/north of vectors along the polar stereographic's x/y: its meridian convergence is
    exactly lon - lon_0 (x = rho sin(lon - lon_0), y = -rho cos(lon - lon_0))."""
    t = np.radians(lon - STEREO_LON_0)
    return ux * np.cos(t) + uy * np.sin(t), -ux * np.sin(t) + uy * np.cos(t)


def stereo_points(rng, n=2000, margin=0.0):
    """Random points on the stereographic grid: their grid x/y (m), lon/lat and plane x/y."""
    gx = rng.uniform(X.min() + margin, X.max() - margin, n)
    gy = rng.uniform(Y.min() + margin, Y.max() - margin, n)
    lon, lat = FROM_STEREO.transform(gx, gy)
    return gx, gy, lon, lat, *ARCTIC.to_plane(lon, lat)


def m_s(standard_name=None):
    attrs = {"units": "m s-1"}
    if standard_name:
        attrs["standard_name"] = standard_name
    return attrs


# ---------------------------------------------------------------- polar stereographic --
def wind_east(lon, lat):
    return 5.0 + 0.2 * (lon - 25.0)


def wind_north(lon, lat):
    return -3.0 + 0.5 * (lat - 77.0)


BILINEAR_TOLERANCE = 1.0e-3
"""m/s: bilinear interpolation on the 25 km stereographic cells of a wind linear in lon/lat.
Longitude curves on the grid at 1/rho (rho ~ 1400 km from the pole): the interpolation error is
about 0.2 m/s/degree x 57.3 degrees x (25/1400)^2 / 8 = 5e-4 m/s (measured about 6e-4)."""
LOOKUP_TOLERANCE = 3.0e-5
"""m/s, for winds of 2-8 m/s: the lookup table's error (refinement 8), mostly its bilinear
interpolation of the east/north axes, which turn by ~1/rho per metre here (measured about
9e-6)."""


def test_stereographic_east_north_wind(tmp_path, rng) -> None:
    """Eastward/northward components (their standard names say so) on a polar-stereographic
    grid in km: the wind at the particles is the analytic one turned into the plane."""
    path = tmp_path / "arctic_wind.nc"
    write_stereo(
        path,
        {
            "u10": (wind_east(LON, LAT), m_s("eastward_wind")),
            "v10": (wind_north(LON, LAT), m_s("northward_wind")),
        },
    )
    field = GriddedField.from_files(path, "wind", projection=ARCTIC)
    assert (field.grid, field.frame, field.flip_y) == ("projected", "east_north", True)
    assert field.describe()["grid_mapping"] == "crs (polar_stereographic)"
    gx, gy, lon, lat, x, y = stereo_points(rng)
    got = field.sample(x, y, 0.5 * 3600.0)
    expected = east_north_to_plane(lon, lat, wind_east(lon, lat), wind_north(lon, lat))
    np.testing.assert_allclose(got, np.column_stack(expected), rtol=0, atol=BILINEAR_TOLERANCE)
    # the same against bilinear interpolation on the stereographic grid done here (scipy)
    rows = slice(None, None, -1)  # y increasing for scipy
    at = np.column_stack([gy, gx])

    def bilinear(values):
        return RegularGridInterpolator((1e3 * YK[rows], 1e3 * XK), values[rows])(at)

    east, north = bilinear(wind_east(LON, LAT)), bilinear(wind_north(LON, LAT))
    reference = east_north_to_plane(lon, lat, east, north)
    np.testing.assert_allclose(got, np.column_stack(reference), rtol=0, atol=LOOKUP_TOLERANCE)


def stereo_ux(gx, gy):
    return 4.0 + 2.0e-6 * (gx - X_C) - 1.0e-6 * (gy - Y_C)


def stereo_uy(gx, gy):
    return -2.0 + 1.0e-6 * (gx - X_C) + 3.0e-6 * (gy - Y_C)


GRID_TOLERANCE = 1.0e-6
"""m/s, for winds of 1-6 m/s linear in the stereographic x/y (bilinear interpolation exact):
the lookup table's error alone, the grid axes turning slowly in the tmerc plane (measured
6.6e-8 at refinement 8, 2.5e-7 at 4, 3.9e-6 at 1)."""


@pytest.mark.parametrize(
    ("names", "standard"),
    [(("u10", "v10"), ("x_wind", "y_wind")), (("dX", "dY"), (None, None))],
    ids=["x_wind", "no-standard-names"],
)
def test_stereographic_grid_components(tmp_path, rng, names, standard) -> None:
    """Components along the stereographic x/y (standard names x_wind/y_wind, or none, as
    OSI-SAF's dX/dY): turned from the grid's axes to the plane's (two meridian convergences)."""
    path = tmp_path / "arctic_xy.nc"
    write_stereo(
        path,
        {
            names[0]: (stereo_ux(X, Y), m_s(standard[0])),
            names[1]: (stereo_uy(X, Y), m_s(standard[1])),
        },
    )
    field = GriddedField.from_files(
        path, "wind", projection=ARCTIC, names={"u": names[0], "v": names[1]}
    )
    assert (field.grid, field.frame) == ("projected", "grid")
    gx, gy, lon, lat, x, y = stereo_points(rng)
    got = field.sample(x, y, 0.0)
    east, north = stereo_to_east_north(lon, stereo_ux(gx, gy), stereo_uy(gx, gy))
    expected = np.column_stack(east_north_to_plane(lon, lat, east, north))
    np.testing.assert_allclose(got, expected, rtol=0, atol=GRID_TOLERANCE)
    # told they are east/north, the same numbers are turned otherwise (by ~70 degrees here)
    told = GriddedField.from_files(
        path, "wind", projection=ARCTIC, names={"u": names[0], "v": names[1]}, vectors="east_north"
    )
    assert np.abs(told.sample(x, y, 0.0) - expected).max() > 1.0


def test_a_grid_mapping_that_is_the_plane_is_read_affinely(tmp_path, rng) -> None:
    """The model in the file's own CRS (or without a projection): the grid is the plane's,
    mapped affinely (no lookup), and a field linear in x/y is exact."""
    path = tmp_path / "arctic_xy.nc"
    write_stereo(path, {"u10": (stereo_ux(X, Y), m_s()), "v10": (stereo_uy(X, Y), m_s())})
    gx, gy = rng.uniform(X.min(), X.max(), 500), rng.uniform(Y.min(), Y.max(), 500)
    expected = np.column_stack([stereo_ux(gx, gy), stereo_uy(gx, gy)])
    for projection in (MapProjection(crs=STEREO.to_wkt()), None):
        field = GriddedField.from_files(path, "wind", projection=projection)
        assert field.grid == "projected" and field.p[GRID_LOOKUP] == 0.0
        np.testing.assert_allclose(field.sample(gx, gy, 0.0), expected, rtol=0, atol=1e-12)


SSH_TOLERANCE = 2.0e-4
"""Relative to |grad(xi)|: central differences of the nodes' plane positions (one-sided in the
edge cells, where the error is largest; 2e-6 inside them) and bilinear interpolation (measured
about 8e-5)."""


def test_ssh_tilt_on_a_stereographic_grid(tmp_path, rng) -> None:
    """xi linear in the stereographic x/y: grad(xi) in the plane is J^T (a, b), J the Jacobian
    of (plane -> stereographic x/y), computed here by central differences through pyproj."""
    a, b = 1.0e-7, -2.0e-7
    path = tmp_path / "arctic_ssh.nc"
    write_stereo(path, {"zos": (a * (X - X_C) + b * (Y - Y_C), {"units": "m"})})
    tilt = SeaSurfaceHeightTilt.from_files(path, projection=ARCTIC)
    assert tilt.field.grid == "projected"
    *_, x, y = stereo_points(rng, margin=1e3)
    got = tilt.field.sample(x, y, 0.0)
    d = 1.0
    expected = []
    for dx, dy in ((d, 0.0), (0.0, d)):
        ex, ey = PLANE_TO_STEREO.transform(x + dx, y + dy)
        wx, wy = PLANE_TO_STEREO.transform(x - dx, y - dy)
        expected.append((a * (ex - wx) + b * (ey - wy)) / (2 * d))
    expected = np.column_stack(expected)
    scale = np.hypot(*expected.T).max()
    np.testing.assert_allclose(got, expected, rtol=0, atol=SSH_TOLERANCE * scale)


def test_grid_components_on_a_lonlat_grid_are_east_north(tmp_path, rng) -> None:
    """A lon/lat grid's axes are east and north: vectors="grid" reads its components as "auto"
    does (and turns them into the plane, to the lookup's error)."""
    lon, lat = np.arange(10.0, 40.01, 0.5), np.arange(74.0, 80.01, 0.25)
    glon, glat = np.meshgrid(lon, lat)
    dims = ("time", "latitude", "longitude")
    path = tmp_path / "lonlat.nc"
    xr.Dataset(
        {
            "u10": (dims, np.stack([wind_east(glon, glat)] * 2), m_s()),
            "v10": (dims, np.stack([wind_north(glon, glat)] * 2), m_s()),
        },
        coords={
            "time": hours(0, 1),
            "latitude": ("latitude", lat, {"units": "degrees_north"}),
            "longitude": ("longitude", lon, {"units": "degrees_east"}),
        },
    ).to_netcdf(path)
    plon, plat = rng.uniform(12.0, 38.0, 500), rng.uniform(74.5, 79.5, 500)
    x, y = ARCTIC.to_plane(plon, plat)
    auto = GriddedField.from_files(path, "wind", projection=ARCTIC).sample(x, y, 0.0)
    grid = GriddedField.from_files(path, "wind", projection=ARCTIC, vectors="grid")
    np.testing.assert_array_equal(grid.sample(x, y, 0.0), auto)
    expected = east_north_to_plane(plon, plat, wind_east(plon, plat), wind_north(plon, plat))
    np.testing.assert_allclose(auto, np.column_stack(expected), rtol=0, atol=LOOKUP_TOLERANCE)


# ------------------------------------------------------------------- curvilinear grids --
def write_nemo(path, lon, lat, variables) -> None:
    """A NEMO-like file: (time_counter, y, x) with 2-D nav_lon/nav_lat and no x/y axes;
    ``variables[name] = (values, units)``."""
    xr.Dataset(
        {
            name: (("time_counter", "y", "x"), np.stack([v, v]), {"units": units})
            for name, (v, units) in variables.items()
        },
        coords={
            "time_counter": hours(0, 1),
            "nav_lon": (("y", "x"), lon, {"units": "degrees_east"}),
            "nav_lat": (("y", "x"), lat, {"units": "degrees_north"}),
        },
    ).to_netcdf(path)


I, J = np.meshgrid(np.arange(41.0), np.arange(31.0))


def skewed_lon(i, j):
    """A grid straight but skewed in lon/lat (a rotated-pole model's), curved in the plane."""
    return 15.0 + 0.5 * i - 0.2 * j


def skewed_lat(i, j):
    return 74.0 + 0.05 * i + 0.2 * j


def current_east(lon, lat):
    return 0.3 + 0.02 * (lon - 25.0)


def current_north(lon, lat):
    return -0.2 + 0.05 * (lat - 77.0)


CURVILINEAR_TOLERANCE = 1.5e-4
"""m/s, for currents of 0-0.5 m/s linear in the grid's indices: the error of the fractional
index, linear on the Delaunay triangles of cells of 12-25 km while i(x, y) curves with the
meridians (~6e-3 cells x 0.01 m/s per cell; measured about 6e-5, the same at refinements 1, 4
and 8)."""


def test_curvilinear_east_north_current(tmp_path, rng) -> None:
    path = tmp_path / "nemo.nc"
    lon, lat = skewed_lon(I, J), skewed_lat(I, J)
    uv = {"uo": (current_east(lon, lat), "m s-1"), "vo": (current_north(lon, lat), "m s-1")}
    write_nemo(path, lon, lat, uv)
    field = GriddedField.from_files(path, "current", projection=ARCTIC)
    assert (field.grid, field.frame) == ("curvilinear", "east_north")
    assert (field.x_dim, field.y_dim, field.nx, field.ny) == ("x", "y", 41, 31)
    # the grid's edge is the polyline through its edge nodes, within 0.01 cells of the curve
    i, j = rng.uniform(0.02, 39.98, 3000), rng.uniform(0.02, 29.98, 3000)
    plon, plat = skewed_lon(i, j), skewed_lat(i, j)
    got = field.sample(*ARCTIC.to_plane(plon, plat), 0.0)
    expected = east_north_to_plane(plon, plat, current_east(plon, plat), current_north(plon, plat))
    np.testing.assert_allclose(got, np.column_stack(expected), rtol=0, atol=CURVILINEAR_TOLERANCE)


def affine_grid():
    """A grid straight in the plane, turned by 30 degrees and skewed (20 km by 15 km cells, the
    j axis 100 degrees from the i axis): node positions, the unit vectors of i and j."""
    e_i = np.array([np.cos(np.radians(30.0)), np.sin(np.radians(30.0))])
    e_j = np.array([np.cos(np.radians(130.0)), np.sin(np.radians(130.0))])
    px = -300e3 + 20e3 * I * e_i[0] + 15e3 * J * e_j[0]
    py = -250e3 + 20e3 * I * e_i[1] + 15e3 * J * e_j[1]
    return px, py, e_i, e_j


def test_curvilinear_grid_components_and_ssh(tmp_path, rng) -> None:
    """vectors="grid": components along the grid's i and j, a field linear in the plane on a
    grid straight in it: exact, as the SSH tilt of an SSH linear in the plane."""
    px, py, e_i, e_j = affine_grid()

    def ui(x, y):
        return 0.2 + 1e-6 * x - 2e-6 * y

    def uj(x, y):
        return -0.1 + 3e-6 * x + 1e-6 * y

    path = tmp_path / "nemo.nc"
    variables = {
        "uo": (ui(px, py), "m s-1"),
        "vo": (uj(px, py), "m s-1"),
        "zos": (1e-7 * px - 3e-7 * py, "m"),
    }
    write_nemo(path, *ARCTIC.to_lonlat(px, py), variables)
    field = GriddedField.from_files(path, "current", projection=ARCTIC, vectors="grid")
    assert (field.grid, field.frame) == ("curvilinear", "grid")
    a, b = rng.uniform(0.0, 40.0, 2000), rng.uniform(0.0, 30.0, 2000)
    x = -300e3 + 20e3 * a * e_i[0] + 15e3 * b * e_j[0]
    y = -250e3 + 20e3 * a * e_i[1] + 15e3 * b * e_j[1]
    expected = np.outer(ui(x, y), e_i) + np.outer(uj(x, y), e_j)
    np.testing.assert_allclose(field.sample(x, y, 0.0), expected, rtol=0, atol=1e-9)
    tilt = SeaSurfaceHeightTilt.from_files(path, projection=ARCTIC)
    np.testing.assert_allclose(
        tilt.field.sample(x, y, 0.0), np.broadcast_to([1e-7, -3e-7], (2000, 2)), rtol=1e-7
    )


def test_a_concave_curvilinear_grid_has_no_data_in_its_bay(tmp_path) -> None:
    """A half ring of cells (radii 100-400 km): the bay inside it lies in the Delaunay
    triangulation's hull but off the grid, and is outside; the grid is covered to its edges."""
    theta = np.pi * I / 40.0
    r = 100e3 + 10e3 * J
    px, py = r * np.cos(theta), r * np.sin(theta)
    path = tmp_path / "ring.nc"
    uv = {"uo": (np.full_like(px, 0.1), "m s-1"), "vo": (np.zeros_like(px), "m s-1")}
    write_nemo(path, *ARCTIC.to_lonlat(px, py), uv)
    field = GriddedField.from_files(path, "current", projection=ARCTIC)
    # in the bay, 1 km inside the ring, on the inner edge and 1 km outside the outer one
    angles = np.radians(np.linspace(1.0, 179.0, 50))
    ring = 99e3 * np.column_stack([np.cos(angles), np.sin(angles)])
    bay = np.vstack([[(0.0, 50e3), (0.0, 99e3), (-60e3, 5e3)], ring]).T
    # (the outer edge is the polyline through its nodes, up to 308 m inside the circle)
    inside = [(r_ * np.cos(angles), r_ * np.sin(angles)) for r_ in (101e3, 399.5e3)]
    outer = (401e3 * np.cos(angles), 401e3 * np.sin(angles))
    assert not field.covers(*bay).any()
    assert all(field.covers(x, y).all() for x, y in inside)
    assert not field.covers(*outer).any()
    _, status = field.sample_with_status(*bay, 0.0)
    assert (status == STATUS_OUTSIDE).all()
    _, status = field.sample_with_status(*inside[0], 0.0)
    assert (status == STATUS_OK).all()


# --------------------------------------------------------------------------- errors --
def one_particle(x: float, y: float) -> ParticleState:
    return ParticleState.from_floes(np.array([[x, y]]), 1000.0, 0.8, 0.2)


def stereo_wind(path, **kwargs) -> None:
    uv = {"u10": (stereo_ux(X, Y), m_s()), "v10": (stereo_uy(X, Y), m_s())}
    write_stereo(path, uv, **kwargs)


def test_km_axes_labelled_metres_are_caught_by_the_lat_lon(tmp_path) -> None:
    stereo_wind(tmp_path / "m.nc", xy_units="m")
    with pytest.raises(
        InputError,
        match=r"wind files: .*m\.nc'.*grid mapping 'crs' puts \(x, y\).*units of x/y \(km or m\)",
    ):
        GriddedField.from_files(tmp_path / "m.nc", "wind", projection=ARCTIC)


def test_a_missing_or_unreadable_grid_mapping_is_named(tmp_path) -> None:
    stereo_wind(tmp_path / "a.nc", mapping="polar_stereographic")
    with pytest.raises(
        InputError, match=r"names grid_mapping 'polar_stereographic', but the file has no such"
    ):
        GriddedField.from_files(tmp_path / "a.nc", "wind", projection=ARCTIC)
    stereo_wind(tmp_path / "b.nc", mapping_attrs={"grid_mapping_name": "polar_sterographic"})
    with pytest.raises(
        InputError, match=r"grid_mapping variable 'crs' does not describe a coordinate system"
    ):
        GriddedField.from_files(tmp_path / "b.nc", "wind", projection=ARCTIC)


def test_curvilinear_coordinates_with_nan_and_without_a_projection(tmp_path) -> None:
    lon, lat = skewed_lon(I, J), skewed_lat(I, J)
    lat[3, 7] = np.nan
    uv = {"uo": (np.zeros_like(lon), "m s-1"), "vo": (np.zeros_like(lon), "m s-1")}
    write_nemo(tmp_path / "nan.nc", lon, lat, uv)
    missing = r"nav_lon/nav_lat are missing \(NaN\) at 1 of 1271 grid points, e.g. \(y 3, x 7\)"
    with pytest.raises(InputError, match=missing):
        GriddedField.from_files(tmp_path / "nan.nc", "current", projection=ARCTIC)
    lat[3, 7] = 75.0
    write_nemo(tmp_path / "ok.nc", lon, lat, uv)
    with pytest.raises(InputError, match=r"a curvilinear grid \(2-D nav_lon/nav_lat\) needs the"):
        GriddedField.from_files(tmp_path / "ok.nc", "current")


def test_a_particle_outside_the_grids(tmp_path) -> None:
    stereo_wind(tmp_path / "w.nc")
    wind = GriddedField.from_files(tmp_path / "w.nc", "wind", projection=ARCTIC)
    x, y = ARCTIC.to_plane(*FROM_STEREO.transform(X.max() + 2 * CELL, Y_C))
    with pytest.raises(
        InputError,
        match=r"wind: 1 particles at the start lie outside the forcing grid of .*w\.nc' \(x "
        r"929000 to 1\.729e\+06, y -884000 to -84000 m in crs \(polar_stereographic\)\)",
    ):
        Model(one_particle(float(x), float(y)), parameters(), wind=wind, projection=ARCTIC)
    with pytest.raises(InputError, match=r"wind \(u10, v10\): a particle at .* is outside the"):
        wind.sample(np.array([x]), np.array([y]), 0.0)
    px, py, *_ = affine_grid()
    uv = {"uo": (np.zeros_like(px), "m s-1"), "vo": (np.zeros_like(px), "m s-1")}
    write_nemo(tmp_path / "c.nc", *ARCTIC.to_lonlat(px, py), uv)
    current = GriddedField.from_files(tmp_path / "c.nc", "current", projection=ARCTIC)
    with pytest.raises(
        InputError, match=r"current: 1 particles .* \(curvilinear grid nav_lon/nav_lat of 31 x 41"
    ):
        Model(one_particle(px[0, 0] - 5e3, py[0, 0]), current=current, projection=ARCTIC)

"""Initial ice from a polygon and from a concentration/thickness field."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
import xarray as xr
from shapely.geometry import Point, Polygon, box

from floedem.errors import InputError
from floedem.neighbours import wall_features_by_direct_search
from floedem.setup.geography import Coastline
from floedem.setup.initial_ice import ice_from_field, ice_in_polygon
from floedem.setup.projection import MapProjection

D = 1000.0
RHO = 917.0
PROJECTION = MapProjection(lon_0=120.0, lat_0=39.0)


def min_wall_distance(position: np.ndarray, coast_walls) -> np.ndarray:
    lines = shapely.MultiLineString([[(r[0], r[1]), (r[2], r[3])] for r in coast_walls.segments])
    return shapely.distance(shapely.points(position), lines)


def test_polygon_ice_is_inside_at_sea_and_fills_the_area() -> None:
    """A 40 x 30 km ice area, a round island (r = 5 km) in it, a coast cutting its east side."""
    land = shapely.union(Point(20e3, 15e3).buffer(5e3), box(35e3, -10e3, 60e3, 50e3))
    coast = Coastline(land)
    walls = coast.walls()
    area = box(0.0, 0.0, 40e3, 30e3)
    state = ice_in_polygon(area, D, 0.8, 0.3, coastline=coast, walls=walls)
    x, y = state.position.T
    assert shapely.contains_xy(area, x, y).all()
    assert not coast.on_land(x, y).any()
    assert (min_wall_distance(state.position, walls) >= 0.5 * D).all()
    # count ~ sea area / D^2 (square lattice), give or take one particle per D of shore
    sea = area.difference(land)
    expected = sea.area / D**2
    boundary_cells = sea.boundary.length / D
    assert abs(state.size - expected) < boundary_cells
    np.testing.assert_allclose(state.mass, RHO * 0.3 * 0.8 * np.pi / 4 * D**2)


def linear_field(lon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Concentration (percent, 30-98) and thickness (m), both linear in lon and lat."""
    conc = 30.0 + 50.0 * (lon - 119.5) + 30.0 * (lat - 38.7)
    thick = 0.1 + 0.2 * (lon - 119.5) - 0.1 * (lat - 38.7)
    return conc, thick


def field_file(tmp_path, descending_lat: bool = True):
    lon = np.linspace(119.5, 120.5, 11)
    lat = np.linspace(38.7, 39.3, 7)[:: -1 if descending_lat else 1]
    glon, glat = np.meshgrid(lon, lat)
    conc, thick = linear_field(glon, glat)
    ds = xr.Dataset(
        {
            "ice_fraction_odd_name": (("time", "latitude", "longitude"), conc[None], {
                "standard_name": "sea_ice_area_fraction", "units": "%"}),
            "hi": (("time", "latitude", "longitude"), thick[None], {"units": "m"}),
        },
        coords={"time": [0.0], "latitude": lat, "longitude": lon},
    )  # fmt: skip
    path = tmp_path / "ice.nc"
    ds.to_netcdf(path)
    return path


def test_field_ice_samples_the_linear_field_at_the_particles(tmp_path) -> None:
    path = field_file(tmp_path)
    x, y = PROJECTION.to_plane(
        np.array([119.7, 120.3, 120.3, 119.7]), np.array([38.8, 38.8, 39.2, 39.2])
    )
    area = Polygon(np.column_stack([x, y]))
    state = ice_from_field(path, 2000.0, area=area, projection=PROJECTION, threshold=0.0)
    lon, lat = PROJECTION.to_lonlat(*state.position.T)
    conc, thick = linear_field(lon, lat)
    assert state.size > 100
    np.testing.assert_allclose(state.concentration, conc / 100.0, atol=1e-9)
    np.testing.assert_allclose(state.thickness, thick, atol=1e-9)
    assert shapely.contains_xy(area, *state.position.T).all()
    np.testing.assert_allclose(
        state.mass, RHO * state.thickness * state.concentration * np.pi / 4 * 2000.0**2
    )


def test_threshold_leaves_low_concentration_cells_empty(tmp_path) -> None:
    path = field_file(tmp_path, descending_lat=False)
    state = ice_from_field(path, 2000.0, projection=PROJECTION, threshold=0.6)
    lon, lat = PROJECTION.to_lonlat(*state.position.T)
    conc, _ = linear_field(lon, lat)
    assert (conc >= 60.0 - 1e-9).all()
    everything = ice_from_field(path, 2000.0, projection=PROJECTION, threshold=0.0)
    lon, lat = PROJECTION.to_lonlat(*everything.position.T)
    assert (linear_field(lon, lat)[0] < 60.0).sum() == everything.size - state.size > 0


def test_field_errors(tmp_path) -> None:
    with pytest.raises(InputError, match="does not exist"):
        ice_from_field(tmp_path / "none.nc", D, projection=PROJECTION)
    (tmp_path / "junk.nc").write_text("not netcdf")
    with pytest.raises(InputError, match="not readable"):
        ice_from_field(tmp_path / "junk.nc", D, projection=PROJECTION)
    xr.Dataset(
        {"sst": (("lat", "lon"), np.zeros((2, 2)))}, coords={"lat": [0, 1], "lon": [0, 1]}
    ).to_netcdf(tmp_path / "sst.nc")
    with pytest.raises(InputError, match=r"no concentration variable.*variables are: sst"):
        ice_from_field(tmp_path / "sst.nc", D, projection=PROJECTION)
    path = field_file(tmp_path)
    far = box(1e6, 1e6, 1.1e6, 1.1e6)
    with pytest.raises(InputError, match="does not cover"):
        ice_from_field(path, D, area=far, projection=PROJECTION)
    with pytest.raises(InputError, match="give a projection"):
        ice_from_field(path, D)
    land = Coastline(box(-1e6, -1e6, 1e6, 1e6))
    with pytest.raises(InputError, match="no particle fits"):
        ice_in_polygon(box(0, 0, 10e3, 10e3), D, 0.8, 0.2, coastline=land)
    with pytest.raises(InputError, match="empty"):
        ice_in_polygon(Polygon(), D, 0.8, 0.2)


def test_no_wall_within_half_a_diameter_matches_exact_distance(rng) -> None:
    """The wall filter (the model's own wall search) against shapely's distances."""
    theta = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    r = 15e3 + rng.uniform(-800.0, 800.0, theta.size)
    coast = Coastline(
        box(-30e3, -30e3, 30e3, 30e3).difference(
            Polygon(np.column_stack([r * np.cos(theta), r * np.sin(theta)]))
        )
    )
    walls = coast.walls()
    state = ice_in_polygon(box(-20e3, -20e3, 20e3, 20e3), D, 1.0, 0.2, coastline=coast, walls=walls)
    assert (min_wall_distance(state.position, walls) >= 0.5 * D).all()
    features = np.full((state.size, 4), -1)
    counts = np.zeros(state.size, dtype=np.int64)
    wall_features_by_direct_search(
        state.position,
        state.diameter,
        state.active,
        1e-9,
        walls.segments,
        walls.vertices(),
        features,
        counts,
    )
    assert counts.sum() == 0
    assert state.size > 0.8 * np.pi * (15e3 - 1.3e3) ** 2 / D**2

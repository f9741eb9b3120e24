"""Map projection: round trips, distances, vector rotation, Coriolis from latitude."""

import numpy as np
import pytest

from floedem.errors import InputError
from floedem.forcing.fields import EARTH_ROTATION_RATE
from floedem.setup.projection import MapProjection

BOHAI = MapProjection(lon_0=121.0, lat_0=40.0)


def test_round_trip_lonlat_plane_lonlat():
    rng = np.random.default_rng(1)
    lon = rng.uniform(117.5, 122.5, 500)
    lat = rng.uniform(37.0, 41.0, 500)
    x, y = BOHAI.to_plane(lon, lat)
    lon2, lat2 = BOHAI.to_lonlat(x, y)
    np.testing.assert_allclose(lon2, lon, atol=1e-9)
    np.testing.assert_allclose(lat2, lat, atol=1e-9)


def test_centre_is_origin_and_meridian_distance_matches_geodesic():
    x, y = BOHAI.to_plane(121.0, 40.0)
    assert abs(x) < 1e-6 and abs(y) < 1e-6
    # along the central meridian the transverse Mercator is true to scale: compare with the
    # geodesic distance on the WGS 84 ellipsoid, computed independently by pyproj.Geod
    import pyproj

    _, _, distance = pyproj.Geod(ellps="WGS84").inv(121.0, 40.0, 121.0, 41.0)
    _, y1 = BOHAI.to_plane(121.0, 41.0)
    assert y1 == pytest.approx(distance, rel=1e-9)


def test_rotation_keeps_speed_and_points_north_on_the_central_meridian():
    u, v = BOHAI.rotate_to_plane(
        np.array([121.0]), np.array([39.0]), np.array([0.0]), np.array([5.0])
    )
    assert u[0] == pytest.approx(0.0, abs=1e-6) and v[0] == pytest.approx(5.0)
    # away from the central meridian, north leans by the meridian convergence, about
    # (lon - lon_0) sin(lat); the speed is kept
    lon, lat = np.array([124.0]), np.array([40.0])
    u, v = BOHAI.rotate_to_plane(lon, lat, np.array([0.0]), np.array([1.0]))
    assert np.hypot(u, v)[0] == pytest.approx(1.0, rel=1e-9)
    angle = np.degrees(np.arctan2(-u[0], v[0]))
    assert angle == pytest.approx(3.0 * np.sin(np.radians(40.0)), rel=0.02)


def test_coriolis_from_latitude():
    x, y = BOHAI.to_plane(np.array([120.0, 121.0]), np.array([38.0, 40.0]))
    f = BOHAI.coriolis(x, y)
    np.testing.assert_allclose(f, 2 * EARTH_ROTATION_RATE * np.sin(np.radians([38.0, 40.0])))


def test_user_crs_utm():
    utm = MapProjection(crs="EPSG:32651")
    x, y = utm.to_plane(121.0, 40.0)
    lon, lat = utm.to_lonlat(x, y)
    assert lon == pytest.approx(121.0) and lat == pytest.approx(40.0)
    assert "crs_wkt" in utm.cf_grid_mapping()


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({}, "lon_0 and lat_0"),
        ({"lon_0": 121.0, "lat_0": 95.0}, "lat_0"),
        ({"crs": "EPSG:4326"}, "geographic"),
        ({"crs": "not a crs"}, "not a coordinate system"),
    ],
)
def test_bad_projection_is_named(kwargs, message):
    with pytest.raises(InputError, match=message):
        MapProjection(**kwargs)

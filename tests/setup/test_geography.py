"""Coastlines and islands from GeoJSON and shapefiles become walls and open boundaries."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import numpy as np
import pytest
import shapefile
from shapely.geometry import Point, Polygon

from floedem.errors import InputError
from floedem.setup.geography import Coastline, default_tolerance
from floedem.setup.projection import MapProjection

PROJECTION = MapProjection(lon_0=120.0, lat_0=39.0)
ISLAND = [(119.9, 38.9), (120.1, 38.9), (120.1, 39.1), (119.9, 39.1)]  # lon, lat
COAST = [(119.5, 39.5), (120.0, 39.6), (120.5, 39.5)]
OPEN = [(120.6, 38.5), (120.6, 39.5)]


def write_geojson(path: Path, features: list[tuple[str, list, dict]]) -> Path:
    """A FeatureCollection of (geometry type, coordinates, properties)."""
    data = {
        "type": "FeatureCollection",
        "features": [
            {"type": "Feature", "geometry": {"type": kind, "coordinates": coords}, "properties": p}
            for kind, coords, p in features
        ],
    }
    path.write_text(json.dumps(data))
    return path


def closed(ring: list) -> list:
    return [list(p) for p in ring] + [list(ring[0])]


def ring_degrees(walls_segments: np.ndarray) -> Counter:
    """How many segments end at each (rounded) point."""
    ends = np.vstack([walls_segments[:, :2], walls_segments[:, 2:]])
    return Counter(map(tuple, np.round(ends, 6)))


def test_geojson_island_becomes_a_closed_ring_at_the_projected_corners(tmp_path) -> None:
    path = write_geojson(tmp_path / "coast.geojson", [("Polygon", [closed(ISLAND)], {})])
    walls = Coastline.from_file(path, PROJECTION).walls()
    assert walls.count == len(ISLAND)
    degree = ring_degrees(walls.segments)
    assert len(degree) == len(ISLAND) and set(degree.values()) == {2}  # a closed ring
    x, y = PROJECTION.to_plane(*np.array(ISLAND).T)
    corners = {tuple(p) for p in np.round(np.column_stack([x, y]), 6)}
    assert set(degree) == corners
    # and back: the wall ends are the file's lon/lat
    lon, lat = PROJECTION.to_lonlat(walls.segments[:, 0], walls.segments[:, 1])
    got = sorted(zip(np.round(lon, 9), np.round(lat, 9), strict=True))
    assert got == sorted((round(a, 9), round(b, 9)) for a, b in ISLAND)


def test_geojson_lines_and_open_boundary_flag(tmp_path) -> None:
    path = write_geojson(
        tmp_path / "coast.json",
        [
            ("MultiPolygon", [[closed(ISLAND)]], {"name": "island"}),
            ("LineString", COAST, {}),
            ("LineString", OPEN, {"boundary": "Open"}),
        ],
    )
    coast = Coastline.from_file(path, PROJECTION)
    assert coast.walls().count == len(ISLAND) + len(COAST) - 1
    (boundary,) = coast.open_boundaries()
    row = boundary.as_row()
    # the line runs north; the outside is on its right, to the east
    assert row[4] > 0.99 and abs(row[5]) < 0.05
    x, y = PROJECTION.to_plane(*np.array(OPEN).T)
    np.testing.assert_allclose(row[:4], [x[0], y[0], x[1], y[1]])


def test_shapefile_polygon_with_a_lake_and_a_polyline(tmp_path) -> None:
    """Plane metres (no projection): outer ring, lake (hole) and a coast line are all walls."""
    base = tmp_path / "land"
    outer = [(0, 0), (0, 10e3), (10e3, 10e3), (10e3, 0), (0, 0)]  # clockwise: shapefile outer
    lake = [(4e3, 4e3), (6e3, 4e3), (6e3, 6e3), (4e3, 6e3), (4e3, 4e3)]  # counter-clockwise
    with shapefile.Writer(str(base), shapeType=shapefile.POLYGON) as w:
        w.field("name", "C")
        w.poly([outer, lake])
        w.record("land")
    with shapefile.Writer(str(tmp_path / "line"), shapeType=shapefile.POLYLINE) as w:
        w.field("boundary", "C")
        w.line([[(20e3, 0), (20e3, 5e3), (25e3, 5e3)]])
        w.record("wall")
    coast = Coastline.from_file(base.with_suffix(".shp"))
    assert coast.land.area == pytest.approx(100e6 - 4e6)
    assert coast.walls().count == 8
    assert not coast.on_land([5e3], [5e3])[0] and coast.on_land([1e3], [1e3])[0]
    line = Coastline.from_file(tmp_path / "line.shp")
    assert line.walls().count == 2 and not line.open_boundaries()


def test_simplification_keeps_the_shape_and_drops_specks(tmp_path, rng) -> None:
    """A circle of radius 5 km with 20 m noise, simplified at 200 m: few segments, same shape."""
    theta = np.linspace(0, 2 * np.pi, 2000, endpoint=False)
    r = 5e3 + rng.uniform(-20.0, 20.0, theta.size)
    island = np.column_stack([r * np.cos(theta), r * np.sin(theta)])
    speck = [(9e3, 9e3), (9.1e3, 9e3), (9.1e3, 9.1e3)]  # 5000 m^2 < 200^2 m^2
    path = write_geojson(
        tmp_path / "c.geojson",
        [("Polygon", [closed(island.tolist())], {}), ("Polygon", [closed(speck)], {})],
    )
    full = Coastline.from_file(path)
    assert full.walls().count == 2000 + 3
    tolerance = 200.0
    simple = Coastline.from_file(path, tolerance=tolerance)
    seg = simple.walls().segments
    assert 8 < len(seg) < 200
    # every simplified corner is within tolerance of the original outline, and vice versa
    original = Polygon(island).exterior
    assert max(original.distance(Point(p)) for p in seg[:, :2]) <= tolerance
    assert original.hausdorff_distance(simple.land.geoms[0].exterior) <= tolerance + 20.0
    assert not simple.on_land([9.05e3], [9.01e3])[0]  # the speck is gone
    assert default_tolerance(1000.0) == 250.0


def test_sea_polygon_and_box_boundaries() -> None:
    """A 10 x 10 km box; land fills its west 3 km; east side open, the rest walls."""
    land = Polygon([(-5e3, -5e3), (3e3, -5e3), (3e3, 15e3), (-5e3, 15e3)])
    coast = Coastline(land)
    domain = (0.0, 0.0, 10e3, 10e3)
    assert coast.sea_polygon(domain).area == pytest.approx(70e6)
    x = np.array([1e3, 5e3, 11e3])
    assert list(coast.contains(x, np.full(3, 5e3), domain)) == [False, True, False]
    walls, opens = coast.boundaries(domain, open_sides=("east",))
    rows = np.array([b.as_row() for b in opens])
    assert np.allclose(rows[:, [0, 2]], 10e3) and np.allclose(rows[:, 4:], [1.0, 0.0])
    assert np.hypot(rows[:, 2] - rows[:, 0], rows[:, 3] - rows[:, 1]).sum() == pytest.approx(10e3)
    seg = walls.segments
    length = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
    # south and north at sea (7 km each) are walls, plus the clipped land ring (3+10+3+10 km)
    assert length.sum() == pytest.approx(2 * 7e3 + 26e3)
    # the coast itself (x = 3 km) is a wall
    assert np.any(np.isclose(seg[:, 0], 3e3) & np.isclose(seg[:, 2], 3e3))


def test_errors_name_the_file_and_what_is_allowed(tmp_path) -> None:
    with pytest.raises(InputError, match="does not exist"):
        Coastline.from_file(tmp_path / "missing.geojson")
    (tmp_path / "c.xyz").write_text("x")
    with pytest.raises(InputError, match="allowed '\\.geojson'"):
        Coastline.from_file(tmp_path / "c.xyz")
    (tmp_path / "bad.geojson").write_text("{not json")
    with pytest.raises(InputError, match="not readable as GeoJSON"):
        Coastline.from_file(tmp_path / "bad.geojson")
    metres = write_geojson(
        tmp_path / "m.geojson", [("Polygon", [closed([(0, 0), (5e3, 0), (0, 5e3)])], {})]
    )
    with pytest.raises(InputError, match="latitude"):
        Coastline.from_file(metres, PROJECTION)
    points = write_geojson(tmp_path / "p.geojson", [("Point", [0, 0], {})])
    with pytest.raises(InputError, match="no Polygon"):
        Coastline.from_file(points)


# ---------------------------------------------------------------------- invalid polygons --
BOWTIE = [(119.9, 38.9), (120.1, 39.1), (120.1, 38.9), (119.9, 39.1)]  # crosses at 120.0, 39.0


def test_a_self_intersecting_polygon_is_refused_naming_feature_and_place(tmp_path) -> None:
    path = write_geojson(
        tmp_path / "bowtie.geojson",
        [
            ("LineString", COAST, {}),
            ("Polygon", [closed(BOWTIE)], {"name": "Bow island"}),
        ],
    )
    with pytest.raises(
        InputError,
        match=r"coastline file '.*bowtie\.geojson', feature 1 \('Bow island'\): invalid land "
        r"polygon \(Self-intersection\[120 39\]\).*repair_coastline = true",
    ):
        Coastline.from_file(path, PROJECTION)


def test_repair_is_asked_for_and_gives_shapelys_valid_shape(tmp_path) -> None:
    path = write_geojson(tmp_path / "bowtie.geojson", [("Polygon", [closed(BOWTIE)], {})])
    coast = Coastline.from_file(path, PROJECTION, repair=True)
    assert coast.land.is_valid and len(coast.land.geoms) == 2  # the two triangles of the bow
    x, y = PROJECTION.to_plane(120.0, 39.0)
    triangle = PROJECTION.to_plane(np.array([119.9, 120.0, 119.9]), np.array([38.9, 39.0, 39.1]))
    expected = 2 * Polygon(np.column_stack(triangle)).area
    assert coast.land.area == pytest.approx(expected, rel=1e-9)
    assert not coast.on_land(np.array([x]), np.array([y + 5e3]))[0]  # above the crossing: sea


def test_a_hole_outside_its_shell_is_refused_not_made_an_island(tmp_path) -> None:
    """make_valid would turn the lake into land of its own: ice on an island nobody drew."""
    shell = [(0.0, 0.0), (10e3, 0.0), (10e3, 10e3), (0.0, 10e3)]
    lake = [(20e3, 0.0), (25e3, 0.0), (25e3, 5e3), (20e3, 5e3)]
    path = write_geojson(
        tmp_path / "lake.geojson", [("Polygon", [closed(shell), closed(lake)], {})]
    )
    with pytest.raises(InputError, match=r"feature 0: invalid land polygon \(Hole lies outside"):
        Coastline.from_file(path)
    with pytest.raises(InputError, match=r"coastline land \(plane m\): invalid land polygon"):
        Coastline(Polygon(shell, [lake]))
    assert Coastline(Polygon(shell, [lake]), repair=True).land.is_valid


def test_overlapping_valid_polygons_are_merged_not_refused(tmp_path) -> None:
    a = [(0.0, 0.0), (10e3, 0.0), (10e3, 10e3), (0.0, 10e3)]
    b = [(5e3, 5e3), (15e3, 5e3), (15e3, 15e3), (5e3, 15e3)]
    path = write_geojson(
        tmp_path / "two.geojson", [("Polygon", [closed(a)], {}), ("Polygon", [closed(b)], {})]
    )
    coast = Coastline.from_file(path)
    assert coast.land.area == pytest.approx(175e6)

"""Coastlines from several files and layers (pyogrio), clipped out of a global layer, and ice
kept out of islands."""

from __future__ import annotations

import json

import numpy as np
import pyogrio.raw
import pytest
import shapely
from shapely.geometry import LineString, Point, Polygon, box

from floedem.boundaries import Walls
from floedem.errors import InputError
from floedem.setup.geography import Coastline, CoastWalls
from floedem.setup.initial_ice import ice_in_polygon
from floedem.setup.projection import MapProjection

PROJECTION = MapProjection(lon_0=120.0, lat_0=39.0)
ISLAND = Polygon([(119.9, 38.9), (120.1, 38.9), (120.1, 39.1), (119.9, 39.1)])
SHORE = Polygon([(119.0, 39.5), (121.0, 39.5), (121.0, 40.0), (119.0, 40.0)])
OPEN = LineString([(120.8, 38.5), (120.8, 39.5)])


def write_layer(path, geometries, layer, properties=None, crs="EPSG:4326"):
    """One layer of a vector file (GeoPackage, shapefile, ...) written with pyogrio."""
    properties = properties or {}
    names = list(properties)
    columns = [np.asarray(properties[n], dtype=object) for n in names]
    kinds = {g.geom_type for g in geometries}
    pyogrio.raw.write(
        str(path), shapely.to_wkb(np.asarray(geometries, dtype=object)), columns, names,
        layer=layer, geometry_type="Unknown" if len(kinds) > 1 else kinds.pop(),
        crs=crs, append=path.exists() and path.suffix == ".gpkg",
    )  # fmt: skip
    return path


def test_layers_of_a_geopackage_by_name_and_by_table(tmp_path) -> None:
    gpkg = tmp_path / "coast.gpkg"
    write_layer(gpkg, [ISLAND, SHORE], "land", {"name": ["island", "shore"]})
    write_layer(gpkg, [OPEN], "sea")
    coast = Coastline.from_file(
        [f"{gpkg}:land", {"file": str(gpkg), "layer": "sea", "open": True}], PROJECTION
    )
    assert len(coast.land.geoms) == 2
    assert len(coast.open_lines) == 1
    x, y = PROJECTION.to_plane(np.array([120.0, 120.0, 120.5]), np.array([39.0, 39.7, 39.0]))
    np.testing.assert_array_equal(coast.on_land(x, y), [True, True, False])
    with pytest.raises(InputError, match=r"no layer 'coast'; its layers are: land, sea"):
        Coastline.from_file(f"{gpkg}:coast", PROJECTION)
    with pytest.raises(InputError, match=r"has 2 layers \(land, sea\); name the one"):
        Coastline.from_file(gpkg, PROJECTION)


def test_a_shapefile_and_a_geojson_together(tmp_path) -> None:
    write_layer(tmp_path / "land.shp", [ISLAND, SHORE], "land")
    (tmp_path / "open.geojson").write_text(
        json.dumps({
            "type": "Feature", "properties": {"boundary": "open"},
            "geometry": shapely.geometry.mapping(OPEN),
        })
    )  # fmt: skip
    coast = Coastline.from_file([tmp_path / "land.shp", tmp_path / "open.geojson"], PROJECTION)
    assert len(coast.land.geoms) == 2 and len(coast.open_lines) == 1
    expected = shapely.transform(ISLAND, lambda xy: np.column_stack(PROJECTION.to_plane(*xy.T)))
    assert coast.land.geoms[0].symmetric_difference(expected).area < 1e-6 * expected.area or (
        coast.land.geoms[1].symmetric_difference(expected).area < 1e-6 * expected.area
    )


def test_a_layer_in_a_projected_crs_is_turned_into_lon_lat(tmp_path) -> None:
    utm = MapProjection(crs="EPSG:32651")
    island_utm = shapely.transform(ISLAND, lambda xy: np.column_stack(utm.to_plane(*xy.T)))
    write_layer(tmp_path / "utm.gpkg", [island_utm], "land", crs="EPSG:32651")
    coast = Coastline.from_file(tmp_path / "utm.gpkg", PROJECTION)
    direct = Coastline.from_file(write_layer(tmp_path / "ll.gpkg", [ISLAND], "land"), PROJECTION)
    assert coast.land.symmetric_difference(direct.land).area < 1e-4 * direct.land.area


def global_layer(path):
    """A global-ish land layer: a band of continent with a bay, a polar cap, a tiny island."""
    bay = box(118.0, 30.0, 122.0, 39.8)  # open to the south
    continent = box(60.0, 20.0, 160.0, 70.0).difference(bay)
    polar = box(-180.0, -90.0, 180.0, -60.0)
    island = Point(120.0, 39.0).buffer(0.1)
    far = Point(-60.0, 10.0).buffer(2.0)
    names = {"name": ["continent", "polar", "island", "far"]}
    return write_layer(path, [continent, polar, island, far], "land", names)


def test_a_sea_is_cut_out_of_a_global_layer(tmp_path) -> None:
    path = global_layer(tmp_path / "world.gpkg")
    clip = (117.0, 36.0, 123.0, 40.0)  # the bay's mouth is open to the south
    coast = Coastline.from_file(path, PROJECTION, clip=clip)
    lon, lat = PROJECTION.to_lonlat(*shapely.get_coordinates(coast.land).T)
    assert lon.min() >= clip[0] - 1e-9 and lat.max() <= clip[3] + 1e-9
    assert len(coast.land.geoms) == 2  # the continent around the bay, and the island
    # the continent cut by the box ends in walls along the box; the island is a ring of walls
    x, y = PROJECTION.to_plane(np.array([117.5, 120.0, 120.0]), np.array([39.0, 39.0, 38.5]))
    np.testing.assert_array_equal(coast.on_land(x, y), [True, True, False])
    # the sea sides of the box are open, with the outside on their right (the south side)
    opens = coast.open_boundaries()
    assert opens
    starts = np.array([o.start for o in opens])
    _, lat = PROJECTION.to_lonlat(*starts.T)
    assert (lat < 36.0 + 1e-6).all()
    outward = np.array([o.outward for o in opens])
    assert (outward[:, 1] < 0).all()
    closed = Coastline.from_file(path, PROJECTION, clip=clip, clip_sides="none")
    assert not closed.open_lines
    with pytest.raises(InputError, match=r"clip: .*lon_min < lon_max"):
        Coastline.from_file(path, PROJECTION, clip=(123.0, 36.0, 117.0, 40.0))


def test_clip_and_simplification_together(tmp_path) -> None:
    path = global_layer(tmp_path / "world.gpkg")
    clip = (117.0, 36.0, 123.0, 40.0)
    fine = Coastline.from_file(path, PROJECTION, clip=clip)
    coarse = Coastline.from_file(path, PROJECTION, clip=clip, tolerance=2000.0)
    assert coarse.walls().count < fine.walls().count
    # the island (r = 0.1 deg, about 10 km) is kept; at 20 km it is below tolerance^2
    assert len(coarse.land.geoms) == 2
    assert len(Coastline.from_file(path, PROJECTION, clip=clip, tolerance=20e3).land.geoms) == 1


# ------------------------------------------------------------------------------- islands --
D = 1000.0
AREA = box(0.0, 0.0, 40e3, 30e3)
ROCK = Point(20e3, 15e3).buffer(5e3)


def trapped(state) -> int:
    return int(shapely.contains_xy(ROCK, *state.position.T).sum())


def test_the_lattice_would_reach_into_the_island() -> None:
    """Without land, the lattice has places inside the island farther than D/2 from its ring."""
    state = ice_in_polygon(AREA, D, 0.8, 0.3)
    inner = ROCK.buffer(-0.5 * D)
    assert shapely.contains_xy(inner, *state.position.T).sum() > 30


def test_no_ice_inside_an_island_from_coastline_walls() -> None:
    walls = Coastline(ROCK).walls()
    assert isinstance(walls, CoastWalls)
    state = ice_in_polygon(AREA, D, 0.8, 0.3, walls=walls)
    assert trapped(state) == 0
    sea = AREA.difference(ROCK)
    assert abs(state.size - sea.area / D**2) < sea.boundary.length / D


def test_no_ice_inside_an_island_drawn_as_bare_walls() -> None:
    ring = np.asarray(ROCK.exterior.coords)[:-1]
    walls = Walls().add_polygon(ring)
    state = ice_in_polygon(AREA, D, 0.8, 0.3, walls=walls)
    assert trapped(state) == 0
    # inside a box of walls with the island in it, the sea still gets its ice
    boxed = Walls().add_polygon([(-1e3, -1e3), (41e3, -1e3), (41e3, 31e3), (-1e3, 31e3)])
    boxed.add_polygon(ring)
    state = ice_in_polygon(AREA, D, 0.8, 0.3, walls=boxed)
    assert trapped(state) == 0 and state.size > 900

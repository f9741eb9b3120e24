"""Coastlines, islands and open-sea boundaries from GeoJSON or shapefiles. Units: m, degrees.

A :class:`Coastline` holds, in the model plane (m):

- ``land``: land polygons (continents, islands) as one shapely (Multi)Polygon; every ring of
  it (outer rings and holes) becomes a closed chain of wall segments;
- ``lines``: coastlines given as lines (LineString features), walls too;
- ``open_lines``: lines flagged as open sea, through which particles leave the model.

Files are GeoJSON (``.geojson``/``.json``) or ESRI shapefiles (``.shp``, read with pyshp), in
longitude/latitude (degrees) when a :class:`floedem.setup.projection.MapProjection` is given, or
already in plane metres when it is not. A feature is an open-sea boundary when its property
``boundary`` is ``"open"``; walking along it, the model's sea is on the left and the outside
(where particles go) on the right.

Land polygons must be valid (no self-intersection, holes inside their shells, ...): an invalid one
is refused, naming the feature and, from shapely's ``explain_validity``, what is wrong and where,
unless repair is asked for (``Coastline.from_file(..., repair=True)``; the Bohai scenario's
``domain.repair_coastline``), which applies ``shapely.make_valid``. Repair guesses the intended
shape: a self-intersecting ring becomes several pieces, which may not be the coast you meant.

Coastlines are usually far more detailed than the particles can feel: :meth:`Coastline.simplified`
(or the ``tolerance`` argument of :meth:`Coastline.from_file`) simplifies them with a tolerance
in metres (Douglas-Peucker, topology kept) and drops land pieces smaller than tolerance^2 in
area. :func:`default_tolerance` is a quarter of the particle diameter.

Example::

    from floedem.setup.geography import Coastline
    from floedem.setup.projection import MapProjection

    projection = MapProjection(lon_0=120.5, lat_0=39.0)
    coast = Coastline.from_file("bohai.geojson", projection, tolerance=250.0)
    box = (-150e3, -200e3, 150e3, 200e3)                 # x_min, y_min, x_max, y_max (m)
    walls, open_boundaries = coast.boundaries(box, open_sides=("east",))
    at_sea = coast.contains(x, y)                        # True where (x, y) is sea in the box
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import shapely
from shapely.geometry import LineString, MultiLineString, MultiPolygon, Polygon, box, shape
from shapely.geometry.base import BaseGeometry
from shapely.validation import explain_validity

from floedem.boundaries import OpenBoundary, Walls
from floedem.errors import InputError
from floedem.setup.projection import MapProjection

OPEN_PROPERTY = "boundary"
"""Feature property that flags an open-sea boundary ..."""
OPEN_VALUE = "open"
"""... when it has this value (case-insensitive)."""

TOLERANCE_FRACTION = 0.25
"""Default simplification tolerance as a fraction of the particle diameter."""

MIN_SEGMENT_FRACTION = 1e-9
"""Segments shorter than this fraction of the coastline's extent are dropped (repeated points)."""

BOX_SIDES = ("south", "east", "north", "west")
"""Names of a domain box's sides, in the order of its counter-clockwise outline."""

_OUTWARD = {"south": (0.0, -1.0), "east": (1.0, 0.0), "north": (0.0, 1.0), "west": (-1.0, 0.0)}

Box = tuple[float, float, float, float]
"""A domain box (x_min, y_min, x_max, y_max) in m."""


def default_tolerance(diameter: float) -> float:
    """Default simplification tolerance (m) for particles of this diameter (m)."""
    return TOLERANCE_FRACTION * float(diameter)


def _check_lonlat(geom: BaseGeometry, path: Path) -> None:
    """Raise if a geometry meant to be in lon/lat has coordinates outside the allowed range."""
    xy = shapely.get_coordinates(geom)
    if xy.size and (
        (np.abs(xy[:, 1]) > 90.0).any() or (xy[:, 0] < -180.0).any() or (xy[:, 0] > 360.0).any()
    ):
        raise InputError(
            f"coastline file {str(path)!r}: coordinates outside longitude [-180, 360], latitude "
            "[-90, 90]; with a projection the file must be in degrees (give projection=None "
            "for a file already in plane metres)"
        )


def _to_plane(geom: BaseGeometry, projection: MapProjection | None) -> BaseGeometry:
    """The geometry with its lon/lat (degrees) projected to plane x, y (m)."""
    if projection is None:
        return geom

    def forward(xy: np.ndarray) -> np.ndarray:
        x, y = projection.to_plane(xy[:, 0], xy[:, 1])
        return np.column_stack([x, y])

    return shapely.transform(geom, forward)


def _read_geojson(path: Path) -> list[tuple[int, BaseGeometry, dict]]:
    """(feature number, geometry, properties) of every feature of a GeoJSON file."""
    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"coastline file {str(path)!r}: not readable as GeoJSON ({exc})") from None
    if not isinstance(data, dict) or "type" not in data:
        raise InputError(f"coastline file {str(path)!r}: not a GeoJSON object (no 'type')")
    if data["type"] == "FeatureCollection":
        features = data.get("features", [])
    elif data["type"] == "Feature":
        features = [data]
    else:
        features = [{"type": "Feature", "geometry": data, "properties": {}}]
    out = []
    for k, feature in enumerate(features):
        geometry = feature.get("geometry")
        if geometry is None:
            continue
        try:
            geom = shape(geometry)
        except (ValueError, TypeError, AttributeError, KeyError) as exc:
            raise InputError(
                f"coastline file {str(path)!r}: feature {k}: bad geometry ({exc})"
            ) from None
        out.append((k, geom, dict(feature.get("properties") or {})))
    return out


def _read_shapefile(path: Path) -> list[tuple[int, BaseGeometry, dict]]:
    """(shape number, geometry, attributes) of every shape of an ESRI shapefile."""
    import shapefile

    try:
        with shapefile.Reader(str(path)) as reader:
            records = [
                (k, shape(item.shape.__geo_interface__), item.record.as_dict())
                for k, item in enumerate(reader.iterShapeRecords())
                if item.shape.shapeType != shapefile.NULL
            ]
    except (shapefile.ShapefileException, OSError, ValueError) as exc:
        raise InputError(
            f"coastline file {str(path)!r}: not readable as a shapefile ({exc})"
        ) from None
    return records


def _is_open(properties: dict) -> bool:
    """True if a feature's properties flag it as an open-sea boundary."""
    for key, value in properties.items():
        if str(key).lower() == OPEN_PROPERTY and str(value).strip().lower() == OPEN_VALUE:
            return True
    return False


def _parts(geom: BaseGeometry, kinds: tuple[type, ...]) -> list[BaseGeometry]:
    """The parts of a (multi-part, collection) geometry that are of the given kinds."""
    if isinstance(geom, kinds):
        return [geom]
    if hasattr(geom, "geoms"):
        return [p for g in geom.geoms for p in _parts(g, kinds)]
    return []


def _polygons(geom: BaseGeometry) -> MultiPolygon:
    """The polygon parts of a geometry as one MultiPolygon (empty if none)."""
    parts = [p for p in _parts(geom, (Polygon,)) if not p.is_empty]
    return MultiPolygon(parts)


def valid_polygons(geom: BaseGeometry, repair: bool, where: str) -> list[Polygon]:
    """The polygon parts of ``geom``, each valid.

    An invalid part is an InputError naming ``where`` and what shapely finds wrong
    (``explain_validity``, with the place in the geometry's coordinates), unless ``repair``:
    then it is replaced by the polygons of ``shapely.make_valid``.
    """
    out: list[Polygon] = []
    for polygon in _parts(geom, (Polygon,)):
        if polygon.is_empty:
            continue
        if polygon.is_valid:
            out.append(polygon)
            continue
        if not repair:
            raise InputError(
                f"{where}: invalid land polygon ({explain_validity(polygon)}); fix the "
                "polygon in the file (e.g. QGIS 'Fix geometries'), or let floedem repair it "
                "with shapely.make_valid (repair=True; config domain.repair_coastline = true) "
                "and check the result"
            )
        repaired = shapely.make_valid(polygon)
        out += [p for p in _parts(repaired, (Polygon,)) if not p.is_empty]
    return out


def _feature_name(path: Path, number: int, properties: dict) -> str:
    """A feature of a coastline file, for messages."""
    name = next((v for k, v in properties.items() if str(k).lower() == "name"), None)
    label = f" ({str(name)!r})" if name is not None else ""
    return f"coastline file {str(path)!r}, feature {number}{label}"


def _ring_points(ring) -> np.ndarray:
    """(x, y) of a ring or line (m)."""
    return np.asarray(ring.coords, dtype=np.float64)[:, :2]


def _segments(points: np.ndarray, min_length: float) -> np.ndarray:
    """Rows (x0, y0, x1, y1) joining consecutive points, leaving out the too-short ones."""
    if len(points) < 2:
        return np.zeros((0, 4))
    rows = np.hstack([points[:-1], points[1:]])
    length = np.hypot(rows[:, 2] - rows[:, 0], rows[:, 3] - rows[:, 1])
    return rows[length > min_length]


@dataclass
class Coastline:
    """Land polygons, coastline lines and open-sea lines in the model plane (m).

    Args:
        land: land (continents, islands) as a shapely Polygon or MultiPolygon; its polygons
            may overlap (they are merged) but each must be valid.
        lines: coastlines given as open lines (walls).
        open_lines: open-sea boundaries; the outside is on the right when walking along one.
        repair: make invalid land polygons valid (``shapely.make_valid``) instead of
            refusing them (see :func:`valid_polygons`).
    """

    land: BaseGeometry = field(default_factory=MultiPolygon)
    lines: list[LineString] = field(default_factory=list)
    open_lines: list[LineString] = field(default_factory=list)
    repair: bool = field(default=False, kw_only=True)

    def __post_init__(self) -> None:
        parts = valid_polygons(self.land, self.repair, "coastline land (plane m)")
        land = MultiPolygon(parts)
        self.land = _polygons(shapely.unary_union(parts)) if parts else land
        self.lines = [g for line in self.lines for g in _parts(line, (LineString,))]
        self.open_lines = [g for line in self.open_lines for g in _parts(line, (LineString,))]

    # ---------------------------------------------------------------------------- reading --
    @classmethod
    def from_file(
        cls,
        path: str | Path,
        projection: MapProjection | None = None,
        *,
        tolerance: float | None = None,
        repair: bool = False,
    ) -> Coastline:
        """Read land polygons and lines from a GeoJSON file or a shapefile.

        Args:
            path: ``.geojson``/``.json`` or ``.shp`` file.
            projection: the file is in lon/lat (degrees) and is projected with it; None if the
                file is in plane metres already.
            tolerance: simplify with this tolerance (m) (see :meth:`simplified`); None keeps
                every point.
            repair: make invalid (e.g. self-intersecting) land polygons valid with
                ``shapely.make_valid``; False (the default) refuses them, naming the feature
                and the problem (see :func:`valid_polygons`).

        Polygon features are land, LineString features coastlines (walls), and features whose
        property ``boundary`` is ``"open"`` open-sea boundaries. Points are ignored.
        """
        path = Path(path)
        if not path.is_file():
            raise InputError(f"coastline file {str(path)!r} does not exist")
        if path.suffix.lower() == ".shp":
            features = _read_shapefile(path)
        elif path.suffix.lower() in (".geojson", ".json"):
            features = _read_geojson(path)
        else:
            raise InputError(
                f"coastline file {str(path)!r}: unknown format {path.suffix!r}; allowed "
                "'.geojson', '.json' (GeoJSON) or '.shp' (shapefile)"
            )
        land: list[BaseGeometry] = []
        lines: list[LineString] = []
        open_lines: list[LineString] = []
        for number, geom, properties in features:
            if projection is not None:
                _check_lonlat(geom, path)
            line_parts = _parts(_to_plane(geom, projection), (LineString,))
            if _is_open(properties):
                open_lines += line_parts
                continue
            where = _feature_name(path, number, properties)
            for polygon in valid_polygons(geom, repair, where):
                land += _parts(_to_plane(polygon, projection), (Polygon,))
            lines += line_parts
        if not land and not lines and not open_lines:
            raise InputError(
                f"coastline file {str(path)!r}: no Polygon, MultiPolygon or LineString feature"
            )
        coast = cls(
            MultiPolygon(land) if land else MultiPolygon(), lines, open_lines, repair=repair
        )
        return coast if tolerance is None else coast.simplified(tolerance)

    # ------------------------------------------------------------------------ operations --
    def simplified(self, tolerance: float) -> Coastline:
        """A copy simplified with ``tolerance`` (m), without land pieces below tolerance^2 area."""
        if not (math.isfinite(tolerance) and tolerance >= 0):
            raise InputError(f"coastline tolerance: {tolerance!r}; must be a length >= 0 m")
        if tolerance == 0:
            return Coastline(self.land, list(self.lines), list(self.open_lines))
        land = [
            p
            for p in _parts(
                shapely.simplify(self.land, tolerance, preserve_topology=True), (Polygon,)
            )
            if p.area >= tolerance**2
        ]
        lines = [shapely.simplify(line, tolerance) for line in self.lines]
        lines = [line for line in lines if line.length > tolerance]
        return Coastline(MultiPolygon(land), lines, list(self.open_lines))

    def bounds(self) -> Box:
        """Bounding box (x_min, y_min, x_max, y_max) of land, lines and open lines (m)."""
        everything = shapely.GeometryCollection([self.land, *self.lines, *self.open_lines])
        if everything.is_empty:
            raise InputError("coastline: empty (no land, lines or open lines)")
        return tuple(float(v) for v in everything.bounds)  # type: ignore[return-value]

    def _domain(self, domain: Box | Polygon | None) -> Polygon:
        if domain is None:
            return box(*self.bounds())
        if isinstance(domain, Polygon):
            return domain
        x0, y0, x1, y1 = (float(v) for v in domain)
        if not (x1 > x0 and y1 > y0):
            raise InputError(
                f"domain box: {tuple(domain)!r}; expected (x_min, y_min, x_max, y_max) in m with "
                "x_max > x_min and y_max > y_min"
            )
        return box(x0, y0, x1, y1)

    def sea_polygon(self, domain: Box | Polygon | None = None) -> BaseGeometry:
        """The sea: ``domain`` (a box or polygon in m; default the coastline's box) minus land."""
        return self._domain(domain).difference(self.land)

    def contains(self, x: np.ndarray, y: np.ndarray, domain: Box | Polygon | None = None):
        """True where the points (x, y) (m) are at sea: inside ``domain`` and not on land."""
        sea = self.sea_polygon(domain)
        shapely.prepare(sea)
        return shapely.contains_xy(sea, np.asarray(x, float), np.asarray(y, float))

    def on_land(self, x: np.ndarray, y: np.ndarray):
        """True where the points (x, y) (m) are on land (inside a land polygon or on its edge)."""
        land = self.land
        shapely.prepare(land)
        return shapely.intersects_xy(land, np.asarray(x, float), np.asarray(y, float))

    def _min_length(self) -> float:
        try:
            x0, y0, x1, y1 = self.bounds()
        except InputError:
            return 0.0
        return MIN_SEGMENT_FRACTION * max(x1 - x0, y1 - y0, 1.0)

    def walls(self, domain: Box | Polygon | None = None) -> Walls:
        """Wall segments: every ring of the land (clipped to ``domain`` if given) and the lines.

        Each land ring is a closed chain of segments (islands become closed rings).
        """
        land = (
            self.land if domain is None else _polygons(self.land.intersection(self._domain(domain)))
        )
        lines: Iterable[LineString] = self.lines
        if domain is not None:
            region = self._domain(domain)
            lines = [
                p for line in self.lines for p in _parts(line.intersection(region), (LineString,))
            ]
        min_length = self._min_length()
        rows = [np.zeros((0, 4))]
        for polygon in land.geoms:
            for ring in (polygon.exterior, *polygon.interiors):
                rows.append(_segments(_ring_points(ring), min_length))
        for line in lines:
            rows.append(_segments(_ring_points(line), min_length))
        return Walls(np.vstack(rows))

    def open_boundaries(self) -> list[OpenBoundary]:
        """One open boundary per segment of the open lines, outward to the right of each line."""
        out = []
        for line in self.open_lines:
            for x0, y0, x1, y1 in _segments(_ring_points(line), self._min_length()):
                out.append(OpenBoundary((x0, y0), (x1, y1), outward=(y1 - y0, x0 - x1)))
        return out

    def boundaries(
        self, domain: Box, open_sides: Sequence[str] = BOX_SIDES
    ) -> tuple[Walls, list[OpenBoundary]]:
        """Walls and open boundaries of a model in the box ``domain`` (m).

        The land inside the box and the lines give walls; the parts of the box's sides that
        are at sea are open boundaries on the ``open_sides`` (of "south", "east", "north",
        "west") and walls on the others; the open lines of the file are open boundaries too.
        """
        unknown = [s for s in open_sides if s not in BOX_SIDES]
        if unknown:
            raise InputError(f"open_sides: {unknown!r}; allowed {list(BOX_SIDES)}")
        region = self._domain(domain)
        walls = self.walls(region)
        x0, y0, x1, y1 = region.bounds
        corners = [(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)]
        opens = self.open_boundaries()
        extra = []
        for side, a, b in zip(BOX_SIDES, corners[:-1], corners[1:], strict=True):
            at_sea = LineString([a, b]).difference(self.land)
            for piece in _parts(at_sea, (LineString,)):
                pts = _ring_points(piece)
                if side in open_sides:
                    for row in _segments(pts, self._min_length()):
                        opens.append(OpenBoundary(tuple(row[:2]), tuple(row[2:]), _OUTWARD[side]))
                else:
                    extra.append(_segments(pts, self._min_length()))
        if extra:
            walls = Walls(np.vstack([walls.segments, *extra]))
        return walls, opens

    def wall_lines(self, domain: Box | Polygon | None = None) -> MultiLineString:
        """The walls as one shapely MultiLineString (m), e.g. for distances or plots."""
        seg = self.walls(domain).segments
        return MultiLineString([[(r[0], r[1]), (r[2], r[3])] for r in seg])

"""Coastlines, islands and open-sea boundaries from vector files. Units: m, degrees.

A :class:`Coastline` holds, in the model plane (m):

- ``land``: land polygons (continents, islands) as one shapely (Multi)Polygon; every ring of
  it (outer rings and holes) becomes a closed chain of wall segments;
- ``lines``: coastlines given as lines (LineString features), walls too;
- ``open_lines``: lines flagged as open sea, through which particles leave the model.

Files are GeoJSON (``.geojson``/``.json``, read directly) or any vector format GDAL reads,
through pyogrio (shapefiles, GeoPackages, FlatGeobuf, ..., a folder of shapefiles), one layer
or several (:class:`CoastSource`: ``"file.gpkg:layer"`` or ``{"file": ..., "layer": ...}``),
several files at once (a list), in longitude/latitude (degrees; a layer in another CRS is
turned into lon/lat) when a :class:`floedem.setup.projection.MapProjection` is given, or
already in plane metres when it is not. A feature is an open-sea boundary when its property
``boundary`` is ``"open"`` (or its source is marked ``open``); walking along it, the model's
sea is on the left and the outside (where particles go) on the right. ``clip`` cuts a lon/lat
box out of a global layer; the box's sides at sea become open boundaries.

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
from collections.abc import Iterable, Mapping, Sequence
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

CLIP_EDGE_POINTS = 64
"""Points per side of a lon/lat clip box's open boundary (its sides are curves in the plane)."""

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


VECTOR_FORMATS = {
    ".shp": "a shapefile",
    ".gpkg": "a GeoPackage",
    ".fgb": "a FlatGeobuf file",
    ".gml": "GML",
    ".kml": "KML",
    ".sqlite": "an SQLite/SpatiaLite file",
    ".gdb": "a FileGDB",
    ".zip": "a zipped vector file",
}
"""Vector formats read with pyogrio (GDAL/OGR), by file suffix; GeoJSON is read directly."""

GEOJSON_SUFFIXES = (".geojson", ".json")

LONLAT = "EPSG:4326"


def _to_lonlat(geometries: np.ndarray, crs: str | None, path: Path) -> np.ndarray:
    """Geometries of a layer in ``crs`` (None: taken as lon/lat) as lon/lat (degrees)."""
    if crs is None:
        return geometries
    import pyproj

    try:
        source = pyproj.CRS.from_user_input(crs)
    except pyproj.exceptions.CRSError as exc:
        raise InputError(
            f"coastline file {str(path)!r}: its CRS is not understood ({exc})"
        ) from None
    if source.equals(pyproj.CRS.from_user_input(LONLAT), ignore_axis_order=True):
        return geometries
    to_lonlat = pyproj.Transformer.from_crs(source, LONLAT, always_xy=True)

    def transform(xy: np.ndarray) -> np.ndarray:
        return np.column_stack(to_lonlat.transform(xy[:, 0], xy[:, 1]))

    return shapely.transform(geometries, transform)


def _read_ogr(
    path: Path, layer: str | None, clip: Box | None, lonlat: bool
) -> list[tuple[int, BaseGeometry, dict]]:
    """(feature number, geometry, attributes) of the features of one layer of a vector file
    read with pyogrio; with ``clip`` (a lon/lat box), only features that reach into it (in lon/lat
    when ``lonlat``)."""
    import pyogrio
    from pyogrio import errors

    kind = VECTOR_FORMATS.get(path.suffix.lower(), "a vector file (GDAL/OGR)")
    try:
        layers = [str(name) for name in pyogrio.list_layers(path)[:, 0]]
        if layer is None and len(layers) > 1:
            raise InputError(
                f"coastline file {str(path)!r} has {len(layers)} layers ({', '.join(layers)}); "
                "name the one(s) to read as 'file:layer' or {file = ..., layer = ...}"
            )
        if layer is not None and layer not in layers:
            raise InputError(
                f"coastline file {str(path)!r}: no layer {layer!r}; its layers are: "
                f"{', '.join(layers)} (name one as 'file:layer' or {{file = ..., layer = ...}})"
            )
        crs = pyogrio.read_info(path, layer=layer).get("crs")
        geographic = crs is None or _is_lonlat(crs)
        bbox = tuple(clip) if clip is not None and lonlat and geographic else None
        meta, _, wkb, values = pyogrio.raw.read(path, layer=layer, bbox=bbox)
    except (errors.DataSourceError, errors.DataLayerError, errors.FieldError,
            errors.GeometryError, errors.FeatureError, OSError) as exc:  # fmt: skip
        raise InputError(f"coastline file {str(path)!r}: not readable as {kind} ({exc})") from None
    geometries = shapely.from_wkb(wkb)
    if lonlat:
        geometries = _to_lonlat(geometries, meta.get("crs"), path)
    names = [str(name) for name in meta["fields"]]
    out = []
    for k, geom in enumerate(geometries):
        if geom is None or geom.is_empty:
            continue
        out.append((k, geom, {name: column[k] for name, column in zip(names, values, strict=True)}))
    return out


def _is_lonlat(crs: str) -> bool:
    """True if ``crs`` is WGS 84 longitude/latitude."""
    import pyproj

    try:
        return pyproj.CRS.from_user_input(crs).equals(LONLAT, ignore_axis_order=True)
    except pyproj.exceptions.CRSError:
        return False


@dataclass(frozen=True)
class CoastSource:
    """One coastline file or layer: ``path``, ``layer`` (None: the file's only layer)
    and whether all its features are open-sea boundaries (``open``)."""

    path: Path
    layer: str | None = None
    open: bool = False

    @classmethod
    def parse(cls, spec: str | Path | Mapping | CoastSource) -> CoastSource:
        """A source from ``"file"``, ``"file.gpkg:layer"`` or a table ``{file = ..., layer =
        ..., open = true}``."""
        if isinstance(spec, CoastSource):
            return spec
        if isinstance(spec, Mapping):
            unknown = sorted(set(spec) - {"file", "layer", "open"})
            if unknown or "file" not in spec:
                raise InputError(
                    f"coastline {dict(spec)!r}: a table needs 'file' and may have 'layer' and "
                    f"'open'" + (f"; unknown key(s) {', '.join(unknown)}" if unknown else "")
                )
            return cls(Path(spec["file"]), spec.get("layer"), bool(spec.get("open", False)))
        text = str(spec)
        head, sep, tail = text.rpartition(":")
        if (
            sep
            and tail
            and not Path(text).exists()
            and Path(head).suffix.lower() in (*VECTOR_FORMATS, *GEOJSON_SUFFIXES)
        ):
            return cls(Path(head), tail)
        return cls(Path(text))

    def read(self, clip: Box | None, lonlat: bool) -> list[tuple[int, BaseGeometry, dict]]:
        """Its features: (feature number, geometry, attributes)."""
        path = self.path
        if not path.exists():
            raise InputError(f"coastline file {str(path)!r} does not exist")
        suffix = path.suffix.lower()
        if suffix in GEOJSON_SUFFIXES and self.layer is None:
            return _read_geojson(path)
        if suffix in VECTOR_FORMATS or suffix in GEOJSON_SUFFIXES or path.is_dir():
            return _read_ogr(path, self.layer, clip, lonlat)
        raise InputError(
            f"coastline file {str(path)!r}: unknown format {path.suffix!r}; allowed "
            f"'.geojson', '.json' (GeoJSON), {', '.join(repr(k) for k in VECTOR_FORMATS)} or a "
            "folder of shapefiles (read with pyogrio)"
        )


def _clip_box(clip) -> Box | None:
    """A clip box checked: (lon_min, lat_min, lon_max, lat_max)."""
    if clip is None:
        return None
    try:
        x0, y0, x1, y1 = (float(v) for v in clip)
    except (TypeError, ValueError):
        raise InputError(
            f"clip: {clip!r}; expected [lon_min, lat_min, lon_max, lat_max] (deg)"
        ) from None
    if not (x1 > x0 and y1 > y0):
        raise InputError(
            f"clip: {tuple(clip)!r}; needs lon_min < lon_max and lat_min < lat_max (deg)"
        )
    return (x0, y0, x1, y1)


def _sorted_features(source, features, projection, repair: bool, clip: Box | None):
    """(land polygons, lines, open lines) of one source's features, valid, in the file's
    coordinates (lon/lat with a projection) and clipped to ``clip``."""
    land: list[BaseGeometry] = []
    lines: list[BaseGeometry] = []
    open_lines: list[BaseGeometry] = []
    for number, geom, properties in features:
        if projection is not None:
            _check_lonlat(geom, source.path)
        if clip is not None:
            geom = shapely.clip_by_rect(geom, *clip)
            if geom.is_empty:
                continue
        line_parts = _parts(geom, (LineString,))
        if source.open or _is_open(properties):
            open_lines += line_parts
            continue
        where = _feature_name(source.path, number, properties)
        for polygon in valid_polygons(geom, repair, where):
            land.append(polygon)
        lines += line_parts
    return land, lines, open_lines


def _open_sides(clip: Box, land: list[BaseGeometry]) -> list[LineString]:
    """The sides of the clip box at sea, as open lines with the box's inside on their left."""
    x0, y0, x1, y1 = clip
    t = np.linspace(0.0, 1.0, CLIP_EDGE_POINTS, endpoint=False)
    ring = np.vstack(
        [np.column_stack([x0 + t * (x1 - x0), np.full_like(t, y0)]),
         np.column_stack([np.full_like(t, x1), y0 + t * (y1 - y0)]),
         np.column_stack([x1 - t * (x1 - x0), np.full_like(t, y1)]),
         np.column_stack([np.full_like(t, x0), y1 - t * (y1 - y0)]), [[x0, y0]]]
    )  # fmt: skip
    sides = LineString(ring)
    if land:
        sides = sides.difference(shapely.unary_union(land))
    inside = box(*clip)
    out = []
    for piece in _parts(shapely.line_merge(sides) if not sides.is_empty else sides, (LineString,)):
        (ax, ay), (bx, by) = piece.coords[0], piece.coords[1]
        left = (0.5 * (ax + bx) - 1e-6 * (by - ay), 0.5 * (ay + by) + 1e-6 * (bx - ax))
        out.append(piece if inside.contains(shapely.Point(left)) else piece.reverse())
    return out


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
class CoastWalls(Walls):
    """Walls made from a coastline, with the ``land`` they bound (plane m), so that what is
    placed between them can be kept off land (:func:`floedem.setup.initial_ice.lattice_at_sea`).
    """

    land: BaseGeometry = field(default_factory=MultiPolygon)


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
        path: str | Path | Sequence | Mapping | CoastSource,
        projection: MapProjection | None = None,
        *,
        tolerance: float | None = None,
        repair: bool = False,
        clip: Box | None = None,
        clip_sides: str = "open",
    ) -> Coastline:
        """Read land polygons and lines from one or several vector files or layers.

        Args:
            path: a file (``.geojson``/``.json``, ``.shp``, ``.gpkg``, ... or a folder of
                shapefiles), ``"file.gpkg:layer"``, a table ``{"file": ..., "layer": ...,
                "open": True}`` (every feature an open-sea line), or a list of these.
            projection: the files are in lon/lat (degrees; a layer with another CRS is turned
                into lon/lat first) and are projected with it; None if in plane metres already.
            tolerance: simplify with this tolerance (m) (see :meth:`simplified`); None keeps
                every point.
            repair: make invalid (e.g. self-intersecting) land polygons valid with
                ``shapely.make_valid``; False (the default) refuses them, naming the feature
                and the problem (see :func:`valid_polygons`).
            clip: keep only what lies in this box (lon_min, lat_min, lon_max, lat_max) (deg;
                plane m without a projection), e.g. a sea cut out of a global GSHHG or Natural
                Earth layer; land cut by the box ends in walls along it.
            clip_sides: "open" (the sides of ``clip`` at sea are open boundaries, the sea
                inside) or "none".

        Polygon features are land, LineString features coastlines (walls), and features whose
        property ``boundary`` is ``"open"`` open-sea boundaries. Points are ignored.
        """
        many = isinstance(path, Sequence) and not isinstance(path, str)
        sources = [CoastSource.parse(p) for p in (path if many else [path])]
        if not sources:
            raise InputError("coastline: no file given")
        clip = _clip_box(clip)
        if clip_sides not in ("open", "none"):
            raise InputError(f"clip_sides: {clip_sides!r}; allowed 'open' or 'none'")
        land: list[BaseGeometry] = []
        lines: list[BaseGeometry] = []
        open_lines: list[BaseGeometry] = []
        for source in sources:
            features = source.read(clip, projection is not None)
            parts = _sorted_features(source, features, projection, repair, clip)
            if not any(parts):
                raise InputError(
                    f"coastline file {str(source.path)!r}: no Polygon, MultiPolygon or "
                    "LineString feature" + (" in the clip box" if clip is not None else "")
                )
            for collected, new in zip((land, lines, open_lines), parts, strict=True):
                collected += new
        if clip is not None and clip_sides == "open":
            open_lines += _open_sides(clip, land)
        plane = [[_to_plane(g, projection) for g in group] for group in (land, lines, open_lines)]
        land_parts = [p for g in plane[0] for p in _parts(g, (Polygon,))]
        line_parts = [[p for g in group for p in _parts(g, (LineString,))] for group in plane[1:]]
        coast = cls(MultiPolygon(land_parts), *line_parts, repair=repair)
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
        return CoastWalls(np.vstack(rows), land=self.land)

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
            walls = CoastWalls(np.vstack([walls.segments, *extra]), land=self.land)
        return walls, opens

    def wall_lines(self, domain: Box | Polygon | None = None) -> MultiLineString:
        """The walls as one shapely MultiLineString (m), e.g. for distances or plots."""
        seg = self.walls(domain).segments
        return MultiLineString([[(r[0], r[1]), (r[2], r[3])] for r in seg])

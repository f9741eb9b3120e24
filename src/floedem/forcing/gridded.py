"""Wind, ocean current and sea-surface height from NetCDF files (reanalysis, ocean models).

Units: m/s for velocities, m for SSH and plane coordinates, degrees for longitude/latitude,
s for model time (seconds after the field's ``origin``). Each file's variables are converted to
these from their own ``units`` attributes (:mod:`floedem.forcing.file_units`, cf-units): a wind
in "km h-1" or an SSH in "cm" is read right, a wind in "K" is refused, and a variable without
units is refused unless its units are declared (``units={'u': ..., 'v': ...}``). Projected x/y
coordinates may be in m or km (their ``units`` say which).

Records are put in time order across the files by :func:`floedem.forcing.records.index_records`:
duplicated times with different data, files whose records interleave, and gaps longer than
``max_gap`` (default 3 median spacings) are refused; duplicates of the same data are dropped.

Files are opened lazily with xarray (no dask): on construction only the coordinates and times
are read and an index of (file, time index) per record is kept; the two records bracketing the
current time are read when the model reaches them, across file boundaries, into a
:class:`RecordWindow` that belongs to the model (the field is never changed). The compiled step
interpolates them bilinearly in space and linearly in time at every particle
(:func:`floedem.forcing.fields.gridded_pair`).

Grids, told apart by the coordinates of the (first) variable (CF conventions):

- **longitude/latitude**: 1-D ``longitude``/``latitude``/``lon``/``lat`` axes (units
  ``degrees_east``/``degrees_north`` or the standard names), as ERA5 and CMEMS regional files;
- **projected**: 1-D x/y axes (``x``/``y``, ``xc``/``yc``, standard names
  ``projection_x/y_coordinate``) in their own units (m, km, "100 km") with a CF
  ``grid_mapping`` variable, read by pyproj (``CRS.from_cf``), as CMEMS Arctic and OSI-SAF's
  polar-stereographic grids. Where the file also has 2-D lat/lon they are checked against the
  mapping: axes in km labelled "m", or a wrong mapping, stop with the distance and the place
  (:mod:`floedem.forcing.grids`, shared with the ice reader). Without a projection, or with
  the model in the mapping's own CRS (every node within SAME_PLANE_TOLERANCE of its plane
  position), the grid is read as a plane grid;
- **curvilinear**: 2-D lat/lon on the data's two horizontal dimensions (NEMO's
  ``nav_lon``/``nav_lat``, CICE's ``TLON``/``TLAT``, by name, standard name or units), no 1-D
  axes or no grid mapping (1-D x/y axes without one, next to 2-D lat/lon, are read as
  curvilinear when there is a projection, as by the ice reader); every node needs its
  position (NaN is refused);
- **plane**: 1-D x/y axes without a grid mapping: the model plane's own coordinates (m, or in
  their units), evenly spaced, mapped affinely.

All but the plane grid need a :class:`~floedem.setup.projection.MapProjection` and go through
a lookup table: once, on a regular plane grid ``lookup_refinement`` times finer than the
source grid (at most MAX_LOOKUP_NODES nodes, coarser for huge domains), each node stores the
fractional source indices (fi, fj) and the plane unit vectors of the file's first and second
vector components there (channels of LOOKUP_CHANNELS). The step interpolates that table
bilinearly, then the data bilinearly in source-index space, and turns the pair (u, v) into
u e1 + v e2. The indices come from plane -> lon/lat -> the axes (lon/lat grids); plane ->
lon/lat -> the file's x/y (pyproj, always x first) -> the axes (projected grids); or the (i, j)
of the nodes interpolated linearly on the Delaunay triangulation of their plane positions
(scipy, curvilinear grids), NaN (outside) beyond the grid: triangles across a concave edge are
not the grid's, and its edge is the polyline through its edge nodes. Points within a lookup
cell of the edge are interpolated from indices extrapolated past it, so coverage is exact.

Vector components (``vectors``): "east_north" are eastward/northward, e1 and e2 the plane
directions of east and north; "grid" are along the file grid's axes: on lon/lat grids the same
as east/north, on projected grids e1, e2 are the plane directions of the file's +x and +y
(central differences through pyproj and the projection, normalised), on curvilinear grids those
of +i and +j (differences of the nodes' plane positions, interpolated at the index). "auto":
east/north on lon/lat grids and x/y on plane grids; on projected and curvilinear grids the CF
standard names decide (``eastward_*``/``northward_*``: east/north; ``x_wind``,
``sea_water_x_velocity``, ``sea_ice_x_displacement``: grid), else along the grid on projected
grids (CMEMS Arctic, OSI-SAF's dX/dY) and east/north on curvilinear ones (ocean-model uo/vo on
their native grid, as distributed). The directions are stored in the lookup, not applied to the
records on reading, so that every grid but the plane's takes one path in the compiled step and
the vectors are turned with the directions at the particle (plane grids with east/north
components are turned at the nodes on reading: :attr:`GriddedField.axes`).

Accuracy (tests/forcing/test_gridded_drift.py, test_gridded_grids.py): a field linear in
longitude and latitude on a lon/lat grid is reproduced to the error of interpolating the smooth
map (plane -> index, rotation) on the fine table, which falls as refinement^-2: on a 0.25
degree grid over the Bohai, 1.5e-6 m/s for winds of 2-10 m/s at the default refinement 8
(5e-6 at 4, 4e-5 at 1). On a 25 km EPSG:3413 grid at 77 N a wind linear in its x/y along its
axes is reproduced to 7e-8 m/s (3.9e-6 at refinement 1), an east/north wind to 9e-6 m/s of
bilinear interpolation on the file's grid (east and north turn fast near the pole). On a
curvilinear grid the index is linear on the triangles, an error of order cell^2 that does not
fall with refinement: 6e-5 m/s for currents up to 0.5 m/s linear in lon/lat on a skewed grid of
12-25 km cells at 74-82 N; exact on a grid straight in the plane.

The sea-surface tilt -g grad(xi) of Eq. (1) comes from SSH: grad(xi) is computed at the source
nodes (central differences in index space and the chain rule through the plane positions of the
nodes, one-sided at the edges) and interpolated like a velocity. NaN data (land masks) under a
particle is an :class:`~floedem.errors.InputError` raised after the batch in which it happened.
"""

from __future__ import annotations

import glob
import math
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from datetime import datetime
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from floedem._jit import kernel
from floedem.errors import InputError
from floedem.forcing.fields import (
    FIELD_GRIDDED,
    FIELD_PARAMETER_COUNT,
    GRID_INV_DT,
    GRID_INV_DX,
    GRID_INV_DY,
    GRID_LOOKUP,
    GRID_ROTATE,
    GRID_SCALE,
    GRID_T0,
    GRID_X0,
    GRID_Y0,
    STATUS_NAN,
    STATUS_OK,
    STATUS_OUTSIDE,
    STATUS_TIME,
    TILT_SSH,
    Field,
    Tilt,
    grid_position,
    gridded_pair,
    no_lookup,
)
from floedem.forcing.file_units import (
    SI_UNITS,
    UnitConversion,
    is_length,
    si_units,
    written_units,
)
from floedem.forcing.grids import (
    check_against_lonlat,
    components_frame,
    coordinate_2d,
    curvilinear_lookup,
    grid_axes_in_plane,
    grid_crs,
    grid_mapping_of,
    grid_transformers,
    mapping_label,
)
from floedem.forcing.names import COORDINATE_NAMES, VARIABLE_NAMES, find_variable
from floedem.forcing.records import index_records
from floedem.setup.projection import MapProjection

if TYPE_CHECKING:
    import pyproj
    import xarray as xr

Locate = Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, ...]]
"""Lookup channels (fi, fj, e1x, e1y, e2x, e2y) at plane points (x, y) (m)."""

KINDS = ("wind", "current", "ssh", "scalar")
"""What a gridded file can give: wind (u, v), ocean current (u, v), sea-surface height, or one
scalar (the thermodynamics' air temperature, radiation, ...: ``names={"value": ...}`` and its
``quantity``)."""
SCALAR_KINDS = ("ssh", "scalar")
"""Kinds of one variable, never rotated."""


def components_of(kind: str) -> tuple[str, ...]:
    """The ``names``/``units`` keys of the variables a ``kind`` of field reads."""
    return {"ssh": ("ssh",), "scalar": ("value",)}.get(kind, ("u", "v"))


LONGITUDE_UNITS = ("degrees_east", "degree_east", "degrees_e", "degree_e", "degreese", "degreee")
LATITUDE_UNITS = ("degrees_north", "degree_north", "degrees_n", "degree_n", "degreesn", "degreen")
DEPTH_NAMES = ("depth", "deptht", "depthu", "depthv", "lev", "level", "z", "height")

NAME_KEYS = ("u", "v", "ssh", "value", "time", "x", "y", "depth")
"""Keys of ``names``: variables u, v, ssh and coordinates time, x (or longitude), y (or
latitude), depth."""
QUANTITY = {"u": "velocity", "v": "velocity", "ssh": "length", "x": "length", "y": "length"}
"""What each key of ``units`` (u, v or ssh, and projected x, y) is (see
:data:`floedem.forcing.file_units.SI_UNITS`)."""

DEFAULT_LOOKUP_REFINEMENT = 8
"""Lookup nodes per source-grid spacing (lon/lat, projected and curvilinear grids)."""
MAX_LOOKUP_NODES = 1_000_000
"""Largest lookup table (nodes); a coarser one is used for larger domains."""
EVEN_SPACING_TOLERANCE = 1.0e-6
"""Relative tolerance of the even spacing a grid in the plane's own coordinates must have."""
SAME_PLANE_TOLERANCE = 1.0e-3
"""A grid mapping whose nodes all lie within this distance (m) of their plane positions is the
model plane's own, and its grid is mapped affinely."""
RECORD_TIME_TOLERANCE = 1.0e-3
"""Slack (s) when comparing a model time with record times."""
FULL_CIRCLE_DEGREES = 360.0
HALF_CIRCLE_DEGREES = 180.0


# ---------------------------------------------------------------------------- kernels --
@kernel
def sample_pairs(p, records, lookup, x, y, t, out, status):
    """The gridded pair and status at points (x, y) (m), time t (s), as in the step."""
    for k in range(len(x)):
        a, b, s = gridded_pair(p, records, lookup, x[k], y[k], t)
        out[k, 0] = a
        out[k, 1] = b
        status[k] = s


@kernel
def inside_grid(p, lookup, nx, ny, x, y, inside):
    """Whether each point (x, y) (m) lies on the source grid."""
    for k in range(len(x)):
        inside[k] = grid_position(p, lookup, nx, ny, x[k], y[k])[2]


# ---------------------------------------------------------------------------- helpers --
def expand_paths(paths: str | Path | Sequence[str | Path], what: str) -> list[Path]:
    """Files named by a path, a glob pattern or a list of them, sorted within each pattern."""
    if isinstance(paths, str | Path):
        paths = [paths]
    paths = list(paths)
    if not paths:
        raise InputError(f"{what} files: no file given; give a path, a glob or a list of paths")
    files: list[Path] = []
    for entry in paths:
        text = str(entry)
        if glob.has_magic(text):
            matches = sorted(glob.glob(text))
            if not matches:
                raise InputError(f"{what} files: no file matches {text!r}")
            files.extend(Path(m) for m in matches)
        else:
            path = Path(text)
            if not path.is_file():
                raise InputError(f"{what} files: {text!r} not found (or not a file)")
            files.append(path)
    return files


def open_file(path: Path, what: str) -> xr.Dataset:
    """Open one NetCDF file lazily; an unreadable file is an InputError naming it."""
    import xarray as xr  # here, so that a model without gridded forcing does not load xarray

    try:
        return xr.open_dataset(path, cache=False)
    except Exception as exc:  # xarray raises many kinds (ValueError, OSError, ...)
        raise InputError(
            f"{what} files: cannot read {str(path)!r} as NetCDF ({type(exc).__name__}: {exc})"
        ) from None


def _attribute(da: xr.DataArray, name: str) -> str:
    return str(da.attrs.get(name, "")).strip().lower()


def forcing_variable(
    ds: xr.Dataset, kind: str, component: str, given: str | None, path: Path
) -> str:
    """Name of the data variable giving ``component`` of a ``kind`` field in ``ds``."""
    names, standard = VARIABLE_NAMES.get(kind, {}).get(component, ((), ()))
    return find_variable(
        ds,
        names,
        standard,
        f"{kind} {component}",
        f"{kind} files: {str(path)!r}",
        given=given,
        hint=f"; name the one to use with names={{{component!r}: ...}}",
    )


def _coordinate_candidates(ds: xr.Dataset) -> dict[str, xr.DataArray]:
    out = {str(k): v for k, v in ds.coords.items()}
    for k, v in ds.data_vars.items():
        if v.ndim <= 1:
            out.setdefault(str(k), v)
    return out


def find_coordinate(ds: xr.Dataset, role: str, given: str | None, path: Path, kind: str) -> str:
    """Name of the time, lon, lat, x or y coordinate of ``ds`` (None if absent for lon..y)."""
    candidates = _coordinate_candidates(ds)
    if given is not None:
        if given not in ds.variables:
            raise InputError(
                f"{kind} files: {str(path)!r} has no coordinate {given!r}; its coordinates are: "
                f"{', '.join(candidates) or 'none'}"
            )
        return given
    for name in COORDINATE_NAMES[role]:
        if name in candidates:
            da = candidates[name]
            units = written_units(da.attrs)
            if role in ("x", "y") and units is not None and not is_length(units):
                continue
            return name
    for name, da in candidates.items():
        standard = _attribute(da, "standard_name")
        units = _attribute(da, "units").replace(" ", "")
        if role == "time" and (standard == "time" or _attribute(da, "axis") == "t"):
            return name
        if role == "lon" and (standard == "longitude" or units in LONGITUDE_UNITS):
            return name
        if role == "lat" and (standard == "latitude" or units in LATITUDE_UNITS):
            return name
        if role == "x" and standard == "projection_x_coordinate":
            return name
        if role == "y" and standard == "projection_y_coordinate":
            return name
    return ""


def horizontal_coordinates(
    ds: xr.Dataset, var: xr.DataArray, names: dict, units: dict, path: Path, kind: str, placed: bool
) -> dict[str, str]:
    """The x and y coordinates of the grid of ``var`` and its kind (the module docstring):
    1-D lon/lat axes, then 1-D x/y axes in degrees ("lonlat"), with a grid_mapping
    ("projected"), 2-D lat/lon if ``placed`` or there are no 1-D x/y ("curvilinear"), else 1-D
    x/y axes ("plane")."""
    given_x, given_y = names.get("x"), names.get("y")
    lon = find_coordinate(ds, "lon", given_x, path, kind)
    lat = find_coordinate(ds, "lat", given_y, path, kind)
    if lon and lat and given_x is None and ds[lon].ndim == ds[lat].ndim == 1:
        return {"x": lon, "y": lat, "grid": "lonlat"}
    x = find_coordinate(ds, "x", given_x, path, kind)
    y = find_coordinate(ds, "y", given_y, path, kind)
    axes = bool(x and y) and ds[x].ndim == ds[y].ndim == 1
    if axes:
        x_units = written_units(ds[x].attrs) or units.get("x") or ""
        degrees = x_units.lower().replace(" ", "") in LONGITUDE_UNITS
        degrees = degrees or _attribute(ds[x], "standard_name") == "longitude"
        if degrees or x in COORDINATE_NAMES["lon"]:
            return {"x": x, "y": y, "grid": "lonlat"}
        if grid_mapping_of(var) is not None:
            return {"x": x, "y": y, "grid": "projected"}
    if given_x is not None and ds[given_x].ndim == 2:
        lon2, lat2 = given_x, given_y or coordinate_2d(ds, var, "lat")
    else:
        lon2, lat2 = coordinate_2d(ds, var, "lon"), coordinate_2d(ds, var, "lat")
    if lon2 and lat2 and (placed or not axes):
        return {"x": lon2, "y": lat2, "grid": "curvilinear"}
    if axes:
        return {"x": x, "y": y, "grid": "plane"}
    raise InputError(
        f"{kind} files: {str(path)!r} has no horizontal coordinates for {var.name!r} (looked "
        "for 1-D longitude/latitude, lon/lat (degrees_east/north), 1-D x/y in m or km "
        "(projection_x/y_coordinate) or 2-D lat/lon such as nav_lon/nav_lat); its "
        f"coordinates are: {', '.join(_coordinate_candidates(ds))}; name them with "
        "names={'x': ..., 'y': ...}"
    )


def fractional_index(axis: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Fractional index of ``values`` on an increasing 1-D ``axis``, extrapolated linearly."""
    n = len(axis)
    out = np.interp(values, axis, np.arange(n, dtype=float))
    below = values < axis[0]
    above = values > axis[-1]
    out[below] = (values[below] - axis[0]) / (axis[1] - axis[0])
    out[above] = n - 1 + (values[above] - axis[-1]) / (axis[-1] - axis[-2])
    return out


def index_jacobian(node_x: np.ndarray, node_y: np.ndarray) -> tuple[np.ndarray, ...]:
    """(di/dx, di/dy, dj/dx, dj/dy) (1/m) at the nodes of a grid whose nodes (ny, nx) lie at
    plane positions (node_x, node_y) (m): central differences, one-sided at the edges."""
    dxdi, dxdj = np.gradient(node_x, axis=1), np.gradient(node_x, axis=0)
    dydi, dydj = np.gradient(node_y, axis=1), np.gradient(node_y, axis=0)
    det = dxdi * dydj - dxdj * dydi
    return dydj / det, -dxdj / det, -dydi / det, dxdi / det


def fill_missing(values: np.ndarray, cells: int) -> np.ndarray:
    """Extend a 2-D field ``cells`` grid cells into its NaN nodes ("sea over land").

    Each pass gives every NaN node with a finite neighbour (of its 8) the mean of those
    neighbours; nodes farther than ``cells`` from data stay NaN.
    """
    out = np.array(values, dtype=float)
    for _ in range(cells):
        missing = ~np.isfinite(out)
        if not missing.any() or missing.all():
            break
        padded = np.pad(out, 1, constant_values=np.nan)
        total = np.zeros_like(out)
        count = np.zeros_like(out)
        ny, nx = out.shape
        for dy in (-1, 0, 1):
            for dx in (-1, 0, 1):
                if dy == 0 and dx == 0:
                    continue
                shifted = padded[1 + dy : 1 + dy + ny, 1 + dx : 1 + dx + nx]
                ok = np.isfinite(shifted)
                total += np.where(ok, shifted, 0.0)
                count += ok
        fill = missing & (count > 0)
        out[fill] = total[fill] / count[fill]
    return out


def to_datetime64(value: object, what: str) -> np.datetime64:
    """A time given as ISO text, datetime or numpy datetime64, as datetime64[ns]."""
    if isinstance(value, datetime):
        value = value.replace(tzinfo=None)
    try:
        out = np.datetime64(value, "ns")
    except (ValueError, TypeError):
        out = np.datetime64("NaT")
    if np.isnat(out):
        raise InputError(f"{what}: {value!r} is not a date and time (give e.g. '2021-01-15T00:00')")
    return out


def format_time(origin: np.datetime64, t: float) -> str:
    """Model time t (s) as 'YYYY-MM-DDThh:mm:ss (t = ... s)'."""
    stamp = origin + np.timedelta64(round(t * 1e9), "ns")
    return f"{np.datetime_as_string(stamp, unit='s')} (t = {t:.6g} s)"


def _check_options(
    kind: str,
    names: dict,
    units: dict,
    scale: float,
    vectors: str,
    land_fill: int,
    lookup_refinement: int,
    max_gap: float | None,
) -> None:
    """InputError naming the first bad argument of :meth:`GriddedField.from_files`."""
    if kind not in KINDS:
        raise InputError(f"gridded field kind: {kind!r}; allowed {', '.join(KINDS)}")
    components = components_of(kind)
    unit_keys = (*components, "x", "y")
    for given, allowed, label in ((names, NAME_KEYS, "names"), (units, unit_keys, "units")):
        unknown = sorted(set(given) - set(allowed))
        if unknown:
            raise InputError(
                f"{kind} files: unknown {label} key(s) {', '.join(unknown)}; allowed: "
                f"{', '.join(allowed)}"
            )
    if max_gap is not None and not (math.isfinite(max_gap) and max_gap > 0):
        raise InputError(f"{kind} files: max_gap = {max_gap!r}; must be a time > 0 s")
    if not (math.isfinite(scale) and scale != 0.0):
        raise InputError(f"{kind} files: scale = {scale!r}; must be a finite number != 0")
    if vectors not in ("auto", "east_north", "grid"):
        raise InputError(
            f"{kind} files: vectors = {vectors!r}; allowed 'auto', 'east_north', 'grid'"
        )
    if int(land_fill) != land_fill or land_fill < 0:
        raise InputError(f"{kind} files: land_fill = {land_fill!r}; must be an integer >= 0")
    if int(lookup_refinement) != lookup_refinement or lookup_refinement < 1:
        raise InputError(
            f"{kind} files: lookup_refinement = {lookup_refinement!r}; must be an integer >= 1"
        )


# ---------------------------------------------------------------------- the field --
class GriddedField(Field):
    """A field read from NetCDF files and interpolated at the particles in the compiled step.

    Use :meth:`from_files`. For ``kind`` "wind" and "current" it is a velocity field (m/s) to
    pass as ``Model(wind=...)`` or ``Model(current=...)``; for "ssh" it holds grad(xi) and is
    used through :class:`SeaSurfaceHeightTilt`.
    """

    kind = FIELD_GRIDDED

    def __init__(
        self,
        field_kind: str,
        files: list[Path],
        variables: tuple[str, ...],
        coordinates: dict[str, str],
        projection: MapProjection | None,
        origin: np.datetime64 | None,
        scale: float,
        vectors: str,
        lookup_refinement: int,
        land_fill: int = 0,
        units: Mapping[str, str] | None = None,
        max_gap: float | None = None,
        quantity: str = "",
    ) -> None:
        self.field_kind = field_kind
        self.quantity = quantity
        self.land_fill = int(land_fill)
        self.files = files
        self.variables = variables
        self.coordinates = coordinates
        self.projection = projection
        self.scale = float(scale)
        self.vectors = vectors
        self.declared_units = dict(units or {})
        self.max_gap = None if max_gap is None else float(max_gap)
        self.conversions: list[dict[str, UnitConversion]] = []  # per file, per variable
        self._open: OrderedDict[int, xr.Dataset] = OrderedDict()
        try:
            self._grid_from(self._dataset(0), lookup_refinement)
            self._index_records(origin)
        except InputError:
            self.close()
            raise

    # ------------------------------------------------------------------ construction --
    @classmethod
    def from_files(
        cls,
        paths: str | Path | Sequence[str | Path],
        kind: str,
        projection: MapProjection | None = None,
        names: Mapping[str, str] | None = None,
        scale: float = 1.0,
        origin: str | np.datetime64 | datetime | None = None,
        vectors: str = "auto",
        lookup_refinement: int = DEFAULT_LOOKUP_REFINEMENT,
        land_fill: int = 0,
        units: Mapping[str, str] | None = None,
        max_gap: float | None = None,
        quantity: str = "",
    ) -> GriddedField:
        """Index NetCDF forcing files (nothing but coordinates, times and units is read yet).

        Args:
            paths: a file, a glob pattern ("era5/2021-01-*.nc") or a list of them.
            kind: "wind", "current" or "ssh".
            projection: the model's map projection; required for lon/lat and curvilinear
                grids, for projected grids in another CRS than the plane's, and for
                ``vectors="east_north"`` on a plane grid.
            names: variable and coordinate names where the usual ones are not found; keys
                among u, v, ssh, time, x (or longitude), y (or latitude), depth.
            scale: a further factor applied to the data after their conversion to SI from
                their units (1 for files whose units are right).
            origin: date and time of model time 0; default the first record's time. Wind,
                current and SSH of one model must share it.
            vectors: "auto" (east/north on lon/lat grids, x/y on plane ones; on projected
                and curvilinear grids by the CF standard names, else along the grid on
                projected grids and east/north on curvilinear ones), "east_north" or "grid"
                (along the file grid's axes).
            lookup_refinement: lookup nodes per source spacing (all grids but the plane's).
            land_fill: extend the data this many grid cells into missing (NaN) nodes, e.g.
                an ocean model's land mask, so that ice next to the coast sees the nearest
                sea values (see :func:`fill_missing`); 0 leaves NaN as it is (an error under
                the ice).
            units: units (UDUNITS text, e.g. "km h-1", "cm") of variables or projected
                coordinates whose files have no ``units`` attribute; keys among u, v, ssh, x,
                y. Files that do say their units are read by them.
            max_gap: longest time (s) allowed between consecutive records; default three
                times their median spacing. Longer gaps are refused, not interpolated across.
            quantity: for kind "scalar", what the variable is (a key of
                :data:`floedem.forcing.file_units.SI_UNITS`: "temperature", "flux", ...); its
                values are converted to that quantity's SI unit.
        """
        names, units = dict(names or {}), dict(units or {})
        _check_options(kind, names, units, scale, vectors, land_fill, lookup_refinement, max_gap)
        components = components_of(kind)
        if kind == "scalar" and ("value" not in names or quantity not in SI_UNITS):
            raise InputError(
                "scalar files: give the variable (names={'value': ...}) and its quantity "
                f"(one of {', '.join(SI_UNITS)})"
            )
        files = expand_paths(paths, kind)
        ds = open_file(files[0], kind)
        try:
            variables = tuple(
                forcing_variable(ds, kind, c, names.get(c), files[0]) for c in components
            )
            coordinates = cls._coordinates(
                ds, variables[0], names, units, files[0], kind, projection is not None
            )
        finally:
            ds.close()
        return cls(
            kind,
            files,
            variables,
            coordinates,
            projection,
            None if origin is None else to_datetime64(origin, f"{kind} origin"),
            scale,
            vectors,
            int(lookup_refinement),
            int(land_fill),
            units,
            max_gap,
            quantity,
        )

    @staticmethod
    def _coordinates(
        ds: xr.Dataset,
        variable: str,
        names: dict,
        units: dict,
        path: Path,
        kind: str,
        placed: bool,
    ) -> dict[str, str]:
        """Time, x and y coordinate names, grid kind and depth of ``variable``'s grid
        (``placed``: whether there is a projection to place 2-D lat/lon in the plane)."""
        time = find_coordinate(ds, "time", names.get("time"), path, kind)
        if not time:
            raise InputError(
                f"{kind} files: {str(path)!r} has no time coordinate (looked for "
                f"{', '.join(COORDINATE_NAMES['time'])} or standard_name time); name it with "
                "names={'time': ...}"
            )
        if ds[time].ndim != 1:
            raise InputError(f"{kind} files: {str(path)!r}: time coordinate {time!r} is not 1-D")
        out = {"time": time}
        out.update(horizontal_coordinates(ds, ds[variable], names, units, path, kind, placed))
        out["depth"] = names.get("depth", "")
        return out

    def _axis_values(self, ds: xr.Dataset, role: str) -> np.ndarray:
        """Coordinate x or y of the first file: degrees on lon/lat grids, else metres from
        its units (m, km, ...)."""
        name = self.coordinates[role]
        values = np.asarray(ds[name].values, dtype=float)
        if self.coordinates["grid"] == "lonlat":
            return values
        conversion = si_units(
            written_units(ds[name].attrs),
            self.declared_units.get(role),
            "length",
            f"{self.field_kind} files: {str(self.files[0])!r}, projected coordinate {name!r}",
            f"units={{{role!r}: 'm'}} (or 'km'; in a configuration units = {{{role} = 'm'}})",
        )
        return conversion(values)

    @property
    def _where(self) -> str:
        return f"{self.field_kind} files: {str(self.files[0])!r}"

    def _need_projection(self, what: str) -> None:
        if self.projection is None:
            raise InputError(
                f"{self._where}: {what} needs the model's map projection: pass "
                "projection=MapProjection(...)"
            )

    def _grid_from(self, ds: xr.Dataset, refinement: int) -> None:
        """The map from the plane to the grid: affine (the plane's own coordinates) or a lookup
        table; the rotation of the components; the Jacobian of the indices for grad(xi)."""
        self.grid = self.coordinates["grid"]
        self.lonlat = self.grid == "lonlat"
        self.mapping = ""
        self.time_dim = ds[self.coordinates["time"]].dims[0]
        self.frame = self._vector_frame(ds)
        if self.grid == "curvilinear":
            node_x, node_y, locate = self._curvilinear_nodes(ds)
        else:
            node_x, node_y, locate = self._axis_nodes(ds)
        p = np.zeros(FIELD_PARAMETER_COUNT)
        p[GRID_SCALE] = 1.0
        self.axes = None  # east/north unit vectors at the nodes, where rotated on reading
        if locate is None:
            x, y = self.x_axis, self.y_axis
            dx = (x[-1] - x[0]) / (self.nx - 1)
            dy = (y[-1] - y[0]) / (self.ny - 1)
            p[GRID_X0], p[GRID_INV_DX], p[GRID_Y0], p[GRID_INV_DY] = x[0], 1.0 / dx, y[0], 1 / dy
            self.lookup = no_lookup()
            if self.frame == "east_north":
                self._need_projection("east/north vectors")
                lonlat = self.projection.to_lonlat(node_x, node_y)
                self.axes = self.projection.east_north_axes(*lonlat)
        else:
            self.lookup, (x0, y0, h) = self._lookup_table(node_x, node_y, refinement, locate)
            p[GRID_X0], p[GRID_INV_DX], p[GRID_Y0], p[GRID_INV_DY] = x0, 1.0 / h, y0, 1.0 / h
            p[GRID_LOOKUP] = 1.0
            p[GRID_ROTATE] = 0.0 if self.field_kind in SCALAR_KINDS else 1.0
        self.p = p
        self.index_gradient = index_jacobian(node_x, node_y)

    def _vector_frame(self, ds: xr.Dataset) -> str:
        """The directions of the file's two components: "east_north" or "grid"."""
        if self.field_kind in SCALAR_KINDS:
            return "grid"
        if self.vectors != "auto":
            return self.vectors
        if self.grid in ("lonlat", "plane"):
            return "east_north" if self.lonlat else "grid"
        said = components_frame([_attribute(ds[v], "standard_name") for v in self.variables])
        return said or ("grid" if self.grid == "projected" else "east_north")

    def _axis_nodes(self, ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray, Locate | None]:
        """A grid on 1-D axes: its nodes' plane positions and the lookup's ``locate`` (None
        for the plane's own coordinates, mapped affinely)."""
        c = self.coordinates
        x = self._axis_values(ds, "x")
        y = self._axis_values(ds, "y")
        for name, axis in ((c["x"], x), (c["y"], y)):
            if len(axis) < 2:
                raise InputError(f"{self._where}: coordinate {name!r} needs at least 2 values")
            steps = np.diff(axis)
            if not (np.isfinite(axis).all() and ((steps > 0).all() or (steps < 0).all())):
                raise InputError(
                    f"{self._where}: coordinate {name!r} must be finite and strictly monotonic"
                )
        self.x_dim = ds[c["x"]].dims[0]
        self.y_dim = ds[c["y"]].dims[0]
        if self.grid == "projected":
            var = ds[self.variables[0]]
            crs, mapping = grid_crs(ds, var, self._where)
            check_against_lonlat(ds, var, crs, x, y, (self.x_dim, self.y_dim), self._where, mapping)
            self.mapping = mapping_label(crs, mapping)
        self.flip_x = bool(x[1] < x[0])
        self.flip_y = bool(y[1] < y[0])
        x = x[::-1] if self.flip_x else x
        y = y[::-1] if self.flip_y else y
        self.x_axis, self.y_axis = x, y
        self.nx, self.ny = len(x), len(y)
        X, Y = np.meshgrid(x, y)
        if self.lonlat:
            self._need_projection("a longitude/latitude grid")
            return *self.projection.to_plane(X, Y), self._lonlat_channels
        if self.grid == "projected" and self.projection is not None:
            forward, inverse = grid_transformers(crs)
            node_x, node_y = self.projection.to_plane(*inverse.transform(X, Y))
            if max(np.abs(node_x - X).max(), np.abs(node_y - Y).max()) > SAME_PLANE_TOLERANCE:
                return node_x, node_y, partial(self._projected_channels, forward, inverse)
        for name, axis in ((c["x"], x), (c["y"], y)):
            steps = np.diff(axis)
            if np.ptp(steps) > EVEN_SPACING_TOLERANCE * abs(steps.mean()):
                raise InputError(
                    f"{self._where}: projected coordinate {name!r} is not evenly spaced "
                    f"(spacing {steps.min():.6g} to {steps.max():.6g} m); regrid it"
                )
        return X, Y, None

    def _curvilinear_nodes(self, ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray, Locate]:
        """A grid of 2-D lat/lon: its nodes' plane positions and the lookup's ``locate``."""
        c = self.coordinates
        var = ds[self.variables[0]]
        lon_da, lat_da = ds[c["x"]], ds[c["y"]]
        shared = lon_da.ndim == 2 and lon_da.dims == lat_da.dims
        if not (shared and set(lon_da.dims) <= set(var.dims)):
            raise InputError(
                f"{self._where}: 2-D coordinates {c['x']!r} {lon_da.dims} and {c['y']!r} "
                f"{lat_da.dims} must lie on two dimensions of {var.name!r} {var.dims}"
            )
        self.y_dim, self.x_dim = (d for d in var.dims if d in lon_da.dims)
        lon = np.asarray(lon_da.transpose(self.y_dim, self.x_dim).values, dtype=float)
        lat = np.asarray(lat_da.transpose(self.y_dim, self.x_dim).values, dtype=float)
        missing = ~(np.isfinite(lon) & np.isfinite(lat))
        if missing.any():
            j, i = np.argwhere(missing)[0]
            raise InputError(
                f"{self._where}: curvilinear coordinates {c['x']}/{c['y']} are missing (NaN) "
                f"at {int(missing.sum())} of {missing.size} grid points, e.g. ({self.y_dim} {j}, "
                f"{self.x_dim} {i}); every grid point needs its position (take them from the "
                "model's grid file)"
            )
        self._need_projection(f"a curvilinear grid (2-D {c['x']}/{c['y']})")
        self.ny, self.nx = lon.shape
        if self.nx < 2 or self.ny < 2:
            raise InputError(f"{self._where}: a {self.ny} x {self.nx} grid; needs 2 x 2 or more")
        self.flip_x = self.flip_y = False
        self.extent = (lon.min(), lon.max(), lat.min(), lat.max())
        node_x, node_y = self.projection.to_plane(lon, lat)
        return node_x, node_y, partial(self._curvilinear_channels, node_x, node_y)

    def _lookup_table(
        self, node_x: np.ndarray, node_y: np.ndarray, refinement: int, locate: Locate
    ) -> tuple[np.ndarray, tuple[float, float, float]]:
        """The lookup channels ``locate(X, Y)`` on a regular plane grid covering the nodes."""
        spacing = min(
            np.hypot(np.diff(node_x, axis=1), np.diff(node_y, axis=1)).min(),
            np.hypot(np.diff(node_x, axis=0), np.diff(node_y, axis=0)).min(),
        )
        x0, x1 = float(node_x.min()), float(node_x.max())
        y0, y1 = float(node_y.min()), float(node_y.max())
        h = spacing / refinement
        nodes = (math.ceil((x1 - x0) / h) + 1) * (math.ceil((y1 - y0) / h) + 1)
        if nodes > MAX_LOOKUP_NODES:
            h *= math.sqrt(nodes / MAX_LOOKUP_NODES)
        xl = x0 + h * np.arange(math.ceil((x1 - x0) / h) + 1)
        yl = y0 + h * np.arange(math.ceil((y1 - y0) / h) + 1)
        table = np.stack(locate(*np.meshgrid(xl, yl)), axis=-1)
        return np.ascontiguousarray(table), (x0, y0, h)

    def _lonlat_channels(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, ...]:
        """Lookup channels at plane points (m) on a lon/lat grid: indices, east, north."""
        lon, lat = self.projection.to_lonlat(x, y)
        centre = 0.5 * (self.x_axis[0] + self.x_axis[-1])
        lon = centre + np.mod(lon - centre + HALF_CIRCLE_DEGREES, FULL_CIRCLE_DEGREES)
        lon -= HALF_CIRCLE_DEGREES
        fi, fj = fractional_index(self.x_axis, lon), fractional_index(self.y_axis, lat)
        return fi, fj, *self.projection.east_north_axes(lon, lat)

    def _projected_channels(
        self,
        forward: pyproj.Transformer,
        inverse: pyproj.Transformer,
        x: np.ndarray,
        y: np.ndarray,
    ) -> tuple[np.ndarray, ...]:
        """Lookup channels at plane points (m) on a projected grid: plane -> lon/lat -> the
        file's x/y -> indices; the components' directions (grid axes, or east and north)."""
        lon, lat = self.projection.to_lonlat(x, y)
        gx, gy = (np.asarray(g, dtype=float) for g in forward.transform(lon, lat))
        fi, fj = fractional_index(self.x_axis, gx), fractional_index(self.y_axis, gy)
        if self.frame == "east_north":
            return fi, fj, *self.projection.east_north_axes(lon, lat)

        def to_plane(a, b):
            return self.projection.to_plane(*inverse.transform(a, b))

        return fi, fj, *grid_axes_in_plane(to_plane, gx, gy)

    def _curvilinear_channels(
        self, node_x: np.ndarray, node_y: np.ndarray, x: np.ndarray, y: np.ndarray
    ) -> tuple[np.ndarray, ...]:
        """Lookup channels at plane points (m) on a curvilinear grid (see
        :func:`floedem.forcing.grids.curvilinear_lookup`)."""
        from scipy.spatial import QhullError

        try:
            fi, fj, *grid_axes = curvilinear_lookup(node_x, node_y, x, y)
        except QhullError as exc:
            raise InputError(
                f"{self._where}: the grid points of {self.coordinates['x']}/"
                f"{self.coordinates['y']} cannot be triangulated ({str(exc).splitlines()[0]})"
            ) from None
        if self.frame == "east_north":
            return fi, fj, *self.projection.east_north_axes(*self.projection.to_lonlat(x, y))
        return fi, fj, *grid_axes

    def _index_records(self, origin: np.datetime64 | None) -> None:
        stamps = []
        for f in range(len(self.files)):
            ds = self._dataset(f)
            self._check_file(f, ds)
            self.conversions.append(self._file_units(f, ds))
            stamps.append(self._file_stamps(f, ds))
        index = index_records(
            stamps, self.files, self._same_record, self.field_kind, max_gap=self.max_gap
        )
        self.record_file = index.file
        self.record_step = index.step
        self.record_stamps = index.stamps
        if len(self.record_stamps) < 2:
            raise InputError(
                f"{self.field_kind} files: {len(self.record_stamps)} time record(s) in "
                f"{self.file_summary()}; at least 2 are needed to interpolate in time"
            )
        self.origin = self.record_stamps[0] if origin is None else origin
        self.times = (self.record_stamps - self.origin) / np.timedelta64(1, "s")

    def _check_file(self, f: int, ds: xr.Dataset) -> None:
        """InputError unless file f has the coordinates, variables and grid size of the first."""
        c = self.coordinates
        path = self.files[f]
        for role in ("time", "x", "y"):
            if c[role] not in ds.variables:
                raise InputError(
                    f"{self.field_kind} files: {str(path)!r} has no coordinate "
                    f"{c[role]!r} (found in {str(self.files[0])!r})"
                )
        for v in self.variables:
            if v not in ds.data_vars:
                raise InputError(
                    f"{self.field_kind} files: {str(path)!r} has no variable {v!r}; its "
                    f"variables are: {', '.join(map(str, ds.data_vars))}"
                )
        size = (ds.sizes.get(self.y_dim, 0), ds.sizes.get(self.x_dim, 0))
        if size != (self.ny, self.nx):
            raise InputError(
                f"{self.field_kind} files: {str(path)!r} has a {size[0]} x {size[1]} grid "
                f"({self.y_dim}, {self.x_dim}), {str(self.files[0])!r} a {self.ny} x {self.nx} "
                "one; all files must share the grid"
            )

    def _file_units(self, f: int, ds: xr.Dataset) -> dict[str, UnitConversion]:
        """The conversion to SI of each variable of file f, from its units attribute."""
        out = {}
        for component, v in zip(components_of(self.field_kind), self.variables, strict=True):
            quantity = self.quantity if component == "value" else QUANTITY[component]
            example = "m s-1" if quantity == "velocity" else "m"
            out[v] = si_units(
                written_units(ds[v].attrs),
                self.declared_units.get(component),
                quantity,
                f"{self.field_kind} files: {str(self.files[f])!r}, variable {v!r}",
                f"units={{{component!r}: {example!r}}} (in a configuration units = "
                f"{{{component} = {example!r}}})",
            )
        return out

    def _file_stamps(self, f: int, ds: xr.Dataset) -> np.ndarray:
        """The record times of file f (datetime64[ns])."""
        name = self.coordinates["time"]
        values = ds[name].values
        if not np.issubdtype(values.dtype, np.datetime64):
            raise InputError(
                f"{self.field_kind} files: {str(self.files[f])!r}: time {name!r} does not "
                "decode to dates (needs CF units 'seconds/hours/days since ...' and a standard "
                "calendar)"
            )
        return values.astype("datetime64[ns]")

    def _same_record(self, file_a: int, step_a: int, file_b: int, step_b: int) -> bool:
        """Whether two records (file, time index) hold the same values (in SI) of every
        variable."""
        for v in self.variables:
            a = self._values(v, file_a, step_a)
            b = self._values(v, file_b, step_b)
            if not np.array_equal(a, b, equal_nan=True):
                return False
        return True

    # -------------------------------------------------------------------- reading --
    def _dataset(self, f: int) -> xr.Dataset:
        if f in self._open:
            self._open.move_to_end(f)
            return self._open[f]
        ds = open_file(self.files[f], self.field_kind)
        self._open[f] = ds
        while len(self._open) > 2:
            _, old = self._open.popitem(last=False)
            old.close()
        return ds

    def close(self) -> None:
        """Close the open files (they are reopened when needed)."""
        while self._open:
            _, ds = self._open.popitem()
            ds.close()

    def _read(self, variable: str, k: int) -> np.ndarray:
        """Record k of ``variable`` in SI on the increasing grid, NaN nodes filled."""
        values = self._values(variable, int(self.record_file[k]), int(self.record_step[k]))
        return fill_missing(values, self.land_fill)

    def _values(self, variable: str, f: int, step: int) -> np.ndarray:
        """Time index ``step`` of ``variable`` in file f, in SI, on the increasing grid."""
        ds = self._dataset(f)
        da = ds[variable]
        path = str(self.files[f])
        where = f"{self.field_kind} files: {path!r}, variable {variable!r}"
        needed = (self.time_dim, self.y_dim, self.x_dim)
        missing = [d for d in needed if d not in da.dims]
        if missing:
            raise InputError(
                f"{where}: dimensions {da.dims}; it needs {', '.join(map(str, needed))}"
            )
        selection = {self.time_dim: step}
        for dim in da.dims:
            if dim in needed:
                continue
            selection[dim] = self._surface_index(ds, dim, where)
        values = np.asarray(da.isel(selection).transpose(self.y_dim, self.x_dim).values, float)
        if self.flip_y:
            values = values[::-1]
        if self.flip_x:
            values = values[:, ::-1]
        return self.conversions[f][variable](values)

    def _surface_index(self, ds: xr.Dataset, dim: str, where: str) -> int:
        size = ds.sizes[dim]
        if size == 1:
            return 0
        depth_like = dim == self.coordinates["depth"] or str(dim).lower() in DEPTH_NAMES
        if dim in ds.variables:
            da = ds[dim]
            depth_like = depth_like or _attribute(da, "axis") == "z"
            depth_like = depth_like or _attribute(da, "standard_name") == "depth"
            depth_like = depth_like or "positive" in da.attrs
            if depth_like and np.issubdtype(da.dtype, np.number):
                return int(np.argmin(np.abs(np.asarray(da.values, float))))
        if depth_like:
            return 0
        raise InputError(
            f"{where}: extra dimension {dim!r} of size {size} is neither a depth nor of size 1; "
            "select one level first (or name the depth with names={'depth': ...})"
        )

    def read_record(self, k: int) -> np.ndarray:
        """Record k as (ny, nx, 2): plane x/y components, or grad(xi) for SSH (scaled)."""
        out = np.empty((self.ny, self.nx, 2))
        if self.field_kind == "ssh":
            xi = self.scale * self._read(self.variables[0], k)
            di_dx, di_dy, dj_dx, dj_dy = self.index_gradient
            dxi_di = np.gradient(xi, axis=1)
            dxi_dj = np.gradient(xi, axis=0)
            out[..., 0] = dxi_di * di_dx + dxi_dj * dj_dx
            out[..., 1] = dxi_di * di_dy + dxi_dj * dj_dy
            return out
        if self.field_kind == "scalar":
            out[..., 0] = self.scale * self._read(self.variables[0], k)
            out[..., 1] = 0.0
            return out
        u = self.scale * self._read(self.variables[0], k)
        v = self.scale * self._read(self.variables[1], k)
        if self.axes is not None:
            ex, ey, nx, ny = self.axes
            u, v = u * ex + v * nx, u * ey + v * ny
        out[..., 0] = u
        out[..., 1] = v
        return out

    # ------------------------------------------------------------ Field interface --
    def parameters(self) -> np.ndarray:
        return self.p

    def time_span(self) -> tuple[float, float]:
        """First and last record times (s of model time)."""
        return float(self.times[0]), float(self.times[-1])

    def check_time(self, time: float) -> None:
        """InputError unless the records cover model time ``time`` (s)."""
        first, last = self.time_span()
        if not (first - RECORD_TIME_TOLERANCE <= time <= last + RECORD_TIME_TOLERANCE):
            raise InputError(
                f"{self.label}: the run reaches {format_time(self.origin, time)}, outside the "
                f"forcing records {format_time(self.origin, first)} to "
                f"{format_time(self.origin, last)} of {self.file_summary()}; give files that "
                "cover the whole run (or a shorter run)"
            )

    def window(self) -> RecordWindow:
        """A new window of this field for one model: its own two records (none loaded yet)."""
        return RecordWindow(self, self.p)

    def record_index(self, time: float) -> int:
        """Index k of the records (k, k + 1) that steps from ``time`` (s) interpolate between."""
        self.check_time(time)
        k = int(np.searchsorted(self.times, time + RECORD_TIME_TOLERANCE, side="right")) - 1
        return min(max(k, 0), len(self.times) - 2)

    def next_record_time(self, time: float) -> float | None:
        """First record time after ``time`` (s), or None after the last."""
        k = int(np.searchsorted(self.times, time + RECORD_TIME_TOLERANCE, side="right"))
        return float(self.times[k]) if k < len(self.times) else None

    def covers(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Whether each plane point (x, y) (m) lies on the source grid."""
        x = np.ascontiguousarray(x, dtype=float)
        y = np.ascontiguousarray(y, dtype=float)
        inside = np.zeros(len(x), dtype=np.bool_)
        inside_grid(self.p, self.lookup, self.nx, self.ny, x, y, inside)
        return inside

    def sample_with_status(
        self, x: np.ndarray, y: np.ndarray, t: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Interpolated pair (n, 2) and status (n,) at (x, y) (m), time t (s), as in the step."""
        return self.window().sample_with_status(x, y, t)

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        """Velocity (m/s) (grad(xi) for SSH) at (x, y) (m), time t (s); shape (n, 2)."""
        return self.window().sample(x, y, t)

    # ----------------------------------------------------------------- messages --
    @property
    def label(self) -> str:
        """'wind', 'current' or 'ssh' and its variables, for messages."""
        return f"{self.field_kind} ({', '.join(self.variables)})"

    def file_summary(self) -> str:
        """The files, briefly."""
        if len(self.files) == 1:
            return repr(str(self.files[0]))
        return f"{len(self.files)} files {str(self.files[0])!r} ... {str(self.files[-1])!r}"

    def extent_text(self) -> str:
        """The grid's extent, for messages."""
        x, y = self.coordinates["x"], self.coordinates["y"]
        if self.grid == "curvilinear":
            lon0, lon1, lat0, lat1 = self.extent
            return (
                f"curvilinear grid {x}/{y} of {self.ny} x {self.nx} points, longitude "
                f"{lon0:.6g} to {lon1:.6g}, latitude {lat0:.6g} to {lat1:.6g} degrees"
            )
        unit = "degrees" if self.lonlat else "m"
        mapping = f" in {self.mapping}" if self.mapping else ""
        return (
            f"{x} {self.x_axis[0]:.6g} to {self.x_axis[-1]:.6g}, "
            f"{y} {self.y_axis[0]:.6g} to {self.y_axis[-1]:.6g} {unit}{mapping}"
        )

    def where_text(self, x: float, y: float) -> str:
        """A plane point, with its lon/lat when there is a projection."""
        text = f"x = {x:.6g} m, y = {y:.6g} m"
        if self.projection is not None:
            lon, lat = self.projection.to_lonlat(x, y)
            text += f" (lon {float(lon):.5f}, lat {float(lat):.5f})"
        return text

    def problem_message(self, status: int, t: float, x: float, y: float, count: int) -> str:
        """What went wrong with the forcing at one point, for an InputError."""
        when = format_time(self.origin, t)
        where = self.where_text(x, y)
        others = f" ({count} particles in all)" if count > 1 else ""
        if status == STATUS_OUTSIDE:
            return (
                f"{self.label}: a particle at {where} is outside the forcing grid of "
                f"{self.file_summary()} ({self.extent_text()}) at {when}{others}; the grid must "
                "cover the ice for the whole run"
            )
        if status == STATUS_NAN:
            return (
                f"{self.label}: NaN forcing under the ice at {where} at {when}{others} in "
                f"{self.file_summary()} (a land mask or missing data); keep the ice where the "
                "field is defined"
            )
        if status == STATUS_TIME:
            return (
                f"{self.label}: the step at {when} is outside the two records loaded; step the "
                "model through Model.step or a Simulation, which load records as they go"
            )
        return f"{self.label}: forcing problem {status} at {where} at {when}"

    def describe(self) -> dict:
        return {
            "type": "gridded",
            "kind": self.field_kind,
            "files": [str(f) for f in self.files],
            "variables": list(self.variables),
            "grid": self.grid,
            "grid_mapping": self.mapping,
            "vectors": None if self.field_kind in SCALAR_KINDS else self.frame,
            "origin": str(np.datetime_as_string(self.origin, unit="s")),
            "scale": self.scale,
            "units": {v: self.conversions[0][v].text for v in self.variables},
        }


class SeaSurfaceHeightTilt(Tilt):
    """Sea-surface tilt -g grad(xi) of Eq. (1) from gridded sea-surface height xi (m).

    Pass it as ``Model(tilt=...)``; build it with :meth:`from_files` (the same files as the
    current, or others).
    """

    mode = "ssh"
    gradient = (0.0, 0.0)

    def __init__(self, field: GriddedField) -> None:
        if not isinstance(field, GriddedField) or field.field_kind != "ssh":
            raise InputError("SeaSurfaceHeightTilt: needs a GriddedField of kind 'ssh'")
        self.field = field

    @classmethod
    def from_files(
        cls,
        paths: str | Path | Sequence[str | Path],
        projection: MapProjection | None = None,
        names: Mapping[str, str] | None = None,
        scale: float = 1.0,
        origin: str | np.datetime64 | datetime | None = None,
        lookup_refinement: int = DEFAULT_LOOKUP_REFINEMENT,
        land_fill: int = 0,
        units: Mapping[str, str] | None = None,
        max_gap: float | None = None,
    ) -> SeaSurfaceHeightTilt:
        """Index SSH files; arguments as :meth:`GriddedField.from_files` (``names['ssh']``,
        ``units['ssh']``)."""
        return cls(
            GriddedField.from_files(
                paths,
                "ssh",
                projection=projection,
                names=names,
                scale=scale,
                origin=origin,
                lookup_refinement=lookup_refinement,
                land_fill=land_fill,
                units=units,
                max_gap=max_gap,
            )
        )

    def window(self, gravity: float) -> RecordWindow:
        """A window of the SSH field for one model, its pair scaled by -g (TILT_SSH)."""
        p = self.field.p.copy()
        p[GRID_SCALE] = -gravity
        return RecordWindow(self.field, p, kind=TILT_SSH)

    def describe(self) -> dict:
        """A JSON-serialisable description, for output metadata."""
        return {"mode": "ssh", "field": self.field.describe()}


class RecordWindow:
    """The two time records of a gridded field that one model's steps interpolate between.

    A window belongs to one model (see :class:`floedem.forcing.fields.StaticWindow` for the
    attributes the step reads); :meth:`prepare` loads the records a time needs. The field itself
    is never changed, so one field can serve several models.
    """

    def __init__(self, field: GriddedField, p: np.ndarray, kind: int = FIELD_GRIDDED) -> None:
        self.field = field
        self.kind = int(kind)
        self.p = np.array(p, dtype=np.float64)
        self.records = np.zeros((2, field.ny, field.nx, 2))
        self.lookup = field.lookup
        self.loaded: tuple[int, int] | None = None

    def prepare(self, time: float) -> float:
        """Load the two records bracketing ``time`` (s); returns the second record's time."""
        f = self.field
        k = f.record_index(float(time))
        if self.loaded != (k, k + 1):
            if self.loaded is not None and self.loaded[1] == k:
                self.records[0] = self.records[1]
            else:
                self.records[0] = f.read_record(k)
            self.records[1] = f.read_record(k + 1)
            self.loaded = (k, k + 1)
            self.p[GRID_T0] = f.times[k]
            self.p[GRID_INV_DT] = 1.0 / (f.times[k + 1] - f.times[k])
        return float(f.times[k + 1])

    def sample_with_status(
        self, x: np.ndarray, y: np.ndarray, t: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Interpolated pair (n, 2) and status (n,) at (x, y) (m), time t (s), as in the step."""
        self.prepare(t)
        x = np.ascontiguousarray(np.atleast_1d(x), dtype=float)
        y = np.ascontiguousarray(np.atleast_1d(y), dtype=float)
        out = np.empty((len(x), 2))
        status = np.empty(len(x), dtype=np.int64)
        sample_pairs(self.p, self.records, self.lookup, x, y, float(t), out, status)
        return out, status

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        """The pair at (x, y) (m), time t (s), shape (n, 2); InputError where it is missing."""
        out, status = self.sample_with_status(x, y, t)
        bad = np.flatnonzero(status != STATUS_OK)
        if bad.size:
            k = bad[0]
            raise InputError(
                self.field.problem_message(
                    int(status[k]),
                    t,
                    float(np.atleast_1d(x)[k]),
                    float(np.atleast_1d(y)[k]),
                    bad.size,
                )
            )
        return out

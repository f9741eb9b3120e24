"""The grid of an ice field: which record, which coordinates, where it is. Units: m, degrees.

An ice chart or model field comes on one of four kinds of grid, told apart by its variable's
dimensions and attributes (CF conventions):

- ``"lonlat"``: 1-D longitude/latitude axes (degrees);
- ``"projected"``: 1-D x/y axes (``xc``/``yc``, ``x``/``y``, ... in their ``units``: m, km)
  with a ``grid_mapping`` variable (e.g. OSI-SAF's ``Polar_Stereographic_Grid``, NSIDC's
  ``crs``) that pyproj reads (``pyproj.CRS.from_cf``); where the file also has 2-D lat/lon,
  they are checked against the grid mapping, so that axes in km labelled as m, or a wrong
  mapping, are caught and named;
- ``"curvilinear"``: 2-D lat/lon coordinates and no grid mapping (a model's own grid);
  sampled by linear interpolation on the triangulated grid points in the model plane;
- ``"plane"``: 1-D x/y axes with no grid mapping: the model plane's own coordinates (m), as
  when the file was written in ``domain.crs``.

The grid mapping is read and checked by :mod:`floedem.forcing.grids`, as for the forcing files.

The record used is the one nearest a given time (or a given index); :class:`IceGrid.record`
says which, for the run's metadata.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.geometry import Polygon

from floedem.errors import InputError
from floedem.forcing.file_units import si_units, written_units
from floedem.forcing.grids import (
    check_against_lonlat,
    coordinate_2d,
    grid_crs,
    grid_transformers,
    mapping_label,
)
from floedem.forcing.names import COORDINATE_NAMES

if TYPE_CHECKING:
    import xarray as xr

    from floedem.setup.projection import MapProjection

OUTLINE_POINTS = 64
"""Points per edge of a grid's outline drawn in the plane (its edges may be curves there)."""


@dataclass
class IceGrid:
    """Where the values of one 2-D ice field lie.

    ``xs``, ``ys``: 1-D axes in the file's order (degrees for "lonlat", m otherwise; for
    "curvilinear" the plane x, y (m) of every grid point, flattened); ``to_grid(x, y)`` maps
    plane points (m) to the grid's coordinates, ``from_grid`` back; ``record`` describes the
    record read.
    """

    kind: str
    axes: tuple[str, str]
    xs: np.ndarray
    ys: np.ndarray
    to_grid: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
    from_grid: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
    crs_name: str = ""
    record: str = ""

    def describe(self) -> str:
        """The grid in words, for messages."""
        xa, ya = self.axes
        if self.kind == "curvilinear":
            return f"curvilinear grid ({xa}, {ya}) of {self.xs.size} points"
        unit = "deg" if self.kind == "lonlat" else "m"
        crs = f" in {self.crs_name}" if self.crs_name else ""
        return (
            f"{self.kind} grid{crs}: {xa} {self.xs.min():.6g} to {self.xs.max():.6g} {unit}, "
            f"{ya} {self.ys.min():.6g} to {self.ys.max():.6g} {unit}"
        )

    def covers(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """True where plane points (m) lie within the grid."""
        if self.kind == "curvilinear":
            return self._triangulation().find_simplex(np.column_stack([x, y])) >= 0
        gx, gy = self.to_grid(np.asarray(x, float), np.asarray(y, float))
        return (
            (gx >= self.xs.min()) & (gx <= self.xs.max()) & (gy >= self.ys.min())
            & (gy <= self.ys.max())
        )  # fmt: skip

    def outline(self) -> Polygon:
        """The grid's coverage as a polygon in the plane (m)."""
        if self.kind == "curvilinear":
            return shapely.MultiPoint(np.column_stack([self.xs, self.ys])).convex_hull
        x0, x1, y0, y1 = self.xs.min(), self.xs.max(), self.ys.min(), self.ys.max()
        t = np.linspace(0.0, 1.0, OUTLINE_POINTS, endpoint=False)
        ex = np.concatenate([x0 + t * (x1 - x0), np.full_like(t, x1), x1 - t * (x1 - x0),
                             np.full_like(t, x0)])  # fmt: skip
        ey = np.concatenate([np.full_like(t, y0), y0 + t * (y1 - y0), np.full_like(t, y1),
                             y1 - t * (y1 - y0)])  # fmt: skip
        px, py = self.from_grid(ex, ey)
        return Polygon(np.column_stack([px, py]))

    def _triangulation(self):
        from scipy.spatial import Delaunay

        if getattr(self, "_delaunay", None) is None:
            self._delaunay = Delaunay(np.column_stack([self.xs, self.ys]))
        return self._delaunay

    def sampler(self, values: np.ndarray) -> Callable[[np.ndarray, np.ndarray], np.ndarray]:
        """Linear interpolation of ``values`` (ny, nx, the file's order) at plane points (m):
        bilinear on 1-D axes, on the triangulated points for a curvilinear grid; NaN outside
        the grid and in cells with a NaN node."""
        from scipy.interpolate import LinearNDInterpolator, RegularGridInterpolator

        values = np.asarray(values, dtype=np.float64)
        if self.kind == "curvilinear":
            interpolate = LinearNDInterpolator(self._triangulation(), values.ravel())
            return lambda x, y: interpolate(np.column_stack([x, y]))
        if len(self.xs) < 2 or len(self.ys) < 2:
            raise InputError("ice field: needs at least 2 points along each axis")
        ix, iy = np.argsort(self.xs), np.argsort(self.ys)
        grid = RegularGridInterpolator(
            (self.ys[iy], self.xs[ix]), values[np.ix_(iy, ix)], bounds_error=False,
            fill_value=np.nan,
        )  # fmt: skip

        def sample(x, y):
            gx, gy = self.to_grid(np.asarray(x, float), np.asarray(y, float))
            return grid(np.stack([gy, gx], axis=-1))

        return sample


def _same(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Plane coordinates that are the grid's own."""
    return np.asarray(x, float), np.asarray(y, float)


def _dim_axis(ds: xr.Dataset, var: xr.DataArray, role: str, standard: str) -> str | None:
    """The dimension of ``var`` that is its ``role`` ("lon", "lat", "x", "y") axis."""
    for dim in var.dims:
        if str(dim).lower() in COORDINATE_NAMES[role]:
            return str(dim)
        if dim in ds.variables and ds[dim].attrs.get("standard_name") == standard:
            return str(dim)
    return None


def _time_dim(var: xr.DataArray) -> str | None:
    """The time dimension of ``var`` (by name), or None."""
    for dim in var.dims:
        if str(dim).lower() in COORDINATE_NAMES["time"] or "time" in str(dim).lower():
            return str(dim)
    return None


def select_record(
    var: xr.DataArray, time, time_index: int | None, source: str
) -> tuple[xr.DataArray, str]:
    """``var`` at one record: the one nearest ``time`` (ISO text or datetime64), else
    ``time_index``, else the first; and the record in words ("2026-01-10T00:00:00, record 3
    of 5")."""
    dim = _time_dim(var)
    if dim is None:
        return var, "no time axis"
    size = var.sizes[dim]
    values = var[dim].values if dim in var.coords else None
    dated = values is not None and np.issubdtype(values.dtype, np.datetime64)
    k = 0
    if time is not None and size > 1:
        if not dated:
            raise InputError(
                f"ice field {source}: its time axis {dim!r} has no dates (no CF units such "
                "as 'days since 2020-01-01'), so the record nearest a time cannot be found; "
                "give the record's index instead (domain.ice_time_index)"
            )
        target = np.datetime64(time, "s")
        k = int(np.argmin(np.abs(values.astype("datetime64[s]") - target)))
    elif time_index is not None:
        if not -size <= time_index < size:
            raise InputError(
                f"ice field {source}: time_index {time_index} outside the {size} times of the file"
            )
        k = time_index % size
    when = str(np.datetime_as_string(values[k], unit="s")) if dated else f"{dim} index {k}"
    return var.isel({dim: k}), f"{when}, record {k + 1} of {size}"


def _projected_axis(ds: xr.Dataset, name: str, role: str, source: str, units) -> np.ndarray:
    """A projected axis (``name``) in m, from its units (m, km, ...) or the declared ones."""
    attrs = ds[name].attrs if name in ds.variables else {}
    conversion = si_units(
        written_units(attrs),
        units.get(role),
        "length",
        f"ice field {source}, projected coordinate {name!r}",
        f"units={{{role!r}: 'm'}} (in a configuration domain.ice_units = {{{role} = 'm'}})",
    )
    return conversion(np.asarray(ds[name].values, dtype=np.float64))


def field_grid(
    ds: xr.Dataset,
    var: xr.DataArray,
    source: str,
    projection: MapProjection | None,
    units,
) -> tuple[xr.DataArray, IceGrid]:
    """``var`` (2-D, already at one record) ordered (y, x), and its :class:`IceGrid`."""
    lon = _dim_axis(ds, var, "lon", "longitude")
    lat = _dim_axis(ds, var, "lat", "latitude")
    x = _dim_axis(ds, var, "x", "projection_x_coordinate")
    y = _dim_axis(ds, var, "y", "projection_y_coordinate")
    if lon and lat:
        return _lonlat_grid(var, (lon, lat), source, projection)
    if not (x and y) and var.ndim == 2:
        y, x = (str(d) for d in var.dims)
    lon2, lat2 = coordinate_2d(ds, var, "lon"), coordinate_2d(ds, var, "lat")
    if not (x and y):
        raise InputError(
            f"ice field {source}: variable {var.name!r} has dimensions {list(var.dims)}; it "
            "needs 1-D lon/lat axes, x/y axes (m, km) or 2-D lat/lon coordinates"
        )
    var = var.transpose(y, x)
    found = grid_crs(ds, var, f"ice field {source}")
    if found is not None and x in ds.variables and y in ds.variables:
        return var, _projected_grid(ds, var, found, (x, y), source, projection, units)
    has_axes = x in ds.variables and y in ds.variables
    if lon2 and lat2 and (projection is not None or not has_axes):
        return var, _curvilinear_grid(ds, var, (lon2, lat2), (x, y), source, projection)
    if not has_axes:
        raise InputError(
            f"ice field {source}: variable {var.name!r} has dimensions ({y}, {x}) without "
            "coordinate values, and no 2-D lat/lon; the grid cannot be placed"
        )
    xs = _projected_axis(ds, x, "x", source, units)
    ys = _projected_axis(ds, y, "y", source, units)
    return var, IceGrid("plane", (x, y), xs, ys, _same, _same)


def _lonlat_grid(var, axes, source, projection):
    xa, ya = axes
    if projection is None:
        raise InputError(f"ice field {source}: on lon/lat axes ({xa!r}, {ya!r}); give a projection")
    var = var.transpose(ya, xa)
    xs = np.asarray(var[xa].values, dtype=np.float64)
    ys = np.asarray(var[ya].values, dtype=np.float64)
    return var, IceGrid("lonlat", (xa, ya), xs, ys, projection.to_lonlat, projection.to_plane)


def _projected_grid(ds, var, found, axes, source, projection, units) -> IceGrid:
    crs, mapping = found
    label = mapping_label(crs, mapping)
    x, y = axes
    xs = _projected_axis(ds, x, "x", source, units)
    ys = _projected_axis(ds, y, "y", source, units)
    check_against_lonlat(ds, var, crs, xs, ys, axes, f"ice field {source}", mapping)
    if projection is None:
        return IceGrid("projected", axes, xs, ys, _same, _same, label)
    forward, inverse = grid_transformers(crs)

    def to_grid(px, py):
        gx, gy = forward.transform(*projection.to_lonlat(px, py))
        return np.asarray(gx, float), np.asarray(gy, float)

    def from_grid(gx, gy):
        return projection.to_plane(*inverse.transform(np.asarray(gx, float), gy))

    return IceGrid("projected", axes, xs, ys, to_grid, from_grid, label)


def _curvilinear_grid(ds, var, names, axes, source, projection) -> IceGrid:
    if projection is None:
        raise InputError(
            f"ice field {source}: on a curvilinear grid (2-D {names[0]}/{names[1]}); give a "
            "projection"
        )
    xa, ya = axes
    lon = np.asarray(ds[names[0]].transpose(ya, xa).values, dtype=np.float64)
    lat = np.asarray(ds[names[1]].transpose(ya, xa).values, dtype=np.float64)
    if not (np.isfinite(lon).all() and np.isfinite(lat).all()):
        raise InputError(
            f"ice field {source}: 2-D {names[0]}/{names[1]} have missing values; every grid "
            "point needs its position"
        )
    px, py = projection.to_plane(lon.ravel(), lat.ravel())
    return IceGrid("curvilinear", names, px, py, _same, _same)

"""Where a file's grid lies on the Earth and in the model plane. Units: m, degrees.

Shared by the forcing files (:mod:`floedem.forcing.gridded`) and the ice reader
(:mod:`floedem.setup.ice_grid`):

- :func:`grid_crs` reads a variable's CF ``grid_mapping`` with pyproj (``pyproj.CRS.from_cf``),
  :func:`check_against_lonlat` checks it (and the axes' units) against the file's 2-D lat/lon,
  :func:`coordinate_2d` finds those;
- :func:`grid_axes_in_plane` gives the plane directions of a projected grid's x and y axes;
- :func:`curvilinear_lookup` maps plane points to fractional (i, j) indices on a curvilinear grid
  (2-D node positions) and gives the plane directions of its i and j axes there;
- :func:`components_frame` says from CF standard names whether a file's vector components are
  eastward/northward or along its grid's x/y.

Messages start with ``where``, the caller's name for the file ("ice field 'a.nc'", "wind files:
'b.nc'").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import numpy as np

from floedem.errors import InputError
from floedem.forcing.names import COORDINATE_NAMES

if TYPE_CHECKING:
    import pyproj
    import xarray as xr

GRID_CHECK_CELLS = 0.5
"""2-D lat/lon and the grid mapping may disagree by this many grid cells before it is an error."""
MAX_TRIANGLE_SPAN = 2
"""Most grid steps along i or j between the corners of a triangle of a curvilinear grid's
nodes that lies on the grid whatever its shape (Delaunay triangles of a smooth grid join
neighbours); see :func:`grid_triangles`."""
ROUND_TRIP_SIDES = 0.1
"""How far (in its longest side) from a triangle's centroid the grid may put the mean index of
its corners, for a triangle whose corners are farther apart in index to be on the grid."""
AXIS_STEP = 10.0
"""Step (m, in the file's projected coordinates) of the central differences that find its grid
axes in the plane."""
NEIGHBOURS = tuple((dy, dx) for dy in (-1, 0, 1) for dx in (-1, 0, 1) if dy or dx)
"""The eight neighbours (dy, dx) of a node."""
LONGITUDE_UNITS_2D = ("degrees_east", "degree_east", "degree_e", "degrees_e")
LATITUDE_UNITS_2D = ("degrees_north", "degree_north", "degree_n", "degrees_n")


def coordinate_2d(ds: xr.Dataset, var: xr.DataArray, role: str) -> str | None:
    """A 2-D longitude or latitude variable on the grid of ``var`` (by name, standard name or
    CF units, as CICE's TLON/TLAT in degrees_east/degrees_north, NEMO's nav_lon/nav_lat)."""
    standard = "longitude" if role == "lon" else "latitude"
    units = LONGITUDE_UNITS_2D if role == "lon" else LATITUDE_UNITS_2D
    for name in ds.variables:
        c = ds[name]
        if c.ndim != 2 or not set(c.dims) <= set(var.dims):
            continue
        if (
            str(name).lower() in COORDINATE_NAMES[role]
            or c.attrs.get("standard_name") == standard
            or str(c.attrs.get("units", "")).strip().lower() in units
        ):
            return str(name)
    return None


def grid_mapping_of(var: xr.DataArray) -> str | None:
    """The name of the variable's CF ``grid_mapping`` variable, or None."""
    mapping = var.attrs.get("grid_mapping") or var.encoding.get("grid_mapping")
    return str(mapping).split(":")[0].strip() if mapping else None


def grid_crs(ds: xr.Dataset, var: xr.DataArray, where: str) -> tuple[pyproj.CRS, str] | None:
    """The pyproj CRS of the variable's ``grid_mapping`` and the mapping's name (None if the
    variable has none); an InputError if it is missing, unreadable or not a projection."""
    import pyproj

    mapping = grid_mapping_of(var)
    if mapping is None:
        return None
    if mapping not in ds.variables:
        raise InputError(
            f"{where}: variable {var.name!r} names grid_mapping {mapping!r}, but the "
            f"file has no such variable (it has {sorted(map(str, ds.variables))})"
        )
    try:
        crs = pyproj.CRS.from_cf(dict(ds[mapping].attrs))
    except (pyproj.exceptions.CRSError, KeyError, ValueError) as exc:
        raise InputError(
            f"{where}: grid_mapping variable {mapping!r} does not describe a "
            f"coordinate system pyproj understands ({exc}); it needs CF attributes such as "
            "grid_mapping_name, straight_vertical_longitude_from_pole, standard_parallel, "
            "semi_major_axis (or crs_wkt)"
        ) from None
    if not crs.is_projected:
        raise InputError(
            f"{where}: grid_mapping {mapping!r} is not a projection "
            f"({crs.name}); x/y axes need a projected grid mapping"
        )
    return crs, mapping


def mapping_label(crs: pyproj.CRS, mapping: str) -> str:
    """A grid mapping in words: its variable and its CF grid_mapping_name."""
    return f"{mapping} ({crs.to_cf().get('grid_mapping_name', crs.name)})"


def grid_transformers(crs: pyproj.CRS) -> tuple[pyproj.Transformer, pyproj.Transformer]:
    """Transformers lon/lat (degrees, WGS 84) -> the grid's x/y (m) and back (always x first)."""
    import pyproj

    return (
        pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True),
        pyproj.Transformer.from_crs(crs, "EPSG:4326", always_xy=True),
    )


def check_against_lonlat(
    ds: xr.Dataset,
    var: xr.DataArray,
    crs: pyproj.CRS,
    xs: np.ndarray,
    ys: np.ndarray,
    axes: tuple[str, str],
    where: str,
    mapping: str,
) -> None:
    """Refuse a grid mapping (or axis units) that disagrees with the file's 2-D lat/lon.

    ``xs``, ``ys``: the axes (m) in the file's order; ``axes``: the x and y dimensions.
    """
    lon_name, lat_name = coordinate_2d(ds, var, "lon"), coordinate_2d(ds, var, "lat")
    if lon_name is None or lat_name is None:
        return
    xa, ya = axes
    lon = ds[lon_name].transpose(ya, xa).values
    lat = ds[lat_name].transpose(ya, xa).values
    gx, gy = grid_transformers(crs)[0].transform(lon, lat)
    X, Y = np.meshgrid(xs, ys)
    spacing = min(np.min(np.abs(np.diff(xs))), np.min(np.abs(np.diff(ys))))
    miss = np.hypot(gx - X, gy - Y)
    worst = float(np.nanmax(miss))
    if worst > GRID_CHECK_CELLS * spacing:
        j, i = np.unravel_index(int(np.nanargmax(miss)), miss.shape)
        raise InputError(
            f"{where}: the grid mapping {mapping!r} puts ({xa}, {ya}) = "
            f"({X[j, i]:.6g}, {Y[j, i]:.6g}) m {worst / 1e3:.6g} km from the point the file's "
            f"{lon_name}/{lat_name} give ({lon[j, i]:.4f} E, {lat[j, i]:.4f} N); check the "
            f"units of {xa}/{ya} (km or m) and the grid mapping's parameters"
        )


def components_frame(standard_names: Sequence[str]) -> str | None:
    """The frame of a vector's components that their CF standard names say: "east_north" for
    eastward/northward (``eastward_wind``), "grid" for x/y (``sea_water_x_velocity``,
    ``x_wind``, ``sea_ice_x_displacement``), None if they say neither or disagree."""
    frames = set()
    for name in standard_names:
        words = str(name).lower().split("_")
        if "eastward" in words or "northward" in words:
            frames.add("east_north")
        elif "x" in words or "y" in words:
            frames.add("grid")
        else:
            frames.add(None)
    return frames.pop() if len(frames) == 1 else None


def unit_vectors(ax: np.ndarray, ay: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(ax, ay) normalised to unit length."""
    norm = np.hypot(ax, ay)
    return ax / norm, ay / norm


def grid_axes_in_plane(
    to_plane: Callable[[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]],
    gx: np.ndarray,
    gy: np.ndarray,
) -> tuple[np.ndarray, ...]:
    """Plane unit vectors (x1, y1, x2, y2) of a projected grid's +x and +y axes at its points
    (gx, gy) (m), by central differences through ``to_plane`` (grid x/y -> plane x/y, m)."""
    h = AXIS_STEP
    xa, ya = to_plane(gx + h, gy)
    xb, yb = to_plane(gx - h, gy)
    xc, yc = to_plane(gx, gy + h)
    xd, yd = to_plane(gx, gy - h)
    return (*unit_vectors(xa - xb, ya - yb), *unit_vectors(xc - xd, yc - yd))


def node_bilinear(values: np.ndarray, fi: np.ndarray, fj: np.ndarray) -> np.ndarray:
    """Bilinear interpolation of node values (ny, nx) at fractional indices (fi along the
    second axis, fj the first), clamped to the grid; NaN where fi or fj is NaN."""
    ny, nx = values.shape
    out = np.full(np.shape(fi), np.nan)
    ok = np.isfinite(fi) & np.isfinite(fj)
    a = np.clip(fi[ok], 0.0, nx - 1)
    b = np.clip(fj[ok], 0.0, ny - 1)
    i = np.minimum(a.astype(np.int64), nx - 2)
    j = np.minimum(b.astype(np.int64), ny - 2)
    sx, sy = a - i, b - j
    low = (1.0 - sx) * values[j, i] + sx * values[j, i + 1]
    high = (1.0 - sx) * values[j + 1, i] + sx * values[j + 1, i + 1]
    out[ok] = (1.0 - sy) * low + sy * high
    return out


def extend_edges(values: np.ndarray, passes: int = 3) -> np.ndarray:
    """A 2-D field with its NaN nodes next to finite ones extrapolated linearly.

    Each pass gives every NaN node with two finite nodes in a row beyond it (along x, y or a
    diagonal) the mean of their linear extrapolations 2 a1 - a2; more passes reach into the
    corners.
    """
    out = np.array(values, dtype=float)
    for _ in range(passes):
        padded = np.pad(out, 2, constant_values=np.nan)
        total = np.zeros_like(out)
        count = np.zeros_like(out)
        ny, nx = out.shape
        for dy, dx in NEIGHBOURS:
            a1 = padded[2 + dy : 2 + dy + ny, 2 + dx : 2 + dx + nx]
            a2 = padded[2 + 2 * dy : 2 + 2 * dy + ny, 2 + 2 * dx : 2 + 2 * dx + nx]
            ok = np.isfinite(a1) & np.isfinite(a2)
            total += np.where(ok, 2.0 * a1 - a2, 0.0)
            count += ok
        fill = np.isnan(out) & (count > 0)
        out[fill] = total[fill] / count[fill]
    return out


def curvilinear_lookup(
    node_x: np.ndarray, node_y: np.ndarray, x: np.ndarray, y: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Fractional indices (fi, fj) on a curvilinear grid of plane points (x, y) (m, 2-D), and
    the plane unit vectors (x1, y1, x2, y2) of its i and j axes there.

    ``node_x``, ``node_y`` (ny, nx): the plane positions of the grid's nodes. The index fields
    are interpolated linearly on the Delaunay triangulation of the nodes (scipy's Delaunay,
    barycentric weights as in LinearNDInterpolator); points beyond its hull, or in a triangle
    that is not the grid's (:func:`grid_triangles`), are NaN; then :func:`extend_edges`
    extrapolates the indices a lookup node or so past that edge, so that the bilinear lookup
    covers the grid to its edge (the polyline through its edge nodes). The axes are the
    bilinear interpolants of the node positions' differences along i and j.
    """
    from scipy.spatial import Delaunay

    ny, nx = node_x.shape
    j, i = np.mgrid[0:ny, 0:nx]
    index = np.column_stack([i.ravel(), j.ravel()]).astype(float)
    triangles = Delaunay(np.column_stack([node_x.ravel(), node_y.ravel()]))
    points = np.column_stack([x.ravel(), y.ravel()])
    simplex = triangles.find_simplex(points)
    on = simplex >= 0
    on[on] = grid_triangles(index, triangles.simplices, node_x, node_y)[simplex[on]]
    # barycentric weights in each point's triangle, as scipy's LinearNDInterpolator (which
    # is ~100 times slower on a lookup table of 1e6 nodes with many beyond the hull)
    affine = triangles.transform[simplex[on]]
    b = np.einsum("mij,mj->mi", affine[:, :2], points[on] - affine[:, 2])
    weights = np.column_stack([b, 1.0 - b.sum(axis=1)])
    found = np.full(points.shape, np.nan)
    found[on] = np.einsum("mk,mkc->mc", weights, index[triangles.simplices[simplex[on]]])
    fi, fj = (extend_edges(found[:, k].reshape(x.shape)) for k in (0, 1))
    differences = [np.gradient(c, axis=a) for a in (1, 0) for c in (node_x, node_y)]
    xi, yi, xj, yj = (node_bilinear(d, fi, fj) for d in differences)
    return fi, fj, *unit_vectors(xi, yi), *unit_vectors(xj, yj)


def grid_triangles(
    index: np.ndarray, simplices: np.ndarray, node_x: np.ndarray, node_y: np.ndarray
) -> np.ndarray:
    """Which triangles (``simplices``, (m, 3) node numbers) of a curvilinear grid's nodes lie on
    the grid; ``index`` (n, 2): the nodes' (i, j).

    A Delaunay triangle that spans a concave edge (a bay between the nodes' convex hull and the
    grid's edge) has its corners on that edge (all at i = 0, i = nx - 1, j = 0 or j = ny - 1),
    or on two edges around a corner, far apart in index. A triangle is on the grid unless its
    corners are all on one edge, and if they lie within :data:`MAX_TRIANGLE_SPAN` steps of one
    another along i and j, or the grid's bilinear map puts the mean of their indices within
    :data:`ROUND_TRIP_SIDES` of its longest side of its centroid (sheared or stretched cells,
    whose Delaunay triangles join nodes farther apart).
    """
    corners = index[simplices]
    ny, nx = node_x.shape
    on_edge = [
        (corners[:, :, k] == end).all(axis=1) for k, n in ((0, nx), (1, ny)) for end in (0, n - 1)
    ]
    span = np.ptp(corners, axis=1).max(axis=1)
    mean = corners.mean(axis=1)
    xy = np.stack([node_x.ravel()[simplices], node_y.ravel()[simplices]], axis=-1)
    centre = xy.mean(axis=1)
    miss = np.hypot(
        node_bilinear(node_x, mean[:, 0], mean[:, 1]) - centre[:, 0],
        node_bilinear(node_y, mean[:, 0], mean[:, 1]) - centre[:, 1],
    )
    longest = np.linalg.norm(xy - np.roll(xy, 1, axis=1), axis=-1).max(axis=1)
    bay = np.logical_or.reduce(on_edge)
    return ~bay & ((span <= MAX_TRIANGLE_SPAN) | (miss <= ROUND_TRIP_SIDES * longest))

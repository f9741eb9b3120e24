"""Initial ice for real seas: particles on a lattice over an ice area, at sea. Units: m, degrees.

Two ways to place the ice:

- :func:`ice_in_polygon`: uniform concentration N and thickness h over a polygon;
- :func:`ice_from_field`: N and h sampled (bilinearly) from a concentration / thickness field in
  a NetCDF file, on a longitude/latitude or projected (x, y in m or km) rectilinear grid. The
  variables' ``units`` attributes say what they are in (thickness in m, cm, ...; concentration
  as a fraction "1" or in "%"), converted with cf-units (:mod:`floedem.forcing.file_units`); a
  concentration without units is in percent when all its values lie in 0-100 and more than one
  passes 1.5. Concentrations above 100% or below 0 are refused, never capped.

Either way the particles (diameter D) sit on a square or hexagonal lattice of spacing D (as
:func:`lattice_positions`), are kept only inside the ice area, off land
and at least D/2 from every wall, and get the mass rho_i h N pi D^2/4.

Example::

    from floedem.setup.geography import Coastline
    from floedem.setup.initial_ice import ice_from_field
    from floedem.setup.projection import MapProjection

    projection = MapProjection(lon_0=120.5, lat_0=39.0)
    coast = Coastline.from_file("bohai.geojson", projection, tolerance=250.0)
    walls, opens = coast.boundaries((-150e3, -200e3, 150e3, 200e3), open_sides=("east",))
    state = ice_from_field("ice.nc", diameter=2000.0, projection=projection,
                           coastline=coast, walls=walls)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
import shapely
from shapely.geometry import Polygon, box
from shapely.geometry.base import BaseGeometry

from floedem.boundaries import Walls
from floedem.errors import InputError
from floedem.forcing.file_units import UnitConversion, si_units, written_units
from floedem.forcing.gridded import fill_missing
from floedem.forcing.names import COORDINATE_NAMES, VARIABLE_NAMES, find_variable
from floedem.neighbours import wall_features_near
from floedem.parameters import ICE_DENSITY
from floedem.setup.geography import Coastline
from floedem.setup.projection import MapProjection
from floedem.state import ParticleState

if TYPE_CHECKING:
    import xarray as xr


ICE_EDGE_CONCENTRATION = 0.15
"""Default threshold: field cells with a lower concentration (-) get no particle (the usual
15% ice edge)."""

PERCENT = 100.0
"""Percent per unit fraction."""

PERCENT_EVIDENCE = 1.5
"""A concentration without units is in percent if its values lie in 0-100 and pass this."""

FRACTION_SLACK = 1e-6
"""Round-off allowed outside [0, 1] in a concentration (as a fraction); clipped to [0, 1]."""

ICE_UNIT_KEYS = ("concentration", "thickness", "x", "y")
"""Keys of the ``units`` of :func:`ice_from_field`."""


# ------------------------------------------------------------------------------ placing --
def lattice_positions(
    x_min: float,
    x_max: float,
    y_min: float,
    y_max: float,
    spacing: float,
    kind: str = "square",
    jitter: float = 0.0,
    seed: int = 0,
) -> np.ndarray:
    """Centres of a lattice filling the rectangle, disks of diameter ``spacing`` inside it.

    ``kind`` is "square" (the paper's) or "hexagonal"; ``jitter`` moves each centre by a uniform
    random offset of at most that many metres in x and y (seeded, reproducible).
    """
    if not (spacing > 0 and math.isfinite(spacing)):
        raise InputError(f"lattice spacing: {spacing!r}; must be > 0 m")
    if kind not in ("square", "hexagonal"):
        raise InputError(f"lattice: {kind!r}; allowed 'square' or 'hexagonal'")
    if x_max - x_min < spacing or y_max - y_min < spacing:
        raise InputError(
            f"lattice: the area [{x_min}, {x_max}] x [{y_min}, {y_max}] m is smaller than one "
            f"particle of diameter {spacing} m"
        )
    r = 0.5 * spacing
    row_step = spacing if kind == "square" else spacing * math.sqrt(3.0) / 2.0
    ny = math.floor((y_max - y_min - spacing) / row_step + 1e-9) + 1
    rows = []
    for k in range(ny):
        shift = r if (kind == "hexagonal" and k % 2) else 0.0
        nx = math.floor((x_max - x_min - spacing - shift) / spacing + 1e-9) + 1
        xs = x_min + r + shift + spacing * np.arange(nx)
        rows.append(np.column_stack([xs, np.full(nx, y_min + r + k * row_step)]))
    pts = np.vstack(rows)
    if jitter:
        rng = np.random.default_rng(seed)
        pts = pts + rng.uniform(-jitter, jitter, size=pts.shape)
    return pts


def _no_wall_within(position: np.ndarray, diameter: float, walls: Walls | None) -> np.ndarray:
    """True where no wall segment or end is closer than D/2 to the particle centre."""
    n = len(position)
    if walls is None or walls.count == 0 or n == 0:
        return np.ones(n, dtype=bool)
    features = np.full((n, 1), -1, dtype=np.int64)
    counts = np.zeros(n, dtype=np.int64)
    diameters = np.full(n, float(diameter))
    wall_features_near(
        np.ascontiguousarray(position, dtype=np.float64),
        diameters,
        np.ones(n, dtype=np.bool_),
        0.0,
        walls.segments,
        walls.vertices(),
        features,
        counts,
    )
    return counts == 0


def _check_positive(name: str, value: float) -> float:
    if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
        raise InputError(f"{name}: {value!r}; must be a finite number > 0")
    return float(value)


def lattice_at_sea(
    area: BaseGeometry,
    diameter: float,
    *,
    coastline: Coastline | None = None,
    walls: Walls | None = None,
    lattice: str = "square",
) -> np.ndarray:
    """Lattice centres (m) inside ``area``, off the coastline's land, >= D/2 from ``walls``."""
    diameter = _check_positive("diameter", diameter)
    if area.is_empty or area.area <= 0:
        raise InputError("ice area: empty (it has no area)")
    x0, y0, x1, y1 = area.bounds
    if x1 - x0 < diameter or y1 - y0 < diameter:
        raise InputError(
            f"ice area: its box {x1 - x0:.6g} m x {y1 - y0:.6g} m is smaller than one particle "
            f"of diameter {diameter} m"
        )
    pts = lattice_positions(x0, x1, y0, y1, diameter, lattice)
    keep = shapely.contains_xy(area, pts[:, 0], pts[:, 1])
    if coastline is not None:
        keep &= ~coastline.on_land(pts[:, 0], pts[:, 1])
    pts = pts[keep]
    pts = pts[_no_wall_within(pts, diameter, walls)]
    if not len(pts):
        raise InputError(
            "ice area: no particle fits (the area is on land, narrower than one diameter, or "
            "closer than D/2 to walls everywhere)"
        )
    return pts


def _as_polygon(area, name: str = "ice area") -> BaseGeometry:
    if isinstance(area, BaseGeometry):
        return area
    try:
        return Polygon(np.asarray(area, dtype=float))
    except (ValueError, TypeError) as exc:
        raise InputError(
            f"{name}: {exc}; give a shapely polygon or a list of (x, y) corners (m)"
        ) from None


def ice_in_polygon(
    area: BaseGeometry | list[tuple[float, float]],
    diameter: float,
    concentration: float,
    thickness: float,
    *,
    coastline: Coastline | None = None,
    walls: Walls | None = None,
    lattice: str = "square",
    ice_density: float = ICE_DENSITY,
) -> ParticleState:
    """Particles of uniform D (m), N (-) and h (m) on a lattice over ``area`` (plane, m).

    Example: ``ice_in_polygon([(0, 0), (50e3, 0), (0, 40e3)], 1000.0, 0.8, 0.2,
    coastline=coast, walls=walls)``.
    """
    if not (0 < concentration <= 1):
        raise InputError(f"concentration: {concentration!r}; allowed range (0, 1]")
    _check_positive("thickness", thickness)
    pts = lattice_at_sea(
        _as_polygon(area), diameter, coastline=coastline, walls=walls, lattice=lattice
    )
    return ParticleState.from_floes(pts, diameter, concentration, thickness, ice_density)


# ----------------------------------------------------------------------- field reading --
def _open(path: str | Path | xr.Dataset) -> xr.Dataset:
    import xarray as xr  # here, so that runs without an ice field do not load xarray

    if isinstance(path, xr.Dataset):
        return path
    path = Path(path)
    if not path.is_file():
        raise InputError(f"ice field file {str(path)!r} does not exist")
    try:
        return xr.load_dataset(path)
    except (OSError, ValueError) as exc:
        raise InputError(f"ice field file {str(path)!r}: not readable as NetCDF ({exc})") from None


def _axis(ds: xr.Dataset, var: xr.DataArray, names: tuple[str, ...], standard: str) -> str | None:
    for dim in var.dims:
        coord = ds[dim] if dim in ds.variables else None
        if str(dim).lower() in names:
            return str(dim)
        if coord is not None and coord.attrs.get("standard_name") == standard:
            return str(dim)
    return None


def _field_2d(ds: xr.Dataset, name: str, time_index: int, source: str):
    """(values (ny, nx), x axis name, y axis name, geographic?) of a variable."""
    var = ds[name]
    lon = _axis(ds, var, COORDINATE_NAMES["lon"], "longitude")
    lat = _axis(ds, var, COORDINATE_NAMES["lat"], "latitude")
    x = _axis(ds, var, COORDINATE_NAMES["x"], "projection_x_coordinate")
    y = _axis(ds, var, COORDINATE_NAMES["y"], "projection_y_coordinate")
    if lon and lat:
        xa, ya, geographic = lon, lat, True
    elif x and y:
        xa, ya, geographic = x, y, False
    else:
        raise InputError(
            f"ice field {source}: variable {name!r} has dimensions {list(var.dims)}; it needs "
            "1-D lon/lat (or x/y in m) axes among them"
        )
    for dim in var.dims:
        if dim in (xa, ya):
            continue
        if var.sizes[dim] == 1:
            var = var.isel({dim: 0})
        elif "time" in str(dim).lower():
            if not -var.sizes[dim] <= time_index < var.sizes[dim]:
                raise InputError(
                    f"ice field {source}: time_index {time_index} outside the {var.sizes[dim]} "
                    "times of the file"
                )
            var = var.isel({dim: time_index})
        else:
            raise InputError(
                f"ice field {source}: variable {name!r} has an extra dimension {dim!r} of "
                f"length {var.sizes[dim]}; allowed: lon/lat (or x/y) and time"
            )
    var = var.transpose(ya, xa)
    return var, xa, ya, geographic


def _sorted_axes(var: xr.DataArray, xa: str, ya: str):
    """Axes (increasing) and values of a field, in float."""
    var = var.sortby(xa).sortby(ya)
    xs = np.asarray(var[xa].values, dtype=np.float64)
    ys = np.asarray(var[ya].values, dtype=np.float64)
    return xs, ys, np.asarray(var.values, dtype=np.float64)


def bilinear(xs: np.ndarray, ys: np.ndarray, values: np.ndarray, x, y) -> np.ndarray:
    """Bilinear interpolation of ``values`` (ny, nx) on increasing axes at points (x, y).

    Points outside the axes' range are NaN; NaN values (a land mask) make their cells NaN.
    """
    from scipy.interpolate import RegularGridInterpolator

    if len(xs) < 2 or len(ys) < 2:
        raise InputError("ice field: needs at least 2 points along each axis")
    interpolate = RegularGridInterpolator(
        (ys, xs), values, method="linear", bounds_error=False, fill_value=np.nan
    )
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    return interpolate(np.stack([y, x], axis=-1))


def _declare(key: str, example: str) -> str:
    """How to declare the units of ``key`` of an ice file, for messages."""
    return (
        f"units={{{key!r}: {example!r}}} (in a configuration domain.ice_units = "
        f"{{{key} = {example!r}}})"
    )


def _first_where(bad: np.ndarray, var: xr.DataArray, xa: str, ya: str) -> str:
    """Where the first True of ``bad`` (ny, nx, in the file's order) is: indices and values."""
    j, i = (int(k) for k in np.argwhere(bad)[0])
    return (
        f"first at {ya} index {j}, {xa} index {i} ({ya} = {float(var[ya].values[j]):.6g}, "
        f"{xa} = {float(var[xa].values[i]):.6g})"
    )


def _is_percent(values: np.ndarray, where: str) -> bool:
    """For a concentration without units: in percent if all values lie in 0-100 and more
    than one passes PERCENT_EVIDENCE; one value alone does not decide (an InputError)."""
    finite = values[np.isfinite(values)]
    evidence = int(np.count_nonzero(finite > PERCENT_EVIDENCE))
    if not finite.size or finite.min() < 0 or finite.max() > PERCENT or evidence == 0:
        return False
    if evidence == 1:
        raise InputError(
            f"{where}: no units, and one value alone ({finite.max():.6g}) lies above "
            f"{PERCENT_EVIDENCE}: it cannot tell a fraction from a percentage; declare the "
            f"units with {_declare('concentration', '%')} (or '1' for a fraction)"
        )
    return True


def concentration_fraction(
    values: np.ndarray,
    var: xr.DataArray,
    axes: tuple[str, str],
    where: str,
    declared: str | None = None,
) -> np.ndarray:
    """A concentration field ``values`` (ny, nx, the file's order) as a fraction (-).

    By its ``units`` (or ``declared`` ones): "1" a fraction, "%"/"percent" percent; with
    neither, by :func:`_is_percent`. Values above 100% (1 as a fraction) or below 0 are an
    InputError with their count and where the first is.
    """
    written = written_units(var.attrs)
    if written is None and declared is None:
        percent = _is_percent(values, where)
        how = "no units: read as " + ("percent" if percent else "a fraction")
        if not percent and np.nanmax(values, initial=0.0) > PERCENT:
            how += ", as values above 100 are no percentage either"
        fraction = values / PERCENT if percent else np.asarray(values, dtype=np.float64)
    else:
        conversion = si_units(written, declared, "fraction", where, "")
        percent = math.isclose(conversion.factor, 1.0 / PERCENT)
        how = f"units {conversion.text!r}"
        fraction = conversion(values)
    xa, ya = axes
    for bad, problem in (
        (fraction > 1.0 + FRACTION_SLACK, "above 100% (above 1 as a fraction)"),
        (fraction < -FRACTION_SLACK, "below 0"),
    ):
        if bad.any():
            raise InputError(
                f"{where} ({how}): {int(bad.sum())} value(s) {problem}, "
                f"{_first_where(bad, var, xa, ya)}; a concentration lies in 0-1 (0-100%): fix "
                "the file, or its units if they are wrong"
                + ("" if percent else " (percent is declared with units '%')")
            )
    return np.clip(fraction, 0.0, 1.0)


def _field_outline(xs: np.ndarray, ys: np.ndarray, geographic: bool, projection) -> Polygon:
    """The field's coverage as a polygon in the plane (m)."""
    if not geographic:
        return box(xs[0], ys[0], xs[-1], ys[-1])
    edge_x = np.concatenate([xs, np.full(len(ys), xs[-1]), xs[::-1], np.full(len(ys), xs[0])])
    edge_y = np.concatenate([np.full(len(xs), ys[0]), ys, np.full(len(xs), ys[-1]), ys[::-1]])
    px, py = projection.to_plane(edge_x, edge_y)
    return Polygon(np.column_stack([px, py]))


def _plane_axis(
    ds: xr.Dataset, name: str, role: str, source: str, units: Mapping[str, str]
) -> UnitConversion:
    """The conversion to m of a projected x or y axis, from its units (m, km, ...)."""
    attrs = ds[name].attrs if name in ds.variables else {}
    return si_units(
        written_units(attrs),
        units.get(role),
        "length",
        f"ice field {source}, projected coordinate {name!r}",
        _declare(role, "m"),
    )


def _read_field(
    ds: xr.Dataset,
    name: str,
    quantity: str,
    time_index: int,
    source: str,
    land_fill: int,
    units: Mapping[str, str],
):
    """One 2-D field in SI on increasing axes (degrees, or m), NaN nodes filled:
    (xs, ys, values, (xa, ya, lonlat)). ``quantity`` "thickness" is converted to m,
    "concentration" to a fraction (:func:`concentration_fraction`), by their units (or the
    declared ``units``)."""
    if name not in ds:
        raise InputError(f"ice field {source}: no variable {name!r}; it has {sorted(ds.data_vars)}")
    var, xa, ya, geographic = _field_2d(ds, name, time_index, source)
    where = f"ice field {source}, variable {name!r}"
    raw = np.asarray(var.values, dtype=np.float64)
    if quantity == "concentration":
        values = concentration_fraction(raw, var, (xa, ya), where, units.get("concentration"))
    else:
        conversion = si_units(
            written_units(var.attrs),
            units.get("thickness"),
            "length",
            where,
            _declare("thickness", "m"),
        )
        values = conversion(raw)
    xs, ys, values = _sorted_axes(var.copy(data=values), xa, ya)
    if not geographic:
        xs = _plane_axis(ds, xa, "x", source, units)(xs)
        ys = _plane_axis(ds, ya, "y", source, units)(ys)
    return xs, ys, fill_missing(values, land_fill), (xa, ya, geographic)


def _ice_region(area, xs, ys, axes, projection, diameter: float, source: str):
    """The plane polygon to fill with ice: ``area``, which the field must cover, or else the
    field's whole extent."""
    xa, ya, geographic = axes
    outline = _field_outline(xs, ys, geographic, projection)
    region = outline if area is None else _as_polygon(area)
    if area is not None and not outline.buffer(diameter * 1e-6).contains(region):
        raise InputError(
            f"ice field {source}: the field ({xa} {xs[0]:.6g} to {xs[-1]:.6g}, {ya} {ys[0]:.6g} "
            f"to {ys[-1]:.6g}) does not cover the whole ice area"
        )
    return region


def _ice_units(units: Mapping[str, str] | None, source: str) -> dict[str, str]:
    """The declared units of an ice file, keys checked."""
    units = dict(units or {})
    unknown = sorted(set(units) - set(ICE_UNIT_KEYS))
    if unknown:
        raise InputError(
            f"ice field {source}: unknown units key(s) {', '.join(unknown)}; allowed: "
            f"{', '.join(ICE_UNIT_KEYS)}"
        )
    return units


def ice_from_field(
    path: str | Path | xr.Dataset,
    diameter: float,
    *,
    area: BaseGeometry | list[tuple[float, float]] | None = None,
    projection: MapProjection | None = None,
    coastline: Coastline | None = None,
    walls: Walls | None = None,
    concentration_name: str | None = None,
    thickness_name: str | None = None,
    thickness: float | None = None,
    threshold: float = ICE_EDGE_CONCENTRATION,
    time_index: int = 0,
    lattice: str = "square",
    ice_density: float = ICE_DENSITY,
    land_fill: int = 0,
    units: Mapping[str, str] | None = None,
) -> ParticleState:
    """Particles with N and h sampled bilinearly from a concentration/thickness field.

    Args:
        path: NetCDF file (or an open xarray Dataset) with the fields on 1-D lon/lat axes
            (degrees; needs ``projection``) or x/y axes (plane m).
        diameter: particle diameter D (m); the lattice spacing.
        area: ice area (plane m); default the field's whole extent.
        projection: ties the plane to lon/lat; required for a lon/lat field.
        coastline, walls: particles are kept off land and at least D/2 from the walls.
        concentration_name, thickness_name: variable names; default found by common names
            (siconc, sic, ice_conc, ... / sithick, hi, sea_ice_thickness, ...) or by the CF
            standard names sea_ice_area_fraction / sea_ice_thickness.
        thickness: a uniform thickness (m) instead of a thickness variable.
        threshold: no particle where the concentration (-) is below this (or NaN).
        time_index: which time of the file, if it has a time axis.
        land_fill: extend the fields this many grid cells into NaN nodes (a land mask), so
            that ice reaches the coast (see :func:`floedem.forcing.gridded.fill_missing`).
        units: units (UDUNITS text) for variables or projected axes whose file has no
            ``units`` attribute; keys among concentration ("1" or "%"), thickness ("m",
            "cm", ...), x, y ("m", "km").

    Thickness and projected axes are read in their units (a thickness without units is an
    InputError); concentration as described in :func:`concentration_fraction`.
    """
    import xarray as xr  # a field is read here: xarray is needed from now on

    source = "dataset" if isinstance(path, xr.Dataset) else repr(str(path))
    units = _ice_units(units, source)
    ds = _open(path)
    diameter = _check_positive("diameter", diameter)
    if not (0 <= threshold < 1):
        raise InputError(f"threshold: {threshold!r}; allowed range [0, 1) (a fraction)")
    read = {"time_index": time_index, "source": source, "land_fill": land_fill, "units": units}
    c_name = concentration_name or find_variable(
        ds, *VARIABLE_NAMES["ice"]["concentration"], "concentration", f"ice field {source}"
    )
    xs, ys, c_values, (xa, ya, geographic) = _read_field(ds, c_name, "concentration", **read)
    if geographic and projection is None:
        raise InputError(f"ice field {source}: on lon/lat axes ({xa!r}, {ya!r}); give a projection")
    if thickness is None:
        h_name = thickness_name or find_variable(
            ds, *VARIABLE_NAMES["ice"]["thickness"], "thickness", f"ice field {source}"
        )
        hxs, hys, h_values, _ = _read_field(ds, h_name, "thickness", **read)
    else:
        _check_positive("thickness", thickness)
    region = _ice_region(area, xs, ys, (xa, ya, geographic), projection, diameter, source)
    pts = lattice_at_sea(region, diameter, coastline=coastline, walls=walls, lattice=lattice)
    fx, fy = projection.to_lonlat(pts[:, 0], pts[:, 1]) if geographic else pts.T
    n = bilinear(xs, ys, c_values, fx, fy)
    if thickness is None:
        h = bilinear(hxs, hys, h_values, fx, fy)
    else:
        h = np.full(len(pts), float(thickness))
    keep = np.isfinite(n) & (n >= threshold) & (n > 0) & np.isfinite(h) & (h > 0)
    if not keep.any():
        raise InputError(
            f"ice field {source}: no ice in the ice area (concentration below threshold "
            f"{threshold} or thickness not > 0 at every particle)"
        )
    return ParticleState.from_floes(pts[keep], diameter, n[keep], h[keep], ice_density)

"""Initial ice for real seas: particles on a lattice over an ice area, at sea. Units: m, degrees.

Two ways to place the ice:

- :func:`ice_in_polygon`: uniform concentration N and thickness h over a polygon;
- :func:`ice_from_field` (:func:`read_ice_field` also says what it read): N and h sampled
  (linearly) from a concentration / thickness field in a NetCDF file, on a lon/lat, projected
  (``grid_mapping``), curvilinear or plane grid (:mod:`floedem.setup.ice_grid`), at the record
  nearest a given time. The variables' ``units`` attributes say what they are in (thickness in
  m, cm, ...; concentration as a fraction "1" or in "%"), converted with cf-units
  (:mod:`floedem.forcing.file_units`); a concentration without units is in percent when all its
  values lie in 0-100 and more than one passes 1.5. Concentrations above 100% or below 0 are
  refused, never capped. A thickness variable that holds ice volume per cell area (CICE
  ``hi``, SIMIP ``sivol``) is told apart from a floe thickness (``sithick``) by its name; one
  whose name does not say what it holds needs ``thickness_kind``. A chart of concentration
  only takes its thickness from a :class:`ThicknessSource` (a number, a law in N, or another
  file).

  A chart's concentration c is a fraction of the *sea* (CICE ``aice``), while a particle's N
  is the fraction of its *disk* covered by floes, and the disks of a lattice cover only the
  packing fraction phi of the sea (:func:`packing_fraction`). With the default
  ``concentration_of="sea"`` the particles are given N = min(c / phi, 1) and the thickness
  that holds the chart's ice volume per unit sea area V (c times the floe thickness, or a
  volume per area as it is): h = V / (N phi). Where c <= phi, the particles' area fraction is
  c and h is the chart's floe thickness; where c > phi (more ice than disks can cover), N is 1
  and h is raised so that the ice volume is kept. ``concentration_of="disk"`` reads c as N
  (and h = V / c), as for a uniform ``ice_in_polygon``; then the particles hold phi times the
  chart's area and volume. docs/model.md compares the two.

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
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import shapely
from shapely.geometry import Polygon
from shapely.geometry.base import BaseGeometry

from floedem.boundaries import Walls
from floedem.errors import InputError
from floedem.forcing.file_units import si_units, written_units
from floedem.forcing.gridded import fill_missing
from floedem.forcing.names import VARIABLE_NAMES, find_variable, thickness_kind
from floedem.neighbours import wall_features_near
from floedem.parameters import ICE_DENSITY
from floedem.setup.geography import Coastline
from floedem.setup.ice_grid import IceGrid, field_grid, select_record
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

THICKNESS_LAWS = ("uniform", "concentration")
"""Laws of a thickness given as a number (see :class:`ThicknessSource`)."""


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


PACKING_FRACTION = {"square": math.pi / 4.0, "hexagonal": math.pi / (2.0 * math.sqrt(3.0))}
"""Fraction of the sea that the disks of a lattice of spacing D cover (square, hexagonal)."""
CONCENTRATION_READINGS = ("sea", "disk")
"""What a chart's concentration is a fraction of: the sea (CICE aice) or each particle's disk."""


def packing_fraction(lattice: str) -> float:
    """Fraction of the sea covered by the disks of a ``lattice`` of spacing D (-)."""
    if lattice not in PACKING_FRACTION:
        raise InputError(f"lattice: {lattice!r}; allowed 'square' or 'hexagonal'")
    return PACKING_FRACTION[lattice]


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


def _in_enclosed_pockets(pts: np.ndarray, keep: np.ndarray, walls: Walls) -> np.ndarray:
    """True for points in a region closed off by walls (an island drawn as a ring of walls):
    of the regions the walls enclose, and the one outside them all, every one but the one
    holding most of the ``keep`` points (the sea)."""
    faces, regions = walls.regions_of(pts)
    if not faces:
        return np.zeros(len(pts), dtype=bool)
    regions &= keep
    sea = int(np.argmax(regions.sum(axis=1)))
    return np.delete(regions, sea, axis=0).any(axis=0)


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
    """Lattice centres (m) inside ``area``, off land, >= D/2 from ``walls``.

    Land is the ``coastline``'s, or that of ``walls`` made by a coastline
    (:class:`floedem.setup.geography.CoastWalls`); with bare walls, regions closed off by
    walls (islands drawn as rings) other than the one holding most of the ice get none.
    """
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
    land = coastline.land if coastline is not None else getattr(walls, "land", None)
    if land is not None:
        shapely.prepare(land)
        keep &= ~shapely.intersects_xy(land, pts[:, 0], pts[:, 1])
    elif walls is not None and walls.count:
        keep &= ~_in_enclosed_pockets(pts, keep, walls)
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


def _drop_extra_dims(var: xr.DataArray, keep: int, source: str) -> xr.DataArray:
    """``var`` without its length-1 dimensions beyond the ``keep`` grid ones; an InputError
    for any other extra dimension."""
    for dim in list(var.dims):
        if var.ndim <= keep:
            break
        if var.sizes[dim] == 1:
            var = var.isel({dim: 0})
    if var.ndim > keep:
        raise InputError(
            f"ice field {source}: variable {var.name!r} has dimensions {list(var.dims)}; "
            "allowed: the grid's two (lon/lat, x/y) and time"
        )
    return var


def _read_field(
    ds: xr.Dataset,
    name: str,
    quantity: str,
    source: str,
    read: Mapping,
) -> tuple[Callable, IceGrid]:
    """One 2-D field of ``ds`` at the chosen record, in SI, NaN nodes filled
    (``read["land_fill"]`` cells): (sampler at plane points, its :class:`IceGrid`).
    ``quantity`` "thickness" is converted to m, "concentration" to a fraction
    (:func:`concentration_fraction`), by their units (or the declared ``read["units"]``)."""
    if name not in ds:
        raise InputError(f"ice field {source}: no variable {name!r}; it has {sorted(ds.data_vars)}")
    units = read["units"]
    var, record = select_record(ds[name], read["time"], read["time_index"], source)
    var = _drop_extra_dims(var, 2, source)
    var, grid = field_grid(ds, var, source, read["projection"], units)
    grid.record = record
    where = f"ice field {source}, variable {name!r}"
    raw = np.asarray(var.values, dtype=np.float64)
    if quantity == "concentration":
        values = concentration_fraction(raw, var, var.dims[::-1], where, units.get("concentration"))
    else:
        conversion = si_units(
            written_units(var.attrs), units.get("thickness"), "length", where,
            _declare("thickness", "m"),
        )  # fmt: skip
        values = conversion(raw)
    return grid.sampler(fill_missing(values, read["land_fill"])), grid


def _check_covered(grid: IceGrid, pts: np.ndarray, projection, source: str, what: str) -> None:
    """Refuse particle places outside the field's grid, naming the grid and the first place."""
    inside = grid.covers(pts[:, 0], pts[:, 1])
    if inside.all():
        return
    first = pts[~inside][0]
    place = f"x = {first[0]:.6g} m, y = {first[1]:.6g} m"
    if projection is not None:
        lon, lat = projection.to_lonlat(first[:1], first[1:])
        place += f" ({float(lon[0]):.4f} E, {float(lat[0]):.4f} N)"
    raise InputError(
        f"ice field {source}: the {what} field ({grid.describe()}) does not cover the whole "
        f"ice area: {int((~inside).sum())} of {len(pts)} particle places lie outside it, the "
        f"first at {place}; give a smaller ice area (domain.region) or a field that covers it"
    )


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


@dataclass(frozen=True)
class ThicknessSource:
    """Where the ice thickness comes from, when it is not the ice file's own variable.

    ``value`` (m) with ``law`` "uniform" (h = value) or "concentration" (h = value * N, so
    thinner ice at the ice edge, h = value in full ice); or the variable ``name`` of another
    NetCDF ``file`` (None: the ice file); ``kind`` is what that variable holds (see
    :data:`floedem.forcing.names.THICKNESS_KINDS`; None: from its name).
    """

    value: float | None = None
    law: str = "uniform"
    file: str | Path | None = None
    name: str | None = None
    kind: str | None = None

    def __post_init__(self) -> None:
        if self.law not in THICKNESS_LAWS:
            raise InputError(f"thickness law: {self.law!r}; allowed {', '.join(THICKNESS_LAWS)}")
        if self.value is not None:
            _check_positive("thickness", self.value)
            if self.file is not None:
                raise InputError("thickness: give a value or a thickness file, not both")


@dataclass
class IceFieldReading:
    """Particles placed from an ice field, and what was read, for a run's metadata."""

    state: ParticleState
    record: str
    concentration: str
    thickness: str
    grid: str

    def metadata(self) -> dict[str, str]:
        """Global attributes saying which record, variables and grid were used."""
        return {
            "ice_record": self.record,
            "ice_concentration": self.concentration,
            "ice_thickness": self.thickness,
            "ice_grid": self.grid,
        }


def _thickness_at(
    ds: xr.Dataset,
    source: str,
    spec: ThicknessSource,
    read: Mapping,
    pts: np.ndarray,
    c: np.ndarray,
) -> tuple[np.ndarray, str, str]:
    """What the chart says of the ice's thickness at the particles ``pts`` (concentration
    ``c``): the values (m), their kind ("thickness" of the floes or "volume_per_area" of the
    sea, as CICE ``hi``, SIMIP ``sivol``), and how they were found. A ratio ``"hi/aice"`` (a
    volume per area over a concentration) is a thickness."""
    if spec.value is not None:
        if spec.law == "concentration":
            return spec.value * c, "thickness", f"{spec.value:g} m times the concentration (given)"
        return np.full(len(pts), spec.value), "thickness", f"{spec.value:g} m uniform (given)"
    if spec.file is not None:
        ds, source = _open(spec.file), repr(str(spec.file))
    if spec.name is not None and "/" in spec.name:
        top, bottom = (part.strip() for part in spec.name.split("/", 1))
        v = _field_at(ds, top, "thickness", source, read, pts)
        a = _field_at(ds, bottom, "concentration", source, read, pts)
        with np.errstate(divide="ignore", invalid="ignore"):
            h = np.where(a > 0, v / a, np.nan)
        return h, "thickness", f"{top}/{bottom} in {source} (thickness)"
    name = spec.name or find_variable(
        ds, *VARIABLE_NAMES["ice"]["thickness"], "thickness", f"ice field {source}"
    )
    kind = thickness_kind(name, ds[name].attrs, spec.kind, f"ice field {source}, variable {name!r}")
    values = _field_at(ds, name, "thickness", source, read, pts)
    return values, kind, f"{name} in {source} ({kind.replace('_', ' ')})"


def floes_from_chart(
    c: np.ndarray, values: np.ndarray, kind: str, lattice: str, concentration_of: str = "sea"
) -> tuple[np.ndarray, np.ndarray]:
    """Particle concentration N and thickness h (m) from a chart's concentration ``c`` and
    thickness ``values`` of ``kind`` ("thickness" or "volume_per_area"), so that the ice volume
    per unit sea area is kept (see the module's notes on ``concentration_of``)."""
    if concentration_of not in CONCENTRATION_READINGS:
        raise InputError(
            f"concentration_of: {concentration_of!r}; allowed {', '.join(CONCENTRATION_READINGS)}"
        )
    c = np.asarray(c, dtype=np.float64)
    volume = c * values if kind == "thickness" else np.asarray(values, dtype=np.float64)
    if concentration_of == "disk":
        n, covered = c, c
    else:
        phi = packing_fraction(lattice)
        n = np.minimum(c / phi, 1.0)
        covered = n * phi
    with np.errstate(divide="ignore", invalid="ignore"):
        h = np.where(covered > 0, volume / covered, np.nan)
    return n, h


def _field_at(ds, name: str, quantity: str, source: str, read: Mapping, pts) -> np.ndarray:
    """A field's values at the particle places ``pts``, which its grid must cover."""
    sample, grid = _read_field(ds, name, quantity, source, read)
    _check_covered(grid, pts, read["projection"], f"{source} variable {name!r}", quantity)
    return sample(pts[:, 0], pts[:, 1])


def ice_from_field(path: str | Path | xr.Dataset, diameter: float, **options: Any) -> ParticleState:
    """Particles with N and h sampled from a concentration (and thickness) field: the
    particles of :func:`read_ice_field` (which see, for ``options``)."""
    return read_ice_field(path, diameter, **options).state


def read_ice_field(
    path: str | Path | xr.Dataset,
    diameter: float,
    *,
    area: BaseGeometry | list[tuple[float, float]] | None = None,
    projection: MapProjection | None = None,
    coastline: Coastline | None = None,
    walls: Walls | None = None,
    concentration_name: str | None = None,
    thickness_name: str | None = None,
    thickness: float | ThicknessSource | None = None,
    thickness_kind: str | None = None,
    threshold: float = ICE_EDGE_CONCENTRATION,
    time: str | np.datetime64 | None = None,
    time_index: int | None = None,
    lattice: str = "square",
    ice_density: float = ICE_DENSITY,
    land_fill: int = 0,
    units: Mapping[str, str] | None = None,
    concentration_of: str = "sea",
) -> IceFieldReading:
    """Particles with N and h sampled (linearly) from a concentration/thickness field.

    Args:
        path: NetCDF file (or an open xarray Dataset) with the fields on a lon/lat, projected
            (``grid_mapping``), curvilinear (2-D lat/lon) or plane grid (see
            :mod:`floedem.setup.ice_grid`).
        diameter: particle diameter D (m); the lattice spacing.
        area: ice area (plane m); default the field's whole extent. The field must cover it.
        projection: ties the plane to lon/lat; required unless the grid is the plane's own.
        coastline, walls: particles are kept off land and at least D/2 from the walls.
        concentration_name, thickness_name: variable names; default found by common names
            (siconc, sic, ice_conc, aice, ... / sithick, hi, sivol, ...) or by the CF standard
            names sea_ice_area_fraction / sea_ice_thickness. ``thickness_name`` may be a ratio
            "hi/aice" (a volume per cell area over a concentration: a thickness).
        thickness: a thickness (m) instead of a thickness variable (uniform), or a
            :class:`ThicknessSource` (a law in N, or another file).
        thickness_kind: "thickness" (of the floes) or "volume_per_area" (ice volume per cell
            area); default from the name (sithick: thickness; hi, sivol: volume per area) or
            the cell_methods; an ambiguous name is an InputError.
        threshold: no particle where the concentration (-) is below this (or NaN).
        time: use the record nearest this date (ISO 8601); else ``time_index``; else the first.
        land_fill: extend the fields this many grid cells into NaN nodes (a land mask), so
            that ice reaches the coast (see :func:`floedem.forcing.gridded.fill_missing`).
        units: units (UDUNITS text) for variables or projected axes whose file has no
            ``units`` attribute; keys among concentration ("1" or "%"), thickness ("m",
            "cm", ...), x, y ("m", "km").
        concentration_of: "sea" (default: the chart's concentration is a fraction of the
            sea, as CICE aice; N = c / phi, capped at 1, with the ice volume kept) or "disk"
            (N = c); see the module's notes.

    Thickness and projected axes are read in their units (a thickness without units is an
    InputError); concentration as described in :func:`concentration_fraction`.
    """
    import xarray as xr  # a field is read here: xarray is needed from now on

    source = "dataset" if isinstance(path, xr.Dataset) else repr(str(path))
    read = {"time": time, "time_index": time_index, "land_fill": land_fill,
            "units": _ice_units(units, source), "projection": projection}  # fmt: skip
    ds = _open(path)
    diameter = _check_positive("diameter", diameter)
    if not (0 <= threshold < 1):
        raise InputError(f"threshold: {threshold!r}; allowed range [0, 1) (a fraction)")
    if not isinstance(thickness, ThicknessSource):
        thickness = ThicknessSource(value=thickness, name=thickness_name, kind=thickness_kind)
    c_name = concentration_name or find_variable(
        ds, *VARIABLE_NAMES["ice"]["concentration"], "concentration", f"ice field {source}"
    )
    sample, grid = _read_field(ds, c_name, "concentration", source, read)
    region = grid.outline() if area is None else _as_polygon(area)
    pts = lattice_at_sea(region, diameter, coastline=coastline, walls=walls, lattice=lattice)
    _check_covered(grid, pts, projection, source, "concentration")
    c = sample(pts[:, 0], pts[:, 1])
    values, kind, how = _thickness_at(ds, source, thickness, read, pts, c)
    n, h = floes_from_chart(c, values, kind, lattice, concentration_of)
    keep = np.isfinite(c) & (c >= threshold) & (c > 0) & np.isfinite(h) & (h > 0)
    if not keep.any():
        raise InputError(
            f"ice field {source}: no ice in the ice area (concentration below threshold "
            f"{threshold} or thickness not > 0 at every particle)"
        )
    state = ParticleState.from_floes(pts[keep], diameter, n[keep], h[keep], ice_density)
    reading = f"{c_name} in {source}, {_reading_words(c[keep], lattice, concentration_of)}"
    return IceFieldReading(state, grid.record, reading, how, grid.describe())


def _reading_words(c: np.ndarray, lattice: str, concentration_of: str) -> str:
    """How the chart's concentrations were read, for the run's metadata."""
    if concentration_of == "disk":
        return "read as the particles' N (fraction of each disk)"
    phi = packing_fraction(lattice)
    capped = int(np.count_nonzero(c > phi))
    words = f"a fraction of the sea: N = c / {phi:.4f} ({lattice} lattice)"
    if capped:
        words += f", capped at 1 at {capped} of {c.size} particles (thicker, volume kept)"
    return words

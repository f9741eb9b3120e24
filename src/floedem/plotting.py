"""Figures of floedem output in the style of Li et al. (2014).

Everything takes SI values (m, s, m s-1, concentration as a fraction) and draws axes in km,
concentrations in percent and times in days. Particles are drawn as disks of their true size.
The functions draw on matplotlib axes through the object-oriented API only (no ``pyplot``
state, no ``show``), so they work with any backend, Agg included:

- :func:`plot_particles`, :func:`plot_walls`, :func:`plot_open_boundaries`,
  :func:`plot_velocity`, :func:`plot_contours` draw on an existing ``Axes``;
- :func:`snapshot_figure`, :func:`time_series_figure` make a whole figure from an output
  dataset (``xarray.Dataset`` as written by :class:`floedem.output.netcdf.NetCDFWriter`, or the
  path of such a file);
- :func:`animate` writes a film of the run (MP4 with ffmpeg, otherwise GIF);
- :func:`parse_time` reads times such as "4.5d", "12h", "30min", "90s" or "3600".

Output of a model with a map projection (``lon``/``lat`` variables and the grid-mapping variable
``crs``) is drawn on the model plane with a longitude/latitude graticule (:func:`plot_graticule`),
and the axes are labelled in degrees.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr
from matplotlib import animation, colormaps
from matplotlib.axes import Axes
from matplotlib.cm import ScalarMappable
from matplotlib.collections import EllipseCollection, LineCollection, PolyCollection
from matplotlib.colorbar import Colorbar
from matplotlib.colors import BoundaryNorm, Colormap, Normalize
from matplotlib.contour import QuadContourSet
from matplotlib.figure import Figure
from matplotlib.path import Path as MplPath
from matplotlib.quiver import Quiver
from matplotlib.ticker import MaxNLocator

from floedem.analysis.gridding import RegularGrid, grid_snapshot, smoothed_per_area
from floedem.errors import FloedemWarning, InputError
from floedem.output.schema import GRID_ALIASES
from floedem.timeaxis import elapsed_seconds, time_label
from floedem.units import DAY

"""Seconds per day."""

KM = 1e-3
"""Kilometres per metre: plotted coordinates are x * KM."""

MIN_ARROW_SPEED = 0.01
"""Slowest speed (m/s) that automatic arrow scaling draws at full length, so that ice at rest
does not show its round-off as long arrows."""


@dataclass(frozen=True)
class FieldStyle:
    """How a field is labelled and coloured: ``name (units)``, SI value * factor, colour map.

    ``lower`` and ``upper`` (SI) are bounds the field cannot pass (0 and 1 for a
    concentration): colour limits widened around a single value stop there, and contour bands
    are cut there (no 104% band).
    """

    name: str
    units: str
    factor: float
    cmap: str
    upper: float | None = None
    lower: float | None = None


FIELD_STYLES: dict[str, FieldStyle] = {
    "thickness": FieldStyle("thickness", "m", 1.0, "viridis", lower=0.0),
    "concentration": FieldStyle(
        "floe concentration within the particle", "%", 100.0, "cividis", upper=1.0, lower=0.0
    ),
    "siconc": FieldStyle("sea-ice concentration", "%", 100.0, "cividis", upper=1.0, lower=0.0),
    "area_fraction": FieldStyle(
        "sea-ice concentration", "%", 100.0, "cividis", upper=1.0, lower=0.0
    ),
    "sivol": FieldStyle("ice volume per unit area", "m", 1.0, "viridis", lower=0.0),
    "ice_volume_per_area": FieldStyle("ice volume per unit area", "m", 1.0, "viridis", lower=0.0),
    "sithick": FieldStyle("ice thickness where there is ice", "m", 1.0, "viridis", lower=0.0),
    "siu": FieldStyle("velocity, eastward", "m/s", 1.0, "RdBu_r"),
    "siv": FieldStyle("velocity, northward", "m/s", 1.0, "RdBu_r"),
    "sidivvel": FieldStyle("divergence", "1/day", DAY, "RdBu_r"),
    "sishevel": FieldStyle("maximum shear", "1/day", DAY, "magma", lower=0.0),
    "sistressave": FieldStyle("average normal stress", "kN/m", 1e-3, "RdBu_r"),
    "sistressmax": FieldStyle("maximum shear stress", "kN/m", 1e-3, "magma", lower=0.0),
    "diameter": FieldStyle("diameter", "km", KM, "magma", lower=0.0),
    "mass": FieldStyle("mass", "kg", 1.0, "magma", lower=0.0),
    "speed": FieldStyle("speed", "m/s", 1.0, "plasma", lower=0.0),
    "u": FieldStyle("velocity, x component", "m/s", 1.0, "RdBu_r"),
    "v": FieldStyle("velocity, y component", "m/s", 1.0, "RdBu_r"),
    "floe_id": FieldStyle("floe", "-", 1.0, "tab20"),
    "bond_count": FieldStyle("bonds", "-", 1.0, "viridis", lower=0.0),
    "bond_damage": FieldStyle("bonds broken", "%", 100.0, "magma", upper=1.0, lower=0.0),
    "bond_stress": FieldStyle("largest bond stress", "kPa", 1e-3, "RdBu_r"),
}
"""Default label, display units, scale factor from SI and colour map of each known field.

A particle's ``concentration`` is N, the share of its own disk that floes cover ("floe
concentration within the particle"); the sea-ice concentration of a grid cell, the ice area over
the cell's area, is ``siconc``. The labels keep the two apart."""

GRID_FIELD_STYLES: dict[str, FieldStyle] = {
    "concentration": FieldStyle(
        "floe concentration within the particles, kernel mean", "%", 100.0, "cividis",
        upper=1.0, lower=0.0,
    ),
    "thickness": FieldStyle("floe thickness, kernel mean", "m", 1.0, "viridis", lower=0.0),
}  # fmt: skip
"""Styles of the gridded fields that share a particle variable's name: the kernel means of N
and h (:func:`floedem.analysis.gridding.concentration_and_thickness`)."""

_TIME_UNITS = {
    "": 1.0,
    "s": 1.0,
    "sec": 1.0,
    "second": 1.0,
    "seconds": 1.0,
    "min": 60.0,
    "minute": 60.0,
    "minutes": 60.0,
    "h": 3600.0,
    "hr": 3600.0,
    "hour": 3600.0,
    "hours": 3600.0,
    "d": DAY,
    "day": DAY,
    "days": DAY,
}
_TIME_PATTERN = re.compile(r"^\s*(\+?(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)\s*([a-zA-Z]*)\s*$")


def parse_time(text: str | float) -> float:
    """A time in seconds from a number of seconds or a string with a unit.

    Accepted: "4.5d" (days), "12h" (hours), "30min" (minutes), "90s" (seconds), "3600"
    (seconds), with optional spaces and the long unit names (day, hours, ...). Numbers are taken
    as seconds. Raises :class:`InputError` for anything else, and for negative or infinite
    times.
    """
    if isinstance(text, bool):
        raise InputError(f"time: {text!r}; expected seconds or a string such as '4.5d'")
    if isinstance(text, int | float | np.integer | np.floating):
        value = float(text)
        if not (math.isfinite(value) and value >= 0):
            raise InputError(f"time: {text!r}; allowed range >= 0 s (finite)")
        return value
    if not isinstance(text, str):
        raise InputError(f"time: {text!r}; expected seconds (a number) or a string such as '4.5d'")
    match = _TIME_PATTERN.match(text)
    unit = match.group(2).lower() if match else None
    if match is None or unit not in _TIME_UNITS:
        raise InputError(
            f"time: {text!r}; expected a non-negative number of seconds, or a number with a "
            f"unit d, h, min or s (e.g. '4.5d', '12h', '30min', '90s', '3600')"
        )
    value = float(match.group(1)) * _TIME_UNITS[unit]
    if not math.isfinite(value):
        raise InputError(f"time: {text!r}; allowed range >= 0 s (finite)")
    return value


# ---------------------------------------------------------------------------------------------
# helpers


def _pretty_units(units: str) -> str:
    return {"m s-1": "m/s", "m s-2": "m/s²", "kg m-2": "kg/m²", "1": ""}.get(units, units)


def field_style(
    field: str, attrs: dict[str, Any] | None = None, *, gridded: bool = False
) -> FieldStyle:
    """The :class:`FieldStyle` of ``field``; for unknown fields built from its attributes.

    Known fields (``FIELD_STYLES``, and with ``gridded`` the kernel means of
    ``GRID_FIELD_STYLES``) keep their display units where they rescale the SI values
    (concentration in %, diameter in km) and otherwise show the dataset's ``units``; unknown
    fields are labelled with their ``long_name`` and ``units`` attributes.
    """
    attrs = attrs or {}
    name = GRID_ALIASES.get(field, field)
    style = (GRID_FIELD_STYLES.get(name) if gridded else None) or FIELD_STYLES.get(name)
    if style is None:
        return FieldStyle(
            str(attrs.get("long_name", field)),
            _pretty_units(str(attrs.get("units", ""))),
            1.0,
            "viridis",
        )
    if style.factor == 1.0 and "units" in attrs:
        units = _pretty_units(str(attrs["units"]))
        return FieldStyle(style.name, units, 1.0, style.cmap, style.upper, style.lower)
    return style


def _label(style: FieldStyle) -> str:
    return f"{style.name} ({style.units})" if style.units else style.name


def _limits(
    values: np.ndarray, vmin: float | None, vmax: float | None, upper: float | None = None
) -> tuple[float, float]:
    """Colour limits: the given ones, else the finite range of ``values``.

    A single value is widened by 5% either way, but not above ``upper``.
    """
    values = np.asarray(values, dtype=np.float64)
    finite = values[np.isfinite(values)]
    lo = float(vmin) if vmin is not None else (float(finite.min()) if finite.size else 0.0)
    hi = float(vmax) if vmax is not None else (float(finite.max()) if finite.size else 1.0)
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise InputError(f"vmin, vmax: {vmin!r}, {vmax!r}; must be finite")
    if hi < lo:
        raise InputError(f"vmax: {vmax!r}; must be >= vmin = {lo!r}")
    if hi - lo <= 1e-9 * max(abs(lo), abs(hi)):  # one value, up to round-off
        lo = hi = lo if vmin is not None else (hi if vmax is not None else 0.5 * (lo + hi))
        pad = max(abs(lo) * 0.05, 1e-12)
        if vmax is None:
            hi = hi + pad if upper is None else max(min(hi + pad, upper), hi)
        if vmin is None:
            lo = lo - pad
        if hi == lo:
            hi = lo + pad
    return lo, hi


def _band_edges(
    lo: float, hi: float, bands: int, exact: bool, style: FieldStyle | None = None
) -> np.ndarray:
    """Contour band edges over [lo, hi]: round values; ``exact`` keeps lo and hi as the ends.
    The edges never pass the field's own bounds (``style.lower``/``upper``, in display units)."""
    edges = MaxNLocator(nbins=bands).tick_values(lo, hi)
    if exact:
        inner = edges[(edges > lo) & (edges < hi)]
        edges = np.concatenate([[lo], inner, [hi]])
    if style is not None:
        low = -np.inf if style.lower is None else style.lower * style.factor
        high = np.inf if style.upper is None else style.upper * style.factor
        edges = np.unique(np.clip(edges, low, high))
        if edges.size < 2:
            edges = np.array([max(lo, low), min(max(hi, lo + 1e-12), high)])
    return edges


def _colorbar_orientation(ax: Axes) -> str:
    x0, x1 = ax.get_xlim()
    y0, y1 = ax.get_ylim()
    width = abs(x1 - x0)
    return "horizontal" if width > 0 and abs(y1 - y0) / width < 0.35 else "vertical"


def _colorbar(ax: Axes, mappable: Any, label: str) -> Colorbar:
    """A colour bar at the right, or below the axes when they are long and flat (a channel)."""
    if _colorbar_orientation(ax) == "vertical":
        bar = ax.figure.colorbar(mappable, ax=ax, location="right", fraction=0.05, pad=0.02)
    else:
        bar = ax.figure.colorbar(
            mappable, ax=ax, location="bottom", fraction=0.1, pad=0.04, shrink=0.6, aspect=45
        )
    bar.set_label(label)
    return bar


def _km_axes(ax: Axes) -> None:
    ax.set_aspect("equal")
    ax.set_xlabel("x (km)")
    ax.set_ylabel("y (km)")


def _nice_speed(speed: float) -> float:
    """The largest of 1, 2, 5 times a power of ten that is not above ``speed`` (m/s)."""
    if not (speed > 0 and math.isfinite(speed)):
        return 0.1
    speed = max(speed, MIN_ARROW_SPEED)
    power = 10.0 ** math.floor(math.log10(speed))
    for step in (5.0, 2.0, 1.0):
        if step * power <= speed * (1 + 1e-12):
            return step * power
    return power


# ---------------------------------------------------------------------------------------------
# drawing on axes


def plot_particles(
    ax: Axes,
    x: np.ndarray,
    y: np.ndarray,
    diameter: np.ndarray,
    values: np.ndarray | None = None,
    *,
    field: str = "thickness",
    cmap: str | Colormap | None = None,
    vmin: float | None = None,
    vmax: float | None = None,
    colorbar: bool = True,
    label: str | None = None,
) -> EllipseCollection:
    """Draw particles as disks of their true diameter, coloured by ``values``.

    Args:
        ax: the axes; drawn in km with equal aspect.
        x, y, diameter: particle centres and diameters (m); particles with NaN (those that
            left the model) are left out.
        values: one value per particle in SI units (a fraction for concentration), or None
            for plain disks without a colour bar.
        field: the name of the field in ``values`` (see ``FIELD_STYLES``); it sets the colour
            map, the display units (concentration in %) and the colour bar label.
        cmap: colour map; default the field's.
        vmin, vmax: colour limits in the SI units of ``values`` (0.8 for 80%); default the
            range of the values drawn.
        colorbar: add a colour bar labelled "name (units)".
        label: colour bar label instead of the field's.

    Returns:
        The EllipseCollection of the disks (a ScalarMappable when ``values`` is given).
    """
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    d = np.broadcast_to(np.asarray(diameter, dtype=np.float64), x.shape)
    if y.shape != x.shape:
        raise InputError(f"y: {y.size} values; expected {x.size}, one per particle")
    keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(d) & (d > 0)
    style = field_style(field)
    if values is not None:
        vals = np.broadcast_to(np.asarray(values, dtype=np.float64), x.shape)
        keep &= np.isfinite(vals)
        shown = vals[keep] * style.factor
    xk, yk, dk = x[keep] * KM, y[keep] * KM, d[keep] * KM
    disks = EllipseCollection(
        widths=dk,
        heights=dk,
        angles=np.zeros_like(dk),
        units="xy",
        offsets=np.column_stack([xk, yk]),
        offset_transform=ax.transData,
        linewidths=0.0,
    )
    if values is None:
        disks.set_facecolor("#8fb8d8")
    else:
        lo, hi = _limits(vals[keep], vmin, vmax, style.upper)
        disks.set_array(shown)
        disks.set_cmap(cmap or style.cmap)
        disks.set_norm(Normalize(lo * style.factor, hi * style.factor))
    ax.add_collection(disks, autolim=False)
    if xk.size:
        r = 0.5 * dk
        ax.update_datalim(
            [(float((xk - r).min()), float((yk - r).min())),
             (float((xk + r).max()), float((yk + r).max()))]
        )  # fmt: skip
        ax.autoscale_view()
    _km_axes(ax)
    if values is not None and colorbar:
        _colorbar(ax, disks, label or _label(style))
    return disks


GRATICULE_LINES = 5
"""About this many graticule lines of longitude (and of latitude) across a map."""

GRATICULE_SAMPLES = 64
"""Points per graticule line and per map edge (the lines are curved in the plane)."""


def _degrees(value: float, positive: str, negative: str) -> str:
    """A tick label such as 120.5°E."""
    value = round(float(value), 6)
    return f"{abs(value):g}\N{DEGREE SIGN}{positive if value >= 0 else negative}"


def _edge_crossings(along: np.ndarray, degrees: np.ndarray, ticks: np.ndarray):
    """Where along a map edge (positions ``along``, degrees there) the ticks' values fall."""
    order = np.argsort(degrees)
    lo, hi = degrees.min(), degrees.max()
    inside = [t for t in ticks if lo <= t <= hi]
    return np.interp(inside, degrees[order], along[order]), inside


def plot_graticule(ax: Axes, projection: Any, extent: Sequence[float]) -> LineCollection:
    """Draw lines of constant longitude and latitude over ``extent`` (x0, x1, y0, y1, m) and
    label the axes in degrees where the lines meet the bottom and left edges.

    ``projection`` is a :class:`floedem.setup.projection.MapProjection` (anything with
    ``to_lonlat`` and ``to_plane``).
    """
    x0, x1, y0, y1 = (float(v) for v in extent)
    t = np.linspace(0.0, 1.0, GRATICULE_SAMPLES)
    xs = x0 + t * (x1 - x0)
    ys = y0 + t * (y1 - y0)
    edge_x = np.concatenate([xs, np.full_like(ys, x1), xs, np.full_like(ys, x0)])
    edge_y = np.concatenate([np.full_like(xs, y0), ys, np.full_like(xs, y1), ys])
    lon, lat = projection.to_lonlat(edge_x, edge_y)
    locator = MaxNLocator(nbins=GRATICULE_LINES, steps=[1, 2, 2.5, 5, 10])
    lons = locator.tick_values(lon.min(), lon.max())
    lats = locator.tick_values(lat.min(), lat.max())
    lines = []
    for value in lons:
        px, py = projection.to_plane(np.full_like(t, value), lat.min() + t * np.ptp(lat))
        lines.append(np.column_stack([px, py]) * KM)
    for value in lats:
        px, py = projection.to_plane(lon.min() + t * np.ptp(lon), np.full_like(t, value))
        lines.append(np.column_stack([px, py]) * KM)
    grid = LineCollection(lines, colors="0.55", linewidths=0.5, linestyles="dotted", zorder=3)
    ax.add_collection(grid, autolim=False)
    bottom_lon, _ = projection.to_lonlat(xs, np.full_like(xs, y0))
    _, left_lat = projection.to_lonlat(np.full_like(ys, x0), ys)
    at, values = _edge_crossings(xs, bottom_lon, lons)
    ax.set_xticks(at * KM, [_degrees(v, "E", "W") for v in values])
    at, values = _edge_crossings(ys, left_lat, lats)
    ax.set_yticks(at * KM, [_degrees(v, "N", "S") for v in values])
    ax.set_xlabel("longitude")
    ax.set_ylabel("latitude")
    ax.set_xlim(x0 * KM, x1 * KM)
    ax.set_ylim(y0 * KM, y1 * KM)
    return grid


def map_projection_of(ds: xr.Dataset) -> Any:
    """The MapProjection of an output dataset with lon/lat and a ``crs`` variable, or None."""
    if "lon" not in ds or "lat" not in ds or "crs" not in ds:
        return None
    wkt = ds["crs"].attrs.get("crs_wkt")
    if not wkt:
        return None
    from floedem.setup.projection import MapProjection

    try:
        return MapProjection(crs=wkt)
    except InputError:
        return None


SCALE_BAR_FRACTION = 0.2
"""A scale bar is the longest round length (1, 2 or 5 times a power of ten) of at most about this
fraction of the map's width."""


@dataclass(frozen=True)
class ScaleBar:
    """A scale bar drawn on a map: its true length on the ground and where it lies.

    Attributes:
        length: the length it stands for (m, on the WGS 84 ellipsoid), the ``label``.
        start, end: its ends in the model plane (m); the geodesic distance between them is
            ``length``, so on a projection that stretches distances the bar is longer or
            shorter than ``length`` in plane metres.
        label: the text drawn above it ("20 km").
        artists: the patches and text drawn.
    """

    length: float
    start: tuple[float, float]
    end: tuple[float, float]
    label: str
    artists: tuple[Any, ...]


def _round_below(value: float) -> float:
    """The largest of 1, 2, 5 times a power of ten that is not above ``value`` (> 0)."""
    power = 10.0 ** math.floor(math.log10(value))
    for step in (5.0, 2.0, 1.0):
        if step * power <= value * (1 + 1e-12):
            return step * power
    return power


def _length_label(metres: float) -> str:
    return f"{metres / 1000:g} km" if metres >= 1000 else f"{metres:g} m"


def plot_scale_bar(
    ax: Axes, projection: Any, extent: Sequence[float], *, fraction: float = SCALE_BAR_FRACTION
) -> ScaleBar:
    """Draw a scale bar near the lower left corner of a map of ``extent`` (x0, x1, y0, y1, m).

    The bar's length is true on the ground where it lies: its ends, taken to lon/lat by
    ``projection`` (a :class:`floedem.setup.projection.MapProjection`), are its ``length`` apart
    along the WGS 84 ellipsoid (pyproj's geodesic), however the projection scales distances
    there. Its label is that length, a round number of km (or m) of at most about ``fraction``
    of the map's width. Elsewhere on a map the scale differs by the projection's scale factor
    (under 0.1% over a sea the size of the Bohai on the default transverse Mercator).
    """
    from matplotlib import patheffects
    from matplotlib.patches import Rectangle
    from pyproj import Geod

    x0, x1, y0, y1 = (float(v) for v in extent)
    if not (x1 > x0 and y1 > y0):
        raise InputError(f"extent: {extent!r}; expected (x_min, x_max, y_min, y_max) in m")
    if not (0.0 < fraction <= 1.0):
        raise InputError(f"fraction: {fraction!r}; allowed range (0, 1]")
    geod = Geod(ellps="WGS84")
    xa, ya = x0 + 0.05 * (x1 - x0), y0 + 0.05 * (y1 - y0)

    def ground(plane_length: float) -> float:
        lon, lat = projection.to_lonlat(np.array([xa, xa + plane_length]), np.array([ya, ya]))
        return float(geod.inv(lon[0], lat[0], lon[1], lat[1])[2])

    wanted = fraction * (x1 - x0)
    true_wanted = ground(wanted)
    if not (true_wanted > 0 and math.isfinite(true_wanted)):
        raise InputError(f"scale bar: no finite length on the ground at x = {xa}, y = {ya} m")
    length = _round_below(true_wanted)
    plane = wanted * length / true_wanted
    for _ in range(5):  # the scale changes along the bar: a few secant steps
        plane *= length / ground(plane)
    label = _length_label(length)
    height = 0.012 * (y1 - y0)
    halo = [patheffects.withStroke(linewidth=2.5, foreground="white")]
    parts = []
    for k, colour in enumerate(("black", "white")):
        box = Rectangle(
            ((xa + 0.5 * k * plane) * KM, ya * KM), 0.5 * plane * KM, height * KM,
            facecolor=colour, edgecolor="black", linewidth=0.8, zorder=6,
        )  # fmt: skip
        box.set_gid("scale bar")
        box.set_path_effects(halo)
        ax.add_patch(box)
        parts.append(box)
    text = ax.text(
        (xa + 0.5 * plane) * KM, (ya + 2.0 * height) * KM, label, ha="center", va="bottom",
        fontsize="small", zorder=6, path_effects=halo, gid="scale bar",
    )  # fmt: skip
    return ScaleBar(length, (xa, ya), (xa + plane, ya), label, (*parts, text))


def projection_label(source: xr.Dataset | Any) -> str | None:
    """The map projection of an output file (its CF ``crs`` variable's ``crs_wkt``), in words:
    the coordinate system's name and EPSG code where it has them ("WGS 84 / UTM zone 51N,
    EPSG:32651"), the method and its origin, and the ellipsoid; None without a projection.

    ``source`` is a dataset (particle or gridded output) or a ``MapProjection``.
    """
    import pyproj

    if isinstance(source, xr.Dataset):
        if "crs" not in source or not source["crs"].attrs.get("crs_wkt"):
            return None
        wkt = source["crs"].attrs["crs_wkt"]
    elif hasattr(source, "wkt"):
        wkt = source.wkt
    else:
        raise InputError(f"projection: {type(source).__name__}; expected a dataset or projection")
    try:
        crs = pyproj.CRS.from_wkt(wkt)
    except pyproj.exceptions.CRSError:
        return None
    parts = []
    if crs.name and crs.name.lower() != "unknown":
        code = crs.to_epsg()
        parts.append(crs.name + (f", EPSG:{code}" if code else ""))
    operation = crs.coordinate_operation
    if operation is not None:
        details = []
        for param in operation.params:
            name = param.name.lower()
            if param.unit_name == "degree":
                north = "latitude" in name
                text = _degrees(param.value, *("NS" if north else "EW"))
                details.append(f"{name} {text}")
            elif "scale factor" in name and param.value != 1.0:
                details.append(f"{name} {param.value:g}")
        method = operation.method_name
        parts.append(f"{method} ({'; '.join(details)})" if details else method)
    if crs.ellipsoid is not None:
        parts.append(f"ellipsoid {crs.ellipsoid.name}")
    return "map projection: " + ", ".join(parts)


COAST_VARIABLES = ("wall_segments", "open_boundaries", "land_x", "land_y")
"""What a particle file holds of the coast: walls, open boundaries and the land's rings."""


def coast_of_grid(grid_ds: xr.Dataset) -> xr.Dataset | None:
    """The coast of a gridded output file (``OUT_grid.nc``), read from its particle file
    ``OUT.nc`` beside it (the gridded file holds no walls or land): a dataset of its
    ``COAST_VARIABLES``, or None (with a :class:`~floedem.errors.FloedemWarning`) where the
    particle file is missing or is from another run (its ``run_id`` differs)."""
    source = grid_ds.encoding.get("source")
    if not source:
        return None
    path = Path(source)
    if not path.stem.endswith("_grid"):
        return None
    particles = path.with_name(path.stem[: -len("_grid")] + ".nc")
    if not particles.exists():
        warnings.warn(
            f"coast: {particles.name}, the particle file of {path.name}, is not beside it; the "
            "map has no coastline or land",
            FloedemWarning,
            stacklevel=3,
        )
        return None
    try:
        with xr.open_dataset(particles) as ds:
            run_id, ours = ds.attrs.get("run_id"), grid_ds.attrs.get("run_id")
            if run_id and ours and run_id != ours:
                warnings.warn(
                    f"coast: {particles.name} is from another run (run_id {run_id}, the grid's "
                    f"is {ours}); the map has no coastline or land",
                    FloedemWarning,
                    stacklevel=3,
                )
                return None
            names = [n for n in COAST_VARIABLES if n in ds.variables]
            return ds[names].load()
    except (OSError, ValueError, RuntimeError) as exc:
        warnings.warn(
            f"coast: {particles.name} cannot be read ({exc}); the map has no coastline or land",
            FloedemWarning,
            stacklevel=3,
        )
        return None


def _segments(segments: np.ndarray, name: str) -> np.ndarray:
    seg = np.asarray(segments, dtype=np.float64)
    if seg.size == 0:
        return np.zeros((0, 2, 2))
    if seg.ndim == 2 and seg.shape[1] >= 4:
        return seg[:, :4].reshape(-1, 2, 2)
    if seg.ndim == 3 and seg.shape[1:] == (2, 2):
        return seg
    raise InputError(f"{name}: shape {seg.shape}; expected (n, 4) rows x0, y0, x1, y1 (m)")


def plot_walls(
    ax: Axes,
    segments: np.ndarray,
    *,
    color: str = "black",
    linewidth: float = 1.5,
    label: str | None = "wall",
) -> LineCollection | None:
    """Draw wall segments, rows (x0, y0, x1, y1) in m (the output's ``wall_segments``), in km;
    ``label`` names them in a legend."""
    seg = _segments(segments, "segments")
    if not len(seg):
        return None
    lines = LineCollection(seg * KM, colors=color, linewidths=linewidth, zorder=4, label=label)
    ax.add_collection(lines, autolim=True)
    ax.autoscale_view()
    _km_axes(ax)
    return lines


LAND_COLOUR = "0.82"
"""Grey of the land on maps."""


LAND_OVER_FIELDS = 2.0
"""zorder of land over gridded fields: above the filled contours (1), whose smoothing reaches
over the coast, below the graticule (3) and walls (4)."""


def land_rings(x: np.ndarray, y: np.ndarray) -> list[np.ndarray]:
    """The land's outer rings, (k, 2) arrays in m, from the output's ``land_x``/``land_y``
    (rings ended by NaN)."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    ends = np.flatnonzero(~np.isfinite(x))
    starts = np.concatenate([[0], ends[:-1] + 1]) if ends.size else np.array([0])
    stops = ends if ends.size else np.array([len(x)])
    return [
        np.column_stack([x[a:b], y[a:b]]) for a, b in zip(starts, stops, strict=True) if b - a > 2
    ]


def plot_land(
    ax: Axes, x: np.ndarray, y: np.ndarray, *, zorder: float = 0.5
) -> PolyCollection | None:
    """Shade land: the outer rings (m) stored in the output's ``land_x``/``land_y``, each
    ring ended by NaN; drawn in km, by default below the ice, walls and arrows (``zorder``
    ``LAND_OVER_FIELDS`` draws it over gridded fields)."""
    rings = [ring * KM for ring in land_rings(x, y)]
    if not rings:
        return None
    shaded = PolyCollection(rings, facecolors=LAND_COLOUR, edgecolors="none", zorder=zorder)
    ax.add_collection(shaded, autolim=False)
    return shaded


def plot_open_boundaries(
    ax: Axes,
    boundaries: np.ndarray,
    *,
    color: str = "0.4",
    linewidth: float = 1.0,
    label: str | None = "open boundary",
) -> LineCollection | None:
    """Draw open boundaries (the output's ``open_boundaries`` rows; first 4 columns used) dashed;
    ``label`` names them in a legend."""
    seg = _segments(boundaries, "boundaries")
    if not len(seg):
        return None
    lines = LineCollection(
        seg * KM, colors=color, linewidths=linewidth, linestyles="dashed", zorder=4, label=label
    )
    ax.add_collection(lines, autolim=True)
    ax.autoscale_view()
    return lines


def _quiver_scale(x: np.ndarray, y: np.ndarray, speed: float, count: int) -> float:
    """Arrow scale (m/s per km of arrow) that draws ``speed`` as 0.8 of the arrow spacing."""
    fx, fy = np.isfinite(x), np.isfinite(y)
    if count < 1 or not (fx.any() and fy.any()):
        spacing = 1.0
    else:
        wx = float(np.ptp(x[fx])) * KM
        wy = float(np.ptp(y[fy])) * KM
        if wx * wy > 0:
            spacing = math.sqrt(wx * wy / count)
        else:
            spacing = max(wx, wy) / max(count - 1, 1)
        spacing = spacing if spacing > 0 else 1.0
    speed = max(speed, MIN_ARROW_SPEED) if math.isfinite(speed) else 0.1
    return speed / (0.8 * spacing)


ARROW_EDGE = "white"
"""Outline of the (black) arrows, so that they show on dark colours as on light ones."""
MAX_ARROWS_ALONG = 50
"""Arrows are thinned so that at most about this many fit along the longer side of a view."""


def arrow_stride(x: np.ndarray, y: np.ndarray, every: int, extent: Sequence[float]) -> int:
    """The stride (at least ``every``) that keeps the arrows of particles at (x, y) (m) at least
    1/MAX_ARROWS_ALONG of the view ``extent`` (x0, x1, y0, y1 in m) apart: arrows stay
    readable, with a key to match, when a whole long channel is shown."""
    fx, fy = np.isfinite(x), np.isfinite(y)
    n = int((fx & fy).sum())
    if n < 2:
        return int(every)
    area = float(np.ptp(x[fx])) * float(np.ptp(y[fy]))
    longest = max(extent[1] - extent[0], extent[3] - extent[2])
    spacing = math.sqrt(area / n) if area > 0 else longest / n
    wanted = longest / MAX_ARROWS_ALONG
    return max(int(every), math.ceil((wanted / spacing) ** 2)) if spacing > 0 else int(every)


def plot_velocity(
    ax: Axes,
    x: np.ndarray,
    y: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    every: int = 4,
    *,
    scale: float | None = None,
    reference: float | None = None,
    color: str = "black",
) -> Quiver | None:
    """Draw one velocity arrow per ``every`` particles (the paper shows one per 4 particles).

    Args:
        ax: the axes (km).
        x, y: particle centres (m); u, v: velocities (m/s). NaN particles are left out.
        every: draw the arrow of every ``every``-th particle (in particle order).
        scale: arrow scale in (m/s) per km of arrow length; default: the fastest arrow drawn
            (or ``MIN_ARROW_SPEED``, if faster) is 0.8 times the mean spacing between arrows.
        reference: speed (m/s) of the reference arrow of the key; default a round value near
            the largest speed.
        color: arrow colour.

    Returns:
        The Quiver (with a quiverkey "<reference> m/s" above the axes' top right corner), or
        None when there is no particle to draw.
    """
    if isinstance(every, bool) or not isinstance(every, int | np.integer) or every < 1:
        raise InputError(f"every: {every!r}; must be an integer >= 1")
    x, y, u, v = (np.asarray(a, dtype=np.float64).ravel() for a in (x, y, u, v))
    keep = np.flatnonzero(np.isfinite(x) & np.isfinite(y) & np.isfinite(u) & np.isfinite(v))
    keep = keep[::every]
    if not keep.size:
        return None
    x, y, u, v = x[keep], y[keep], u[keep], v[keep]
    speed = float(np.hypot(u, v).max())
    if scale is None:
        scale = _quiver_scale(x, y, speed, keep.size)
    ref = reference if reference is not None else _nice_speed(speed)
    arrows = ax.quiver(
        x * KM, y * KM, u, v,
        angles="xy", scale_units="xy", scale=scale, color=color, width=0.002, zorder=5,
        edgecolor=ARROW_EDGE, linewidth=0.25,
    )  # fmt: skip
    ax.quiverkey(
        arrows, 0.88, 1.02, ref, f"{ref:g} m/s", labelpos="E", coordinates="axes",
        fontproperties={"size": "small"},
    )  # fmt: skip
    _km_axes(ax)
    return arrows


def _one_time(da: xr.DataArray, name: str) -> np.ndarray:
    if "time" in da.dims:
        if da.sizes["time"] != 1:
            raise InputError(
                f"grid_dataset: {da.sizes['time']} times; select one time (isel(time=k)) first"
            )
        da = da.isel(time=0)
    if set(da.dims) != {"y", "x"}:
        raise InputError(f"{name}: dimensions {da.dims}; expected (y, x)")
    return da.transpose("y", "x").values.astype(np.float64)


def _grid_field(grid_dataset: xr.Dataset, field: str) -> xr.DataArray:
    if field not in grid_dataset and field in GRID_ALIASES:  # the old names still plot
        field = GRID_ALIASES[field]
    if field == "speed" and "speed" not in grid_dataset and "u" in grid_dataset:
        return np.hypot(grid_dataset["u"], grid_dataset["v"])
    if field in grid_dataset:
        return grid_dataset[field]
    allowed = sorted([*grid_dataset.data_vars, *(["speed"] if "u" in grid_dataset else [])])
    raise InputError(f"field: {field!r} is not on the grid; allowed {allowed}")


def _empty_cells(grid_dataset: xr.Dataset) -> xr.DataArray | None:
    """Cells of open water: no particle within the kernel radius (gridded thickness NaN)."""
    if "thickness" in grid_dataset:
        return ~np.isfinite(grid_dataset["thickness"])
    return None


KERNEL_RADIUS_CELLS = 1.5
"""The contours' kernel means reach at least this many cells (and one largest diameter)."""
SMOOTHING_RADIUS_DIAMETERS = 2.5
"""The contours' siconc, sivol and sithick are smoothed over at least this many largest
particle diameters ..."""
SMOOTHING_RADIUS_CELLS = 1.5
"""... and at least this many cells of the contour grid (see :func:`default_smoothing_radius`)."""

SMOOTHED_FIELDS = ("siconc", "sivol", "sithick")
"""The conservative fields that :func:`contour_fields` smooths for the contours."""


def default_kernel_radius(max_diameter: float, spacing: float) -> float:
    """The default radius (m) of the contours' kernel means (concentration, thickness, u, v):
    the larger of the largest particle diameter (the gridded output's radius, which reaches a
    particle from every point of a lattice of touching disks) and ``KERNEL_RADIUS_CELLS``
    grid spacings (so that on cells coarser than the particles a cell's value is a mean over
    about the cell, not over the few particles nearest its centre)."""
    return max(float(max_diameter), KERNEL_RADIUS_CELLS * spacing)


def default_smoothing_radius(max_diameter: float, spacing: float) -> float:
    """The default radius (m) of the kernel that spreads each particle's ice area and volume
    for the contours of siconc, sivol and sithick: the larger of
    ``SMOOTHING_RADIUS_DIAMETERS`` largest particle diameters and ``SMOOTHING_RADIUS_CELLS``
    grid spacings.

    At that radius a uniform cover of particles on a square or hexagonal lattice gives a
    field uniform to about 1% (relative standard deviation over the cells, at the worst
    placing of the cells on the lattice; ``tests/test_plotting.py`` checks 2%) on cells of
    half a diameter and of 5/3 of one; at two diameters it was 2.3% on the square lattice.
    With each particle's area spread over its own disk only (the gridded output's siconc), the
    cells catch a varying share of the lattice and the map shows it: 14% on cells of half a
    diameter, 4% on cells of 5/3 of one (square lattice). A ratio of kernel means (the
    concentration) does not need the wider kernel: it is uniform for uniform particles.
    """
    return max(SMOOTHING_RADIUS_DIAMETERS * float(max_diameter), SMOOTHING_RADIUS_CELLS * spacing)


def land_cells(grid: RegularGrid, land_x: np.ndarray, land_y: np.ndarray) -> np.ndarray:
    """Cells (ny, nx) whose centre is on land: inside one of the outer rings of the output's
    ``land_x``/``land_y``."""
    gx, gy = np.meshgrid(grid.x, grid.y)
    centres = np.column_stack([gx.ravel(), gy.ravel()])
    on_land = np.zeros(centres.shape[0], dtype=bool)
    for ring in land_rings(land_x, land_y):
        on_land |= MplPath(ring).contains_points(centres)
    return on_land.reshape(grid.shape)


def contour_fields(
    ds: xr.Dataset,
    grid: RegularGrid,
    kernel_radius: float,
    smoothing: float,
    *,
    projection: Any = None,
    land: np.ndarray | None = None,
) -> xr.Dataset:
    """The gridded fields that ``--contours`` draws.

    :func:`floedem.analysis.gridding.grid_snapshot` with ``kernel_radius`` (m) gives the
    kernel means (concentration, thickness, u, v and what comes from them); siconc, sivol and
    sithick are remade by :func:`smoothed_per_area` over the radius ``smoothing`` (m): each
    particle's ice area N pi D^2/4 and volume h N pi D^2/4 shared among the cells in its reach,
    so that they are smooth on any grid and still hold the whole ice area and volume of the
    particles in the grid, none of it on ``land`` (ny, nx, bool; default none). Their
    ``comment`` says so. ``ds`` is particle output at one time or several.
    """
    from floedem.analysis.floes import particle_areas

    gridded = grid_snapshot(ds, grid, kernel_radius=kernel_radius, projection=projection)
    sea = None if land is None else ~np.asarray(land, dtype=bool)
    has_time = "time" in ds["x"].dims
    frames = [ds.isel(time=k) for k in range(ds.sizes["time"])] if has_time else [ds]
    smoothed = []
    for snap in frames:
        area = particle_areas(snap["concentration"].values, snap["diameter"].values)
        amounts = np.column_stack([area, area * snap["thickness"].values])
        smoothed.append(
            smoothed_per_area(snap["x"].values, snap["y"].values, amounts, grid, smoothing, sea)
        )
    stack = np.stack(smoothed)
    ice, volume = stack[:, 0], stack[:, 1]
    with np.errstate(invalid="ignore", divide="ignore"):
        thick = np.where(ice > 0, volume / ice, np.nan)
    note = (
        f"smoothed for the figure: each particle's ice shared among the cells within "
        f"{smoothing:g} m in proportion to the Wendland C2 kernel, normalised per particle "
        "(the ice area and volume are conserved)" + (", none on land" if land is not None else "")
    )
    for name, values in zip(SMOOTHED_FIELDS, (ice, volume, thick), strict=True):
        if name in gridded:
            attrs = dict(gridded[name].attrs, comment=note)
            gridded[name] = (gridded[name].dims, values if has_time else values[0], attrs)
    gridded.attrs["smoothing_radius"] = smoothing
    return gridded


def plot_contours(
    ax: Axes,
    grid_dataset: xr.Dataset,
    field: str,
    *,
    levels: int | Sequence[float] = 11,
    cmap: str | Colormap | None = None,
    vmin: float | None = None,
    vmax: float | None = None,
    colorbar: bool = True,
    label: str | None = None,
    mask_empty: bool = True,
) -> QuadContourSet | None:
    """Filled contours of a gridded field (from :func:`floedem.analysis.gridding.grid_snapshot`).

    Args:
        ax: the axes (km).
        grid_dataset: gridded fields on (y, x), or (time, y, x) with one time.
        field: a variable of ``grid_dataset`` (siconc, sithick, sivol, concentration,
            thickness, u, v, siu, siv, sidivvel, sishevel; area_fraction and
            ice_volume_per_area name siconc and sivol) or "speed".
        levels: number of colour bands, or the band edges in SI units.
        cmap: colour map; default the field's.
        vmin, vmax: colour range in SI units (0.8 for 80%); default the data's.
        colorbar: add a colour bar labelled "name (units)".
        label: colour bar label instead of the field's.
        mask_empty: leave blank the cells with no particle within the kernel radius (where the
            gridded thickness is NaN), so that open water shows as background. The kernel
            reaches beyond the ice edge, so the contours do too, by up to the kernel radius
            less a particle radius (half a diameter with the default radius).

    Returns:
        The contour set, or None where the field has no finite value to draw.
    """
    values = _one_time(_grid_field(grid_dataset, field), field)
    attrs = dict(grid_dataset[field].attrs) if field in grid_dataset else {}
    style = field_style(field, attrs, gridded=True)
    empty = _empty_cells(grid_dataset) if mask_empty else None
    if empty is not None:
        values = np.where(_one_time(empty, "mask") > 0, np.nan, values)
    shown = values * style.factor
    x = grid_dataset["x"].values * KM
    y = grid_dataset["y"].values * KM
    _km_axes(ax)
    ax.update_datalim([(float(x.min()), float(y.min())), (float(x.max()), float(y.max()))])
    ax.autoscale_view()
    if not np.isfinite(shown).any():
        return None
    if isinstance(levels, int | np.integer) and not isinstance(levels, bool):
        if levels < 1:
            raise InputError(f"levels: {levels!r}; must be >= 1 bands or a list of edges")
        lo, hi = _limits(values, vmin, vmax, style.upper)
        exact = vmin is not None or vmax is not None
        edges = _band_edges(lo * style.factor, hi * style.factor, int(levels), exact, style)
    else:
        edges = np.asarray(levels, dtype=np.float64) * style.factor
        if edges.ndim != 1 or edges.size < 2 or np.any(np.diff(edges) <= 0):
            raise InputError(f"levels: {levels!r}; band edges must be increasing, at least 2")
    clipped = np.clip(shown, edges[0], edges[-1])
    filled = ax.contourf(x, y, np.ma.masked_invalid(clipped), levels=edges, cmap=cmap or style.cmap)
    if colorbar:
        _colorbar(ax, filled, label or _label(style))
    return filled


# ---------------------------------------------------------------------------------------------
# figures from output datasets


def _dataset(ds: xr.Dataset | str | Path) -> xr.Dataset:
    if isinstance(ds, str | Path):
        path = Path(ds)
        if not path.exists():
            raise InputError(f"dataset: {str(path)!r} does not exist")
        ds = xr.load_dataset(path)
    if not isinstance(ds, xr.Dataset):
        raise InputError(f"dataset: {type(ds).__name__}; expected an xarray.Dataset or a path")
    if "time" not in ds.dims or ds.sizes["time"] == 0:
        raise InputError("dataset: no output times (dimension 'time' missing or empty)")
    return ds


def _nearest_index(ds: xr.Dataset, time: str | float) -> int:
    t = parse_time(time)
    times = elapsed_seconds(ds)
    return int(np.argmin(np.abs(times - t)))


def _particle_values(snap: xr.Dataset, field: str) -> np.ndarray:
    if field == "speed":
        return np.hypot(snap["u"].values, snap["v"].values)
    if field not in snap:
        names = [n for n, v in snap.data_vars.items() if "particle" in v.dims]
        raise InputError(f"field: {field!r}; allowed {sorted([*names, 'speed'])}")
    return snap[field].values.astype(np.float64)


def _rows(ds: xr.Dataset, name: str) -> np.ndarray:
    if name in ds and ds[name].size:
        return np.asarray(ds[name].values, dtype=np.float64)
    return np.zeros((0, 4))


def _domain(ds: xr.Dataset, frames: Sequence[int]) -> tuple[float, float, float, float]:
    """Bounding box (m) of the walls, open boundaries and the particles at ``frames``."""
    xs: list[np.ndarray] = []
    ys: list[np.ndarray] = []
    for name in ("wall_segments", "open_boundaries"):
        rows = _rows(ds, name)
        if rows.size:
            xs += [rows[:, 0], rows[:, 2]]
            ys += [rows[:, 1], rows[:, 3]]
    for k in frames:
        snap = ds.isel(time=k)
        r = 0.5 * snap["diameter"].values
        x, y = snap["x"].values, snap["y"].values
        xs += [x - r, x + r]
        ys += [y - r, y + r]
    xa = np.concatenate(xs) if xs else np.zeros(0)
    ya = np.concatenate(ys) if ys else np.zeros(0)
    xa, ya = xa[np.isfinite(xa)], ya[np.isfinite(ya)]
    if not xa.size or not ya.size:
        return (0.0, 1.0, 0.0, 1.0)
    x0, x1, y0, y1 = float(xa.min()), float(xa.max()), float(ya.min()), float(ya.max())
    pad = 0.02 * max(x1 - x0, y1 - y0, 1.0)
    return (x0 - pad, x1 + pad, y0 - pad, y1 + pad)


def _figsize(extent: tuple[float, float, float, float], dpi: float | None = None):
    """Figure size (inches) that fits axes of the extent's shape, labels and a colour bar."""
    width = max(extent[1] - extent[0], 1e-9)
    aspect = (extent[3] - extent[2]) / width
    if aspect < 0.35:  # long and flat: colour bar below
        axes_width = 8.8
        size = (10.0, min(max(axes_width * aspect + 2.1, 2.4), 8.0))
    else:  # colour bar at the right
        axes_width = min(7.5, 6.5 / aspect)
        size = (axes_width + 2.3, axes_width * aspect + 1.2)
    if dpi:  # whole pixels, even in both directions (for video encoders)
        size = tuple(2 * math.ceil(s * dpi / 2) / dpi for s in size)
    return size


def _max_diameter(ds: xr.Dataset) -> float:
    d = ds["diameter"].values
    d = d[np.isfinite(d)]
    return float(d.max()) if d.size else 1.0


def _check_extent(extent: Sequence[float] | None, default):
    if extent is None:
        return default
    e = tuple(float(v) for v in extent)
    if len(e) != 4 or not all(math.isfinite(v) for v in e) or e[1] <= e[0] or e[3] <= e[2]:
        raise InputError(f"extent: {extent!r}; expected (x_min, x_max, y_min, y_max) in m")
    return e


@dataclass
class _Frame:
    """What stays fixed over the frames of a figure or film."""

    field: str
    style: FieldStyle
    cmap: str | Colormap
    lo: float | None  # colour limits, SI
    hi: float | None
    velocity: bool
    every: int
    quiver_scale: float | None
    quiver_reference: float | None
    contours: bool
    edges: np.ndarray | None  # contour band edges, display units
    grid: RegularGrid | None
    kernel_radius: float | None
    smoothing: float | None  # radius (m) of the smoothed conservative fields
    extent: tuple[float, float, float, float]


def _draw_frame(
    ax: Axes, ds: xr.Dataset, k: int, fr: _Frame, colorbar: bool, gridded: xr.Dataset | None
) -> Any:
    snap = ds.isel(time=k)
    mappable = None
    if fr.contours:
        if gridded is None:
            gridded = contour_fields(
                snap, fr.grid, fr.kernel_radius, fr.smoothing, projection=map_projection_of(ds),
                land=_land_of(ds, fr.grid),
            )  # fmt: skip
        mappable = plot_contours(
            ax,
            gridded,
            fr.field,
            levels=fr.edges / fr.style.factor,
            cmap=fr.cmap,
            colorbar=False,
        )
    else:
        mappable = plot_particles(
            ax,
            snap["x"].values,
            snap["y"].values,
            snap["diameter"].values,
            _particle_values(snap, fr.field),
            field=fr.field,
            cmap=fr.cmap,
            vmin=fr.lo,
            vmax=fr.hi,
            colorbar=False,
        )
    _draw_coast(ax, ds, mappable if fr.contours else None)
    if fr.velocity:
        plot_velocity(
            ax,
            snap["x"].values,
            snap["y"].values,
            snap["u"].values,
            snap["v"].values,
            every=fr.every,
            scale=fr.quiver_scale,
            reference=fr.quiver_reference,
        )
    _map_frame(ax, map_projection_of(ds), fr.extent)
    ax.set_title(figure_title(ds, fr.style, float(elapsed_seconds(snap))))
    if colorbar and mappable is not None:  # after the limits: they set its orientation
        _colorbar(ax, mappable, _label(fr.style))
    return mappable


def _draw_coast(ax: Axes, coast: xr.Dataset | None, fields: Any = None) -> None:
    """Land, walls and open boundaries of ``coast`` (a particle file, or what
    :func:`coast_of_grid` read of one), with their legend. With ``fields`` (gridded fields'
    contours), the land is drawn over them, and they are kept inside the walls' box."""
    if coast is None:
        return
    walls = _rows(coast, "wall_segments")
    if fields is not None and walls.size:
        # the kernel reaches past the ice edge: keep the contours inside the walls' box
        x0, x1 = np.min(walls[:, [0, 2]]) * KM, np.max(walls[:, [0, 2]]) * KM
        y0, y1 = np.min(walls[:, [1, 3]]) * KM, np.max(walls[:, [1, 3]]) * KM
        if x1 > x0 and y1 > y0:  # a path, not a Rectangle, to keep the clip to the axes too
            box = MplPath([(x0, y0), (x1, y0), (x1, y1), (x0, y1), (x0, y0)], closed=True)
            fields.set_clip_path(box, ax.transData)
    if "land_x" in coast and "land_y" in coast:
        zorder = LAND_OVER_FIELDS if fields is not None else 0.5
        plot_land(ax, coast["land_x"].values, coast["land_y"].values, zorder=zorder)
    lines = [plot_walls(ax, walls), plot_open_boundaries(ax, _rows(coast, "open_boundaries"))]
    lines = [line for line in lines if line is not None]
    if lines:
        ax.legend(handles=lines, loc="lower right", fontsize="x-small", framealpha=0.8)


def _map_frame(ax: Axes, projection: Any, extent: tuple[float, float, float, float]) -> None:
    """The view ``extent`` (m) in km; on a map projection, the lon/lat graticule and a scale
    bar."""
    ax.set_xlim(extent[0] * KM, extent[1] * KM)
    ax.set_ylim(extent[2] * KM, extent[3] * KM)
    _km_axes(ax)
    if projection is not None:
        plot_graticule(ax, projection, extent)
        plot_scale_bar(ax, projection, extent)


def _land_of(coast: xr.Dataset | None, grid: RegularGrid) -> np.ndarray | None:
    """The cells of ``grid`` on the land of ``coast`` (a particle file), or None."""
    if coast is None or "land_x" not in coast or "land_y" not in coast:
        return None
    return land_cells(grid, coast["land_x"].values, coast["land_y"].values)


def figure_notes(fig: Figure, notes: Sequence[str | None]) -> Any:
    """Small print under a figure: the map projection, how the contours were gridded."""
    lines = [n for n in notes if n]
    if not lines:
        return None
    return fig.supxlabel("\n".join(lines), fontsize="x-small", color="0.25")


def _contour_note(frame: _Frame) -> str | None:
    """What the contours are: cells, kernel radius, smoothing radius."""
    if not frame.contours or frame.grid is None:
        return None
    if frame.field in SMOOTHED_FIELDS or GRID_ALIASES.get(frame.field) in SMOOTHED_FIELDS:
        how = (
            f"each particle's ice spread over {_length_label(frame.smoothing)} (Wendland C2 "
            "kernel radius), conserving the ice area and volume"
        )
    else:
        how = f"kernel means within {_length_label(frame.kernel_radius)} (Wendland C2)"
    return f"contours: particles gridded on {_length_label(frame.grid.dx)} cells, {how}"


def figure_title(ds: xr.Dataset, style: FieldStyle, seconds: float) -> str:
    """ "<case>, <field>, <time>": the scenario (and preset) from the file's attributes, the
    field drawn, and the date of a dated run or the elapsed days."""
    case = str(ds.attrs.get("scenario", "")).strip()
    preset = str(ds.attrs.get("preset", "")).strip()
    if case and preset:
        case = f"{case} ({preset})"
    parts = [case, style.name, time_label(ds, seconds)]
    return ", ".join(p for p in parts if p)


def _setup(
    ds: xr.Dataset,
    frames: Sequence[int],
    field: str,
    *,
    velocity: bool,
    every: int,
    contours: bool,
    grid_spacing: float | None,
    extent: Sequence[float] | None,
    cmap: str | Colormap | None,
    vmin: float | None,
    vmax: float | None,
    kernel_radius: float | None,
    smoothing: float | None = None,
) -> tuple[_Frame, xr.Dataset | None]:
    if isinstance(every, bool) or not isinstance(every, int | np.integer) or every < 1:
        raise InputError(f"every: {every!r}; must be an integer >= 1")
    box = _check_extent(extent, _domain(ds, frames))
    attrs = dict(ds[field].attrs) if field in ds else {}
    style = field_style(field, attrs, gridded=contours)
    grid = None
    gridded = None
    reach = kernel_radius
    if contours:
        spacing = grid_spacing if grid_spacing is not None else 0.5 * _max_diameter(ds)
        grid = RegularGrid.covering(*box, spacing)
        if reach is None:
            reach = default_kernel_radius(_max_diameter(ds), spacing)
        if smoothing is None:
            smoothing = default_smoothing_radius(_max_diameter(ds), spacing)
        gridded = contour_fields(
            ds.isel(time=list(frames)), grid, reach, smoothing, projection=map_projection_of(ds),
            land=_land_of(ds, grid),
        )  # fmt: skip
        values = _grid_field(gridded, field).values
        empty = _empty_cells(gridded)
        if empty is not None:
            values = np.where(empty.values, np.nan, values)
    else:
        values = np.concatenate([_particle_values(ds.isel(time=k), field) for k in frames])
    lo, hi = _limits(values, vmin, vmax, style.upper)
    edges = None
    if contours:
        exact = vmin is not None or vmax is not None
        edges = _band_edges(lo * style.factor, hi * style.factor, 11, exact, style)
    scale = reference = None
    if velocity:
        speeds = [
            np.nanmax(s) if np.isfinite(s).any() else 0.0
            for s in (np.hypot(ds["u"].values[k], ds["v"].values[k]) for k in frames)
        ]
        fastest = float(max(speeds)) if speeds else 0.0
        first = ds.isel(time=frames[0])
        x, y = first["x"].values, first["y"].values
        every = arrow_stride(x, y, every, box)
        count = max(int(np.isfinite(x).sum()) // every, 1)
        scale = _quiver_scale(x, y, fastest, count)
        reference = _nice_speed(fastest)
    frame = _Frame(
        field=field,
        style=style,
        cmap=cmap or style.cmap,
        lo=lo,
        hi=hi,
        velocity=velocity,
        every=int(every),
        quiver_scale=scale,
        quiver_reference=reference,
        contours=contours,
        edges=edges,
        grid=grid,
        kernel_radius=reach,
        smoothing=smoothing,
        extent=box,
    )
    return frame, gridded


def snapshot_figure(
    ds: xr.Dataset | str | Path,
    time: str | float,
    field: str = "thickness",
    velocity: bool = False,
    every: int = 4,
    contours: bool = False,
    grid_spacing: float | None = None,
    *,
    extent: Sequence[float] | None = None,
    cmap: str | Colormap | None = None,
    vmin: float | None = None,
    vmax: float | None = None,
    kernel_radius: float | None = None,
    smoothing_radius: float | None = None,
    panels: int | None = None,
) -> Figure:
    """A map of the ice at the output time nearest ``time``, as in the paper's figures.

    Args:
        ds: floedem output (xarray Dataset or path of the NetCDF file).
        time: seconds, or a string such as "4.5d", "12h", "3600s" (see :func:`parse_time`);
            the nearest output time is drawn and named in the title ("t = 4.50 d").
        field: the colour field: a particle variable (thickness, concentration, diameter,
            mass, u, v) or "speed"; with ``contours``, a gridded field (concentration,
            siconc, sithick, sivol, u, v, siu, siv, sidivvel, sishevel, speed; the old
            area_fraction and ice_volume_per_area name siconc and sivol).
        velocity: add velocity arrows, one per ``every`` particles, with a key in m/s.
        every: arrow spacing in particles.
        contours: draw filled contours of the field gridded from the particles
            (:func:`contour_fields`: the kernel means of :mod:`floedem.analysis.gridding` and
            siconc, sivol, sithick spread by the same kernel, conserving the ice, none on land)
            instead of the particles; the radius is named under the figure.
        grid_spacing: cell size (m) of the contour grid; default half the largest particle
            diameter.
        extent: (x_min, x_max, y_min, y_max) in m to show; default the walls and the ice.
        cmap: colour map; default the field's.
        vmin, vmax: colour limits in SI units (0.8 for 80%); default the data's.
        kernel_radius: radius (m) of the contours' kernel means (concentration, thickness,
            u, v); default :func:`default_kernel_radius` (the largest diameter or 1.5 cells,
            the larger).
        smoothing_radius: radius (m) over which the contours' siconc, sivol and sithick
            spread each particle's ice; default :func:`default_smoothing_radius` (2.5 largest
            diameters or 1.5 cells, the larger).
        panels: split the view along x into this many stacked panels; default one, or for a
            view more than SPLIT_ASPECT times longer than wide (the paper's channel), enough
            panels that each is about PANEL_ASPECT times longer than wide. Such a default
            view follows the ice: where the ice spans less than FOLLOW_FRACTION of it (a jam
            at the boom), the panels show only the ice's stretch, under an overview strip of
            the whole view with that stretch marked.

    Returns:
        The figure (walls drawn from ``wall_segments``, open boundaries dashed; on a map
        projection a lon/lat graticule, a scale bar and the projection named under it).
    """
    ds = _dataset(ds)
    k = _nearest_index(ds, time)
    frame, gridded = _setup(
        ds, [k], field, velocity=velocity, every=every, contours=contours,
        grid_spacing=grid_spacing, extent=extent, cmap=cmap, vmin=vmin, vmax=vmax,
        kernel_radius=kernel_radius, smoothing=smoothing_radius,
    )  # fmt: skip
    follow = extent is None and panels is None and _is_long(frame.extent)
    span = _ice_span(ds, k, frame.extent) if follow else frame.extent
    views = _panel_extents(span, panels)
    if len(views) == 1 and span == frame.extent:
        fig = Figure(figsize=_figsize(frame.extent), layout="compressed")
        _draw_frame(fig.add_subplot(), ds, k, frame, colorbar=True, gridded=gridded)
    else:
        fig = _split_figure(ds, k, frame, gridded, views, overview=span != frame.extent)
    figure_notes(fig, [projection_label(ds), _contour_note(frame)])
    return fig


def _split_figure(
    ds: xr.Dataset,
    k: int,
    frame: _Frame,
    gridded: xr.Dataset | None,
    views: list[tuple[float, float, float, float]],
    overview: bool,
) -> Figure:
    """Stacked panels along x, one colour bar; with ``overview``, a strip of the whole view
    on top, the stretch the panels show marked on it."""
    width, height = _figsize(views[0])
    rows = len(views) + int(overview)
    ratios = ([OVERVIEW_HEIGHT] if overview else []) + [1.0] * len(views)
    fig = Figure(figsize=(width, height * sum(ratios)), layout="compressed")
    axes = list(np.atleast_1d(fig.subplots(rows, 1, height_ratios=ratios)))
    if overview:
        _draw_overview(axes.pop(0), ds, k, frame, (views[0][0], views[-1][1]))
    for i, (ax, view) in enumerate(zip(axes, views, strict=True)):
        part = dataclasses.replace(frame, extent=view)
        mappable = _draw_frame(ax, ds, k, part, colorbar=False, gridded=gridded)
        if i or overview:
            ax.set_title(f"x = {view[0] * KM:.0f} to {view[1] * KM:.0f} km", fontsize="small")
        if i and ax.get_legend() is not None:  # one legend, on the first panel
            ax.get_legend().remove()
        if i == len(views) - 1 and mappable is not None:
            _colorbar_for(fig, axes, mappable, _label(frame.style))
    return fig


OVERVIEW_HEIGHT = 0.45
"""Height of a split view's overview strip, relative to one panel."""


def _draw_overview(
    ax: Axes, ds: xr.Dataset, k: int, frame: _Frame, shown: tuple[float, float]
) -> None:
    """The whole view in outline, under the figure's title: walls, open boundaries, land, the
    ice's centres, and the stretch ``shown`` (x0, x1 in m) shaded."""
    snap = ds.isel(time=k)
    extent = frame.extent
    if "land_x" in ds and "land_y" in ds:
        plot_land(ax, ds["land_x"].values, ds["land_y"].values)
    plot_walls(ax, _rows(ds, "wall_segments"), linewidth=0.8, label=None)
    plot_open_boundaries(ax, _rows(ds, "open_boundaries"), linewidth=0.6, label=None)
    x, y = snap["x"].values * KM, snap["y"].values * KM
    ax.plot(x, y, ",", color="tab:blue", rasterized=True)
    ax.axvspan(shown[0] * KM, shown[1] * KM, color="tab:orange", alpha=0.25, lw=0)
    ax.set_xlim(extent[0] * KM, extent[1] * KM)
    ax.set_ylim(extent[2] * KM, extent[3] * KM)
    _km_axes(ax)
    ax.set_title(figure_title(ds, frame.style, float(elapsed_seconds(snap))))


def _is_long(extent: tuple[float, float, float, float]) -> bool:
    """A view longer along x than SPLIT_ASPECT times its width (the paper's channel)."""
    return (extent[1] - extent[0]) > SPLIT_ASPECT * max(extent[3] - extent[2], 1e-9)


def _ice_span(ds: xr.Dataset, k: int, extent: tuple[float, float, float, float]):
    """The stretch of ``extent`` along x that holds the ice at frame k (its disks, a margin of
    FOLLOW_MARGIN of the view's width each side), so that split panels follow the ice."""
    snap = ds.isel(time=k)
    x, r = snap["x"].values, 0.5 * snap["diameter"].values
    ok = np.isfinite(x) & np.isfinite(r)
    if not ok.any():
        return extent
    margin = FOLLOW_MARGIN * (extent[3] - extent[2])
    x0 = max(extent[0], float((x[ok] - r[ok]).min()) - margin)
    x1 = min(extent[1], float((x[ok] + r[ok]).max()) + margin)
    if x1 - x0 >= FOLLOW_FRACTION * (extent[1] - extent[0]):
        return extent
    return (x0, x1, extent[2], extent[3])


FOLLOW_MARGIN = 0.5
"""Margin (in view widths) kept beyond the ice at each end of a view that follows the ice."""
FOLLOW_FRACTION = 0.8
"""A long view follows the ice only where the ice spans less than this fraction of it."""


SPLIT_ASPECT = 8.0
"""A view longer than this many times its width is split into stacked panels by default."""
PANEL_ASPECT = 4.0
"""The length-to-width ratio each panel of a split view aims at."""


def _panel_extents(
    extent: tuple[float, float, float, float], panels: int | None
) -> list[tuple[float, float, float, float]]:
    """The views (x0, x1, y0, y1) of consecutive stretches of ``extent`` along x."""
    x0, x1, y0, y1 = extent
    if panels is None:
        aspect = (x1 - x0) / max(y1 - y0, 1e-9)
        panels = math.ceil(aspect / PANEL_ASPECT) if aspect > SPLIT_ASPECT else 1
    if isinstance(panels, bool) or not isinstance(panels, int | np.integer) or panels < 1:
        raise InputError(f"panels: {panels!r}; must be an integer >= 1")
    edges = np.linspace(x0, x1, int(panels) + 1)
    return [(float(a), float(b), y0, y1) for a, b in itertools.pairwise(edges)]


def _colorbar_for(fig: Figure, axes: list[Axes], mappable: Any, label: str) -> Colorbar:
    """One colour bar below a column of panels."""
    bar = fig.colorbar(mappable, ax=axes, location="bottom", fraction=0.05, shrink=0.6, aspect=45)
    bar.set_label(label)
    return bar


def _grid_extent(ds: xr.Dataset) -> tuple[float, float, float, float]:
    """(x0, x1, y0, y1) (m) of the cell edges of a gridded dataset."""
    edges = []
    for name in ("x", "y"):
        centres = np.asarray(ds[name].values, dtype=np.float64)
        step = float(np.median(np.diff(centres))) if centres.size > 1 else 0.0
        if not step > 0:
            step = float(ds.attrs.get("grid_spacing", 0.0) or 0.0)
        edges += [float(centres.min()) - 0.5 * step, float(centres.max()) + 0.5 * step]
    if not (edges[1] > edges[0] and edges[3] > edges[2]):
        edges = [edges[0], edges[0] + 1.0, edges[2], edges[2] + 1.0]
    return (edges[0], edges[1], edges[2], edges[3])


def _grid_coast(ds: xr.Dataset, coast: xr.Dataset | str | Path | None) -> xr.Dataset | None:
    """The coast to draw on a map of gridded output: ``coast`` (a particle file or its path),
    or by default the particle file beside the gridded one (:func:`coast_of_grid`)."""
    if coast is None:
        return coast_of_grid(ds) if map_projection_of(ds) is not None else None
    if isinstance(coast, str | Path):
        path = Path(coast)
        if not path.exists():
            raise InputError(f"coast: {str(path)!r} does not exist")
        with xr.open_dataset(path) as opened:
            names = [n for n in COAST_VARIABLES if n in opened.variables]
            return opened[names].load()
    if not isinstance(coast, xr.Dataset):
        raise InputError(f"coast: {type(coast).__name__}; expected a particle file or its path")
    return coast


def _grid_note(ds: xr.Dataset) -> str | None:
    """What the gridded file's fields are: cell size and kernel radius, from its attributes."""
    spacing, radius = ds.attrs.get("grid_spacing"), ds.attrs.get("kernel_radius")
    if spacing is None:
        return None
    note = f"gridded output: {_length_label(float(spacing))} cells"
    if radius is not None:
        note += f", kernel means within {_length_label(float(radius))}"
    return note + " (the run's fields as written, not smoothed for the figure)"


def _draw_grid_frame(
    ax: Axes,
    snap: xr.Dataset,
    field: str,
    coast: xr.Dataset | None,
    extent: tuple[float, float, float, float],
    projection: Any,
    **contour_options: Any,
) -> Any:
    """One time of a gridded file on ``ax``: contours, land over them, walls, the map frame."""
    filled = plot_contours(ax, snap, field, colorbar=False, **contour_options)
    _draw_coast(ax, coast, filled)
    _map_frame(ax, projection, extent)
    return filled


def grid_figure(
    ds: xr.Dataset | str | Path,
    time: str | float,
    field: str = "sivol",
    *,
    cmap: str | Colormap | None = None,
    vmin: float | None = None,
    vmax: float | None = None,
    coast: xr.Dataset | str | Path | None = None,
) -> Figure:
    """Filled contours of a field of floedem's gridded output (``_grid.nc``) at the output
    time nearest ``time`` (seconds or a string, as :func:`snapshot_figure`).

    On a map projection (the file's ``crs``) the map is drawn as the particle maps are: the
    land shaded (over the field, which the gridding spreads past the coast), the walls and open
    boundaries, a lon/lat graticule, a scale bar and the projection named under it. The
    gridded file holds no coast, so ``coast`` is read from a particle file: by default
    ``OUT.nc`` beside ``OUT_grid.nc`` (:func:`coast_of_grid`), or the particle file (or its
    path) given.
    """
    ds = _dataset(ds)
    coast = _grid_coast(ds, coast)
    k = _nearest_index(ds, time)
    snap = ds.isel(time=k)
    extent = _grid_extent(ds)
    projection = map_projection_of(ds)
    fig = Figure(figsize=_figsize(extent), layout="compressed")
    ax = fig.add_subplot()
    filled = _draw_grid_frame(
        ax, snap, field, coast, extent, projection, cmap=cmap, vmin=vmin, vmax=vmax
    )
    attrs = dict(ds[field].attrs) if field in ds else {}
    style = field_style(field, attrs, gridded=True)
    ax.set_title(figure_title(ds, style, float(elapsed_seconds(snap))))
    if filled is not None:
        _colorbar(ax, filled, _label(style))
    figure_notes(fig, [projection_label(ds), _grid_note(ds)])
    return fig


def _series(ds: xr.Dataset, name: str) -> np.ndarray | None:
    return np.asarray(ds[name].values, dtype=np.float64) if name in ds else None


def fsd_figure(ds: xr.Dataset | str | Path, time: str | float) -> Figure:
    """The floe size distribution at the output time nearest ``time``: the share of floes at
    least d across against d (log-log; floes are the bonded clusters of ``floe_id``, d the
    diameter of a disk of their ice area), with the power law fitted by maximum likelihood
    (:func:`floedem.analysis.floes.fit_power_law`; its CCDF falls as d^(1 - alpha))."""
    from floedem.analysis.floes import fit_power_law, floe_areas, floe_diameters, particle_areas

    ds = _dataset(ds)
    if "floe_id" not in ds:
        raise InputError(
            "field: 'floe_id' is not in the file; write it with refreezing.floe_ids = true"
        )
    k = _nearest_index(ds, time)
    snap = ds.isel(time=k)
    ids = snap["floe_id"].values
    area = particle_areas(snap["concentration"].values, snap["diameter"].values)
    ok = np.isfinite(ids) & (ids >= 0) & np.isfinite(area)
    if not ok.any():
        raise InputError(f"floe_id: no floes at t = {elapsed_seconds(snap) / DAY:.2f} d")
    areas = floe_areas(np.where(ok, ids, -1), np.where(ok, area, 0.0))
    d = np.sort(floe_diameters(areas[areas > 0]))[::-1]
    fig = Figure(figsize=(6.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    share = np.arange(1, len(d) + 1) / len(d)
    ax.loglog(d * KM, share, "o", ms=3, label=f"{len(d)} floes")
    fit = fit_power_law(d)
    if np.isfinite(fit.alpha):
        tail = d[d >= fit.x_min]
        line = (fit.n_tail / len(d)) * (tail / fit.x_min) ** (1.0 - fit.alpha)
        ax.loglog(tail * KM, line, "-", label=f"alpha = {fit.alpha:.2f} +- {fit.sigma:.2f} "
                  f"(d >= {fit.x_min * KM:.2g} km)")  # fmt: skip
    ax.set_xlabel("floe diameter d (km)")
    ax.set_ylabel("share of floes at least d across")
    ax.set_title(f"floe sizes, t = {elapsed_seconds(snap) / DAY:.2f} d")
    ax.legend()
    return fig


def time_series_figure(ds: xr.Dataset | str | Path) -> Figure:
    """Total mass, kinetic energy and largest thickness against time (days).

    The mass panel shows the relative change of the total mass (particles in the model plus
    ``mass_left``, the mass that has left through open boundaries) from the start, which should
    stay at round-off, and the share of the initial mass that has left. Kinetic energy is the
    output's ``kinetic_energy`` (or (1/2) m |V|^2 summed, when absent).
    """
    ds = _dataset(ds)
    days = elapsed_seconds(ds) / DAY
    mass = np.asarray(ds["mass"].values, dtype=np.float64)
    inside = np.where(np.isfinite(mass), mass, 0.0).sum(axis=1)
    left = _series(ds, "mass_left")
    left = np.zeros_like(inside) if left is None else np.nan_to_num(left)
    total = inside + left
    kinetic = _series(ds, "kinetic_energy")
    if kinetic is None:
        speed2 = ds["u"].values ** 2 + ds["v"].values ** 2
        kinetic = 0.5 * np.where(np.isfinite(speed2 * mass), speed2 * mass, 0.0).sum(axis=1)
    h = np.asarray(ds["thickness"].values, dtype=np.float64)
    has = np.isfinite(h).any(axis=1)
    hmax = np.full(days.shape, np.nan)
    hmax[has] = np.max(np.where(np.isfinite(h[has]), h[has], -np.inf), axis=1)

    fig = Figure(figsize=(8.0, 7.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    ax = axes[0]
    ax.plot(days, total / total[0] - 1.0 if total[0] > 0 else total * 0.0, color="C0")
    ax.set_ylabel("relative change of\ntotal mass")
    ax.ticklabel_format(axis="y", style="sci", scilimits=(-3, 3), useMathText=True)
    if np.any(left > 0) and total[0] > 0:
        twin = ax.twinx()
        twin.plot(days, 100.0 * left / total[0], color="C1", linestyle="--")
        twin.set_ylabel("mass left (%)", color="C1")
        twin.tick_params(axis="y", colors="C1")
    ax.set_title("mass in the model plus mass that left, relative to the start")
    axes[1].plot(days, kinetic, color="C2")
    axes[1].set_ylabel("kinetic energy (J)")
    axes[2].plot(days, hmax, color="C3")
    axes[2].set_ylabel("largest thickness (m)")
    axes[2].set_xlabel("time (d)")
    for a in axes:
        a.grid(True, alpha=0.3)
    title = ds.attrs.get("scenario") or ds.attrs.get("title")
    if title:
        fig.suptitle(str(title))
    return fig


def _frame_indices(count: int, stride: int, max_frames: int | None) -> list[int]:
    if isinstance(stride, bool) or not isinstance(stride, int | np.integer) or stride < 1:
        raise InputError(f"stride: {stride!r}; must be an integer >= 1")
    frames = list(range(0, count, int(stride)))
    if max_frames is not None:
        if isinstance(max_frames, bool) or not isinstance(max_frames, int | np.integer):
            raise InputError(f"max_frames: {max_frames!r}; must be an integer >= 1")
        if max_frames < 1:
            raise InputError(f"max_frames: {max_frames!r}; allowed range >= 1")
        if len(frames) > max_frames:
            pick = np.unique(np.round(np.linspace(0, len(frames) - 1, max_frames)).astype(int))
            frames = [frames[i] for i in pick]
    return frames


def _movie_writer(path: Path, fps: float) -> tuple[Path, animation.AbstractMovieWriter]:
    """The writer for ``path`` (ffmpeg for videos, Pillow for GIFs) and the path it writes:
    without ffmpeg a video becomes a GIF next to it, with a warning."""
    if path.suffix.lower() == ".gif":
        writer: animation.AbstractMovieWriter = animation.PillowWriter(fps=fps)
    elif animation.writers.is_available("ffmpeg"):
        writer = animation.FFMpegWriter(fps=fps)
    else:
        gif = path.with_suffix(".gif")
        warnings.warn(
            f"animate: ffmpeg is not available, so {path.name} cannot be written; writing "
            f"the GIF {gif} instead",
            FloedemWarning,
            stacklevel=3,
        )
        path = gif
        writer = animation.PillowWriter(fps=fps)
    return path, writer


def animate(
    ds: xr.Dataset | str | Path,
    path: str | Path,
    field: str = "thickness",
    fps: float = 10,
    *,
    velocity: bool = False,
    every: int = 4,
    contours: bool = False,
    grid_spacing: float | None = None,
    stride: int = 1,
    max_frames: int | None = None,
    extent: Sequence[float] | None = None,
    cmap: str | Colormap | None = None,
    vmin: float | None = None,
    vmax: float | None = None,
    kernel_radius: float | None = None,
    smoothing_radius: float | None = None,
    dpi: float = 100,
) -> Path:
    """Write a film of the run, one frame per output time, and return the file written.

    An MP4 (matplotlib's FFMpegWriter) is written when ffmpeg is available, a GIF
    (PillowWriter) otherwise; a path ending in ``.gif`` always gives a GIF. When an MP4 (or any
    other video) is asked for without ffmpeg, the GIF is written next to it (same name, suffix
    ``.gif``) with a :class:`~floedem.errors.FloedemWarning`; the path returned is the one
    written. Colour limits and the arrow scale are fixed over all frames.

    Args:
        ds: floedem output (xarray Dataset or path).
        path: the file to write.
        field, velocity, every, contours, grid_spacing, extent, cmap, vmin, vmax,
            kernel_radius, smoothing_radius: as for :func:`snapshot_figure`.
        fps: frames per second.
        stride: use every ``stride``-th output time.
        max_frames: at most this many frames, evenly spaced over the run.
        dpi: resolution of the frames.
    """
    ds = _dataset(ds)
    if not (isinstance(fps, int | float) and not isinstance(fps, bool) and fps > 0):
        raise InputError(f"fps: {fps!r}; must be a number > 0")
    path = Path(path)
    frames = _frame_indices(ds.sizes["time"], stride, max_frames)
    frame, gridded = _setup(
        ds, frames, field, velocity=velocity, every=every, contours=contours,
        grid_spacing=grid_spacing, extent=extent, cmap=cmap, vmin=vmin, vmax=vmax,
        kernel_radius=kernel_radius, smoothing=smoothing_radius,
    )  # fmt: skip
    path, writer = _movie_writer(path, fps)
    path.parent.mkdir(parents=True, exist_ok=True)

    fig = Figure(figsize=_figsize(frame.extent, dpi), dpi=dpi, layout="compressed")
    ax = fig.add_subplot()
    figure_notes(fig, [projection_label(ds), _contour_note(frame)])
    # draw the first frame to fix the axes, then a colour bar that never changes
    _draw_frame(ax, ds, frames[0], frame, colorbar=False, gridded=_pick(gridded, 0))
    norm = Normalize(frame.lo * frame.style.factor, frame.hi * frame.style.factor)
    if frame.contours:
        cm = colormaps[frame.cmap] if isinstance(frame.cmap, str) else frame.cmap
        bar_map = ScalarMappable(BoundaryNorm(frame.edges, cm.N), cm)
    else:
        bar_map = ScalarMappable(norm, frame.cmap)
    _colorbar(ax, bar_map, _label(frame.style))
    fig.draw_without_rendering()
    fig.set_layout_engine("none")  # keep the layout of the first frame for all frames
    with writer.saving(fig, str(path), dpi):
        for n, k in enumerate(frames):
            if n:
                ax.cla()
                _draw_frame(ax, ds, k, frame, colorbar=False, gridded=_pick(gridded, n))
            writer.grab_frame()
    return path


def animate_grid(
    ds: xr.Dataset | str | Path,
    path: str | Path,
    field: str = "sivol",
    fps: float = 10,
    *,
    stride: int = 1,
    max_frames: int | None = None,
    cmap: str | Colormap | None = None,
    vmin: float | None = None,
    vmax: float | None = None,
    dpi: float = 100,
    coast: xr.Dataset | str | Path | None = None,
) -> Path:
    """A film of a field of floedem's gridded output (``_grid.nc``): filled contours, one frame
    per output time, with bands fixed over the run, drawn as :func:`grid_figure` draws them
    (``coast`` as there); MP4 or GIF as :func:`animate`."""
    ds = _dataset(ds)
    if not (isinstance(fps, int | float) and not isinstance(fps, bool) and fps > 0):
        raise InputError(f"fps: {fps!r}; must be a number > 0")
    frames = _frame_indices(ds.sizes["time"], stride, max_frames)
    attrs = dict(ds[field].attrs) if field in ds else {}
    style = field_style(field, attrs, gridded=True)
    values = _grid_field(ds.isel(time=frames), field).values
    lo, hi = _limits(values, vmin, vmax, style.upper)
    edges = _band_edges(lo * style.factor, hi * style.factor, 11, vmin is not None, style)
    path, writer = _movie_writer(Path(path), fps)
    path.parent.mkdir(parents=True, exist_ok=True)
    coast = _grid_coast(ds, coast)
    extent = _grid_extent(ds)
    projection = map_projection_of(ds)
    fig = Figure(figsize=_figsize(extent, dpi), dpi=dpi, layout="compressed")
    ax = fig.add_subplot()
    figure_notes(fig, [projection_label(ds), _grid_note(ds)])

    def draw(k: int) -> Any:
        snap = ds.isel(time=k)
        filled = _draw_grid_frame(
            ax, snap, field, coast, extent, projection, levels=edges / style.factor, cmap=cmap
        )
        ax.set_title(figure_title(ds, style, float(elapsed_seconds(snap))))
        return filled

    cm = colormaps[cmap or style.cmap] if not isinstance(cmap, Colormap) else cmap
    draw(frames[0])
    _colorbar(ax, ScalarMappable(BoundaryNorm(edges, cm.N), cm), _label(style))
    fig.draw_without_rendering()
    fig.set_layout_engine("none")
    with writer.saving(fig, str(path), dpi):
        for n, k in enumerate(frames):
            if n:
                ax.cla()
                draw(k)
            writer.grab_frame()
    return path


def _pick(gridded: xr.Dataset | None, n: int) -> xr.Dataset | None:
    return None if gridded is None else gridded.isel(time=n)


__all__ = [
    "FIELD_STYLES",
    "GRID_FIELD_STYLES",
    "FieldStyle",
    "ScaleBar",
    "animate",
    "animate_grid",
    "coast_of_grid",
    "contour_fields",
    "default_kernel_radius",
    "default_smoothing_radius",
    "field_style",
    "grid_figure",
    "parse_time",
    "plot_contours",
    "plot_graticule",
    "plot_land",
    "plot_open_boundaries",
    "plot_particles",
    "plot_scale_bar",
    "plot_velocity",
    "plot_walls",
    "projection_label",
    "snapshot_figure",
    "time_series_figure",
]

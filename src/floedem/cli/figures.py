"""``floedem plot``, ``floedem animate`` and ``floedem info``: figures and summaries of output.

Each command reads a NetCDF file written by ``floedem run`` (or by
:class:`floedem.output.netcdf.NetCDFWriter`). Mistakes (a missing or unreadable file, a file that
is not floedem output, an unknown field, a bad time or extent) end with one message and exit
status 2, never a traceback.

The figures are drawn with :mod:`floedem.plotting`, which uses matplotlib's object-oriented API
only (no ``pyplot``), so they are rendered by Agg whatever display there is. matplotlib, xarray
and :mod:`floedem.plotting` are imported when a command runs, not when the command line starts.
"""

from __future__ import annotations

import contextlib
import math
import subprocess
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import TYPE_CHECKING, NoReturn

import click
import numpy as np

from floedem.analysis.summary import (
    format_time,
    grid_summary,
    is_grid_file,
    output_times,
    summary,
)
from floedem.errors import FloedemError, FloedemWarning
from floedem.output.schema import GRID_FIELDS, PARTICLE_NAMES
from floedem.units import DAY

if TYPE_CHECKING:
    import xarray as xr


VIDEO_SUFFIXES = (".mp4", ".m4v", ".mov", ".mkv")
"""Film files written with ffmpeg; ``.gif`` is always possible."""


# ---------------------------------------------------------------------------------------------
# helpers


def _fail(message: str) -> NoReturn:
    click.echo(f"error: {message}", err=True)
    sys.exit(2)


def _note(message: str) -> None:
    click.echo(message, err=True)


def _strip_name(message: str, name: str) -> str:
    """``message`` without a leading ``"name: "`` (floedem's messages start with the field)."""
    prefix = f"{name}: "
    return message[len(prefix) :] if message.startswith(prefix) else message


@contextlib.contextmanager
def _floedem_warnings() -> Iterator[list[warnings.WarningMessage]]:
    """Print floedem's warnings as "warning: ..." (under pytest they would be errors).

    Yields the list of the warnings recorded so far (see :func:`_hush`). Other warnings are
    issued again once the block is left, to the filters in force outside it.
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FloedemWarning)
        try:
            yield caught
        finally:
            recorded = list(caught)
    for w in recorded:
        if issubclass(w.category, FloedemWarning):
            if not getattr(w, "_floedem_hushed", False):
                _note(f"warning: {w.message}")
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def _hush(caught: list[warnings.WarningMessage], start: str) -> None:
    """Do not print the floedem warnings in ``caught`` whose message starts with ``start``."""
    for w in caught:
        if str(w.message).startswith(start):
            w._floedem_hushed = True  # type: ignore[attr-defined]


@contextlib.contextmanager
def _open_output(path: Path, grid: bool = False) -> Iterator[xr.Dataset]:
    """The floedem output file at ``path``, opened lazily; exits with status 2 if unusable.
    With ``grid``, floedem's gridded output (``_grid.nc``) is accepted too."""
    import xarray as xr

    try:
        ds = xr.open_dataset(path)
    except FileNotFoundError:
        _fail(f"{path}: no such file")
    except IsADirectoryError:
        _fail(f"{path}: is a directory, not a floedem output file")
    except (OSError, ValueError, RuntimeError) as exc:
        from floedem.output.files import holder

        writer = holder(path)
        if writer is not None:
            _fail(
                f"{path}: being written by a {writer}; to read it while it runs, set "
                "HDF5_USE_FILE_LOCKING=FALSE in the environment of this command"
            )
        text = str(exc)
        if "did not find a match" in text or "Unknown file format" in text:
            _fail(f"{path}: not a NetCDF file; expected the output of 'floedem run'")
        hint = ""
        if "lock" in text.lower():
            hint = " (if a run is still writing it, set HDF5_USE_FILE_LOCKING=FALSE)"
        reason = getattr(exc, "strerror", None) or (text.splitlines()[0] if text else repr(exc))
        if "HDF error" in reason:
            reason += "; the file may be damaged or incomplete"
        _fail(f"{path}: cannot be read as NetCDF ({reason}){hint}")
    with ds:
        if grid and is_grid_file(ds):
            if ds.sizes["time"] == 0:
                _fail(f"{path}: no output times in the file yet")
        else:
            _check_output(ds, path)
        yield ds


def _check_output(ds: xr.Dataset, path: Path) -> None:
    missing = [name for name in PARTICLE_NAMES if name not in ds.variables]
    if "time" not in ds.dims or "particle" not in ds.dims or missing:
        lacks = ", ".join(missing) if missing else "the dimensions time and particle"
        _fail(
            f"{path}: not floedem output (it lacks {lacks}); expected a file written by "
            f"'floedem run' with particle variables {', '.join(PARTICLE_NAMES)}"
        )
    for name in PARTICLE_NAMES:
        if ds[name].dims != ("time", "particle"):
            _fail(
                f"{path}: not floedem output ({name} has dimensions {ds[name].dims}; expected "
                f"(time, particle))"
            )
    if ds.sizes["time"] == 0:
        _fail(f"{path}: no output times in the file yet")


def _time_callback(ctx: click.Context, param: click.Parameter, value: str | None) -> float | None:
    if value is None:
        return None
    from floedem.plotting import parse_time

    try:
        return parse_time(value)
    except FloedemError as exc:
        raise click.BadParameter(_strip_name(str(exc), "time")) from None


def _extent_callback(ctx: click.Context, param: click.Parameter, value: str | None):
    """ "x0,x1,y0,y1" in km -> (x0, x1, y0, y1) in m."""
    if value is None:
        return None
    usage = f"{value!r}; expected four numbers x0,x1,y0,y1 in km, e.g. '0,50,-5,25'"
    try:
        numbers = [float(part) for part in value.split(",")]
    except ValueError:
        raise click.BadParameter(usage) from None
    if len(numbers) != 4 or not all(math.isfinite(v) for v in numbers):
        raise click.BadParameter(usage)
    x0, x1, y0, y1 = numbers
    if not (x1 > x0 and y1 > y0):
        raise click.BadParameter(f"{value!r}; needs x0 < x1 and y0 < y1 (km)")
    return tuple(1e3 * v for v in numbers)


def _finite_callback(ctx: click.Context, param: click.Parameter, value: float | None):
    if value is not None and not math.isfinite(value):
        raise click.BadParameter(f"{value!r}; must be a finite number")
    return value


def _cmap_callback(ctx: click.Context, param: click.Parameter, value: str | None):
    if value is None:
        return None
    from matplotlib import colormaps

    if value not in colormaps:
        raise click.BadParameter(
            f"{value!r} is not a matplotlib colour map (e.g. viridis, cividis, magma, RdBu_r)"
        )
    return value


def _allowed_fields(ds: xr.Dataset, contours: bool) -> list[str]:
    if contours:
        return list(GRID_FIELDS)
    names = [name for name, var in ds.data_vars.items() if var.dims == ("time", "particle")]
    return sorted([*names, "speed"])


def _check_field(ds: xr.Dataset, field: str, contours: bool) -> None:
    allowed = _allowed_fields(ds, contours)
    if field in allowed:
        return
    message = f"{field!r}; allowed: {', '.join(allowed)}"
    if contours:
        message += " (with --contours)"
    elif field in GRID_FIELDS:
        message += f"; {field} is a gridded field: add --contours"
    raise click.BadParameter(message, param_hint="'--field'")


def _colour_limits(
    ds: xr.Dataset, field: str, vmin: float | None, vmax: float | None
) -> tuple[float | None, float | None]:
    """--vmin/--vmax (in the colour bar's units) -> SI, as the plotting functions take them."""
    from floedem.plotting import field_style

    if vmin is not None and vmax is not None and not vmax > vmin:
        raise click.BadParameter(f"{vmax!r}; must be > --vmin = {vmin!r}", param_hint="'--vmax'")
    style = field_style(field, dict(ds[field].attrs) if field in ds else {})
    return (
        None if vmin is None else vmin / style.factor,
        None if vmax is None else vmax / style.factor,
    )


def _check_figure_suffix(out: Path) -> None:
    from matplotlib.backend_bases import FigureCanvasBase

    formats = FigureCanvasBase.get_supported_filetypes()
    if out.suffix.lower().lstrip(".") not in formats:
        shown = ", ".join(f".{s}" for s in ("png", "pdf", "svg", "jpg") if s in formats)
        raise click.BadParameter(
            f"{str(out)!r}: unknown figure format {out.suffix or '(no suffix)'!r}; use {shown}, "
            f"or another of {', '.join(sorted(formats))}",
            param_hint="'--out'",
        )


def _ignored_without(ctx: click.Context, names: tuple[str, ...], flag: str) -> None:
    given = [
        n for n in names if ctx.get_parameter_source(n) is click.core.ParameterSource.COMMANDLINE
    ]
    if given:
        options = ", ".join("--" + n.replace("_", "-") for n in given)
        _note(f"warning: {options} {'is' if len(given) == 1 else 'are'} ignored {flag}")


# ---------------------------------------------------------------------------------------------
# options shared by plot and animate


def _contour_length(name: str, help: str):
    """An optional length (m, > 0) of the --contours grid: its cells or a kernel's radius."""
    return click.option(
        name, type=click.FloatRange(min=0, min_open=True), default=None, metavar="METRES", help=help
    )


def _field_option_list() -> list:
    """Options of what a map draws: the field, arrows, contours and their grid."""
    return [
        click.option(
            "--field",
            default="thickness",
            show_default=True,
            help="Colour field: thickness, concentration, diameter, mass, u, v, speed or "
            "any other particle variable of the file (floe_id, bond_count, bond_damage, "
            "bond_stress with bonds); "
            "with --contours: siconc, sithick, sivol, concentration, thickness, u, v, "
            "siu, siv (with a map), sidivvel, sishevel or speed (area_fraction and "
            "ice_volume_per_area: old names of siconc and sivol).",
        ),
        click.option(
            "--velocity/--no-velocity",
            default=False,
            show_default=True,
            help="Velocity arrows, with a key in m/s.",
        ),
        click.option(
            "--every",
            type=click.IntRange(min=1),
            default=4,
            show_default=True,
            metavar="K",
            help="An arrow for every K-th particle.",
        ),
        click.option(
            "--contours",
            is_flag=True,
            help="Filled contours of the field gridded from the particles instead of the "
            "particles. Kernel means (concentration, thickness, u, v, ...) are taken "
            "within --kernel-radius; siconc, sivol and sithick spread each particle's ice "
            "area and volume over the cells within --smoothing-radius (Wendland C2 kernel, "
            "normalised per particle: the ice is conserved and none goes on land), so that "
            "a uniform cover of particles gives a uniform field, not the particles' "
            "lattice. The figure states the cells and radii under it.",
        ),
        _contour_length(
            "--grid-spacing",
            "Cell size of the --contours grid [default: half the largest diameter].",
        ),
        _contour_length(
            "--kernel-radius",
            "Radius of the --contours kernel means [default: the largest diameter or "
            "1.5 cells, the larger].",
        ),
        _contour_length(
            "--smoothing-radius",
            "Radius over which --contours spreads each particle's ice for siconc, "
            "sivol and sithick [default: 2.5 largest diameters or 1.5 cells, the larger].",
        ),
    ]


def _view_option_list(dpi: int) -> list:
    """Options of a map's view: extent, colour limits and map, resolution."""
    return [
        click.option(
            "--extent",
            callback=_extent_callback,
            metavar="X0,X1,Y0,Y1",
            help="Region to show, in km [default: the walls and the ice].",
        ),
        click.option(
            "--vmin",
            type=float,
            callback=_finite_callback,
            help="Lower colour limit, in the colour bar's units (% for concentration, km "
            "for diameter) [default: the data's].",
        ),
        click.option(
            "--vmax",
            type=float,
            callback=_finite_callback,
            help="Upper colour limit, in the colour bar's units [default: the data's].",
        ),
        click.option(
            "--cmap",
            callback=_cmap_callback,
            help="matplotlib colour map [default: the field's].",
        ),
        click.option(
            "--dpi",
            type=click.IntRange(min=10, max=1200),
            default=dpi,
            show_default=True,
            help="Resolution in dots per inch.",
        ),
    ]


def _map_options(dpi: int):
    """Decorator adding the options of a map (what it draws, its view) to a command."""

    def decorate(f):
        for option in reversed([*_field_option_list(), *_view_option_list(dpi)]):
            f = option(f)
        return f

    return decorate


_CONTOUR_OPTIONS = ("grid_spacing", "kernel_radius", "smoothing_radius")
"""The options that only --contours reads."""

_INPUT = click.argument(
    "output",
    metavar="OUT.nc",
    type=click.Path(exists=True, dir_okay=False, readable=True, path_type=Path),
)


# ---------------------------------------------------------------------------------------------
# floedem plot


def _check_grid_field(ds, output: Path, field: str) -> None:
    """Exit with a message unless ``field`` is a gridded field of ``output`` (or speed)."""
    if field not in ds and field != "speed":
        fields = sorted(n for n in ds.data_vars if ds[n].dims == ("time", "y", "x"))
        _fail(f"--field {field}: not in {output}; it has {', '.join(fields)}")


def _grid_plot(ds, output: Path, time, out, field: str, cmap, vmin, vmax):
    """The figure of a gridded output file: filled contours of ``field`` at the nearest time."""
    from floedem import plotting

    _check_grid_field(ds, output, field)
    drawn = _nearest_output_time(output_times(ds), time)
    out = out or output.with_name(f"{output.stem}_{field}_{format_time(drawn)}.png")
    return out, plotting.grid_figure(ds, drawn, field, cmap=cmap, vmin=vmin, vmax=vmax)


def _nearest_output_time(times: np.ndarray, time: float | None) -> float:
    """The output time drawn for ``--time`` (the last without it): the nearest, with a note
    when it is not the one asked for."""
    wanted = times[-1] if time is None else time
    drawn = float(times[int(np.argmin(np.abs(times - wanted)))])
    if time is not None and not math.isclose(drawn, time, rel_tol=1e-9, abs_tol=1e-6):
        first, last = format_time(times[0]), format_time(times[-1])
        _note(
            f"note: no output at {format_time(time)} (outputs {first} to {last}); "
            f"drawing the nearest, t = {format_time(drawn)} ({drawn / DAY:.4g} d)"
        )
    return drawn


@click.command("plot")
@_INPUT
@click.option(
    "--time",
    "time",
    callback=_time_callback,
    metavar="TIME",
    help="Output time to draw: 4.5d, 12h, 30min, 90s or seconds; the nearest snapshot is "
    "drawn [default: the last].",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Figure file (.png, .pdf, .svg, ...) [default: OUT_FIELD_TIME.png next to OUT.nc; "
    "OUT_series.png with --series].",
)
@_map_options(dpi=150)
@click.option(
    "--series",
    is_flag=True,
    help="Total mass change, kinetic energy and largest thickness against time, instead of a map.",
)
@click.option(
    "--fsd",
    is_flag=True,
    help="The floe size distribution at --time with its power-law fit, instead of a map "
    "(runs with bonds that wrote floe_id).",
)
@click.pass_context
def plot(
    ctx: click.Context,
    output: Path,
    time: float | None,
    out: Path | None,
    field: str,
    velocity: bool,
    every: int,
    contours: bool,
    grid_spacing: float | None,
    kernel_radius: float | None,
    smoothing_radius: float | None,
    extent: tuple[float, float, float, float] | None,
    vmin: float | None,
    vmax: float | None,
    cmap: str | None,
    dpi: int,
    series: bool,
    fsd: bool,
) -> None:
    """Draw a map of the ice at one output time (or, with --series, time series) of OUT.nc.

    The particles are drawn as disks of their true size, coloured by FIELD, with the walls;
    --contours draws the gridded field instead. Prints the path of the figure written.

    \b
    Examples:
      floedem plot channel.nc --time 4.5d --field thickness --out fig.png
      floedem plot channel.nc --field concentration --contours --velocity
      floedem plot channel.nc --series
      floedem plot landfast.nc --time 1.05d --fsd
    """
    from floedem import plotting

    if not contours and not series:
        _ignored_without(ctx, _CONTOUR_OPTIONS, "without --contours")
    if series:
        _ignored_without(
            ctx,
            ("time", "field", "velocity", "every", "contours", *_CONTOUR_OPTIONS, "extent",
             "vmin", "vmax", "cmap"),
            "with --series",
        )  # fmt: skip
    if out is not None:
        _check_figure_suffix(out)
    with _open_output(output, grid=True) as ds, _floedem_warnings():
        times = output_times(ds)
        try:
            if is_grid_file(ds):
                out, fig = _grid_plot(ds, output, time, out, field, cmap, vmin, vmax)
            elif series:
                out = out or output.with_name(f"{output.stem}_series.png")
                fig = plotting.time_series_figure(ds)
            elif fsd:
                wanted = times[-1] if time is None else time
                out = out or output.with_name(f"{output.stem}_fsd_{format_time(wanted)}.png")
                fig = plotting.fsd_figure(ds, wanted)
            else:
                _check_field(ds, field, contours)
                lo, hi = _colour_limits(ds, field, vmin, vmax)
                drawn = _nearest_output_time(times, time)
                out = out or output.with_name(f"{output.stem}_{field}_{format_time(drawn)}.png")
                fig = plotting.snapshot_figure(
                    ds, drawn, field, velocity=velocity, every=every, contours=contours,
                    grid_spacing=grid_spacing, extent=extent, cmap=cmap, vmin=lo, vmax=hi,
                    kernel_radius=kernel_radius, smoothing_radius=smoothing_radius,
                )  # fmt: skip
        except FloedemError as exc:
            _fail(str(exc))
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(out, dpi=dpi)
        except OSError as exc:
            _fail(f"{out}: cannot write the figure: {exc.strerror or exc}")
    click.echo(str(out))


# ---------------------------------------------------------------------------------------------
# floedem animate


@click.command("animate")
@_INPUT
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Film file: .mp4 (or .mov, .mkv, .m4v) with ffmpeg, else .gif [default: "
    "OUT_FIELD.mp4 next to OUT.nc]. Without ffmpeg a GIF of the same name is written instead.",
)
@click.option(
    "--fps",
    type=click.FloatRange(min=0, min_open=True, max=120),
    default=10.0,
    show_default=True,
    help="Frames per second.",
)
@click.option(
    "--stride",
    type=click.IntRange(min=1),
    default=1,
    show_default=True,
    metavar="N",
    help="Use every N-th output time.",
)
@click.option(
    "--max-frames",
    type=click.IntRange(min=1),
    default=None,
    metavar="N",
    help="At most N frames, evenly spaced over the run [default: no limit].",
)
@_map_options(dpi=100)
def animate(
    output: Path,
    out: Path | None,
    fps: float,
    stride: int,
    max_frames: int | None,
    field: str,
    velocity: bool,
    every: int,
    contours: bool,
    grid_spacing: float | None,
    kernel_radius: float | None,
    smoothing_radius: float | None,
    extent: tuple[float, float, float, float] | None,
    vmin: float | None,
    vmax: float | None,
    cmap: str | None,
    dpi: int,
) -> None:
    """Write a film of OUT.nc, one frame per output time, colour limits fixed over the run.

    Prints the path of the film written: an MP4 when ffmpeg is available, a GIF otherwise
    (and says so when it wrote a GIF instead of the film asked for).

    \b
    Examples:
      floedem animate channel.nc --field thickness --out anim.mp4
      floedem animate vortex.nc --field concentration --velocity --max-frames 100 --out v.gif
    """
    from floedem import plotting

    if not contours:
        _ignored_without(click.get_current_context(), _CONTOUR_OPTIONS, "without --contours")
    if out is not None and out.suffix.lower() not in (*VIDEO_SUFFIXES, ".gif"):
        raise click.BadParameter(
            f"{str(out)!r}: unknown film format {out.suffix or '(no suffix)'!r}; use .mp4 or "
            f".gif (or {', '.join(VIDEO_SUFFIXES[1:])})",
            param_hint="'--out'",
        )
    with _open_output(output, grid=True) as ds, _floedem_warnings() as caught:
        grid = is_grid_file(ds)
        if grid:
            _check_grid_field(ds, output, field)
            lo, hi = vmin, vmax
        else:
            _check_field(ds, field, contours)
            lo, hi = _colour_limits(ds, field, vmin, vmax)
        out = out or output.with_name(f"{output.stem}_{field}.mp4")
        count = len(range(0, ds.sizes["time"], stride))
        frames = count if max_frames is None else min(count, max_frames)
        try:
            if grid:
                written = plotting.animate_grid(
                    ds, out, field, fps, stride=stride, max_frames=max_frames, cmap=cmap,
                    vmin=lo, vmax=hi, dpi=dpi,
                )  # fmt: skip
            else:
                written = plotting.animate(
                    ds, out, field, fps, velocity=velocity, every=every, contours=contours,
                    grid_spacing=grid_spacing, stride=stride, max_frames=max_frames,
                    extent=extent, cmap=cmap, vmin=lo, vmax=hi, dpi=dpi,
                    kernel_radius=kernel_radius, smoothing_radius=smoothing_radius,
                )  # fmt: skip
        except FloedemError as exc:
            _fail(str(exc))
        except OSError as exc:
            _fail(f"{out}: cannot write the film: {exc.strerror or exc}")
        except subprocess.CalledProcessError as exc:
            _fail(f"{out}: ffmpeg failed: {exc}")
        written = Path(written)
        kind = "GIF" if written.suffix.lower() == ".gif" else f"{written.suffix[1:].upper()}"
        if written != out:
            _hush(caught, "animate: ffmpeg is not available")
            _note(
                f"ffmpeg is not available, so {out.name} could not be written: wrote a GIF instead"
            )
        _note(f"{kind}: {frames} frame{'s' if frames != 1 else ''} at {fps:g} fps")
    click.echo(str(written))


# ---------------------------------------------------------------------------------------------
# floedem info


def _variable_rows(ds: xr.Dataset) -> list[tuple[str, str, str, str]]:
    rows = []
    for name in [*ds.coords, *ds.data_vars]:
        var = ds[name]
        dims = "(" + ", ".join(str(d) for d in var.dims) + ")"
        rows.append(
            (
                str(name),
                dims,
                str(var.attrs.get("units", var.encoding.get("units", "-"))),
                str(var.attrs.get("long_name", "")),
            )
        )
    return rows


@click.command("info")
@_INPUT
def info(output: Path) -> None:
    """Summarise OUT.nc: the run, its particles, times, steps, mass budget and variables."""
    with _open_output(output, grid=True) as ds, _floedem_warnings():
        rows = grid_summary(ds, output) if is_grid_file(ds) else summary(ds, output)
        variables = _variable_rows(ds)
    width = max(len(label) for label, _ in rows)
    for label, text in rows:
        click.echo(f"{label + ':':<{width + 2}}{text}")
    click.echo("variables:")
    widths = [max(len(row[i]) for row in variables) for i in range(3)]
    for name, dims, units, long_name in variables:
        line = f"  {name:<{widths[0]}}  {dims:<{widths[1]}}  {units:<{widths[2]}}  {long_name}"
        click.echo(line.rstrip())


__all__ = ["animate", "format_time", "info", "plot", "summary"]

"""``floedem ensemble | ensemble-collect | ensemble-plot | calibrate``: many runs on Dask.

The commands load :mod:`floedem.ensemble` (and Dask) when they run, not when the command line
starts. Mistakes end with one message per problem and exit status 2, as the other commands do.
"""

from __future__ import annotations

import contextlib
import json
import signal
import sys
import warnings
from collections.abc import Iterator
from pathlib import Path

import click
from rich.markup import escape

from floedem.config import ConfigError
from floedem.errors import FloedemError
from floedem.signals import STOP_SIGNALS

EXIT_INPUT = 2
EXIT_MEMBERS_FAILED = 3
"""Some members failed (the others finished and were collected)."""
DRY_RUN_LISTED = 50
"""Most members ``floedem ensemble --dry-run`` lists."""


class _Stopped(KeyboardInterrupt):
    """A stop signal (Ctrl-C, SIGTERM, SIGHUP) while the members run."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


@contextlib.contextmanager
def _stop_signals() -> Iterator[None]:
    """Stop signals raise :class:`_Stopped` (the cluster is then closed on the way out)."""

    def stop(signum: int, frame: object) -> None:
        raise _Stopped(signum)

    previous = {s: signal.signal(s, stop) for s in STOP_SIGNALS}
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _exit_status(exc: KeyboardInterrupt) -> int:
    """128 + the signal, as shells give (130 for Ctrl-C)."""
    return 128 + getattr(exc, "signum", signal.SIGINT)


def _console():
    from floedem.cli.commands import console

    return console


def _fail(problems: str | list[str]) -> None:
    console = _console()
    for line in [problems] if isinstance(problems, str) else problems:
        console.print(f"[red]error:[/red] {escape(line)}", highlight=False)
    sys.exit(EXIT_INPUT)


@contextlib.contextmanager
def _collection_warnings() -> Iterator[list[str]]:
    """Collect the collection's warnings (a member's missing grid, ...), to say them as
    ``warning:`` lines after the progress display."""
    from floedem.ensemble.collection import CollectionWarning

    said: list[str] = []
    caught: list[warnings.WarningMessage] = []
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", CollectionWarning)
            yield said
    finally:
        said += [str(w.message) for w in caught if issubclass(w.category, CollectionWarning)]
        for w in caught:  # the others as Python would have shown them (once recording ended)
            if not issubclass(w.category, CollectionWarning):
                warnings.showwarning(w.message, w.category, w.filename, w.lineno)


def _warn(lines: list[str]) -> None:
    console = _console()
    for line in lines:
        console.print(f"[yellow]warning:[/yellow] {escape(line)}", highlight=False)


def _command_line() -> str:
    return " ".join(["floedem", *sys.argv[1:]])


_cluster_options = [
    click.option(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="Run on this Dask scheduler (e.g. tcp://10.0.0.5:8786); its workers must see the "
        "output folder. Default: a local cluster on this machine.",
    ),
    click.option(
        "--workers",
        type=int,
        default=None,
        help="Worker processes of the local cluster [default: one per core].",
    ),
    click.option(
        "--threads-per-member",
        "threads",
        type=int,
        default=None,
        help="Numba threads of each member [default: the cores shared out between the local "
        "cluster's workers; 1 on a scheduler].",
    ),
]


def _with_cluster_options(f):
    for option in reversed(_cluster_options):
        f = option(f)
    return f


def _set_option(f):
    return click.option(
        "--set",
        "settings",
        multiple=True,
        metavar="SECTION.KEY=VALUE",
        help="Override a key of the base configuration (repeatable), as in floedem run.",
    )(f)


def _base_settings(settings: tuple[str, ...], days: float | None) -> list[str]:
    extra = list(settings)
    if days is not None:
        extra.append(f"time.days={days!r}")
    return extra


@click.command("ensemble")
@click.argument("target")
@click.option(
    "--vary",
    multiple=True,
    metavar="KEY=VALUES",
    help="A key and its values: a list (drag.air_drag_coefficient=0.001,0.0015), or a range "
    "start:stop:count, both ends included (0.001:0.003:5); repeatable, the members are the "
    "product of all. With --sample lhs:N a range is start:stop.",
)
@click.option(
    "--members",
    type=int,
    default=1,
    show_default=True,
    help="Members per point, differing in domain.seed (the initial ice's jitter).",
)
@click.option(
    "--seed",
    type=int,
    default=0,
    show_default=True,
    help="Seed of the drawn seeds and of --sample.",
)
@click.option(
    "--sample",
    default=None,
    metavar="lhs:N",
    help="N points of a Latin hypercube over the ranges, instead of their product.",
)
@_set_option
@click.option(
    "--days", type=float, default=None, help="Simulated days of every member (time.days)."
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="The ensemble's folder: its manifest, member-XXX/ folders and ensemble.nc.",
)
@_with_cluster_options
@click.option(
    "--clear-overlaps",
    is_flag=True,
    help="Push each member's ice that starts overlapping walls or other particles clear, as "
    "floedem run --clear-overlaps does, instead of refusing the member (e.g. with a "
    "domain.jitter above D/40). Part of the ensemble's definition: a rerun must give it too.",
)
@click.option(
    "--dry-run",
    is_flag=True,
    help="Validate every member (configuration and start), the folder and the cluster options, "
    "list the members, and stop: nothing is run or written, no scheduler contacted.",
)
@click.option("--quiet", is_flag=True, help="No progress bars (each member's end is still said).")
def ensemble(
    target: str,
    vary: tuple[str, ...],
    members: int,
    seed: int,
    sample: str | None,
    settings: tuple[str, ...],
    days: float | None,
    out: Path,
    scheduler: str | None,
    workers: int | None,
    threads: int | None,
    clear_overlaps: bool,
    dry_run: bool,
    quiet: bool,
) -> None:
    """Run an ensemble of TARGET (a scenario or a TOML file) on Dask.

    Every member is validated first (its configuration, and its start: the initial-overlap
    check of floedem run); each is an ordinary run in OUT/member-XXX/ (NetCDF,
    checkpoints, config.toml). Rerun the same command to resume: finished members are kept,
    interrupted ones go on from their checkpoints. At the end the members are collected into
    OUT/ensemble.nc (floedem ensemble-collect).

    \b
    Examples:
      floedem ensemble channel --days 2 --vary drag.air_drag_coefficient=0.001:0.015:5 --out sweep
      floedem ensemble jam --vary contact.restitution=0.2,0.5,0.8 --members 4 \
        --set domain.jitter=20 --out e
    """
    from floedem.ensemble.display import MemberProgress
    from floedem.ensemble.driver import execute

    console = _console()
    how = (vary, members, seed, sample, _base_settings(settings, days))
    definition = _defined(target, out, how, scheduler, clear_overlaps)
    console.print(
        f"{len(definition.members)} members of {definition.members[0].config.run.scenario}"
        + (f", varying {', '.join(definition.parameters)}" if definition.parameters else "")
        + f"; folder {out}",
        highlight=False,
    )
    if dry_run:
        _dry_run(definition, scheduler, workers, threads)
        return
    try:
        with _collection_warnings() as said:
            with _stop_signals(), MemberProgress(definition, console, live=not quiet) as display:
                outcome = execute(
                    definition, None, scheduler, workers, threads, display.start, display.update
                )
    except KeyboardInterrupt as exc:
        console.print(
            f"[yellow]interrupted[/yellow]; finished members are kept in {out}; rerun the same "
            "command to resume the others from their checkpoints",
            highlight=False,
        )
        sys.exit(_exit_status(exc))
    except ConfigError as exc:
        _fail(exc.problems)
    except FloedemError as exc:
        _warn(said)
        _fail(str(exc))
    _warn(said)
    _report(outcome, out)


def _defined(target: str, out: Path, how: tuple, scheduler: str | None, clear_overlaps: bool):
    """The ensemble the command line describes (``how``: vary, members, seed, sample and the
    base settings, in :func:`floedem.ensemble.define`'s order), every member validated; the
    scheduler's address checked first, so that a typo is said before the members are built.
    Exits with the problems."""
    from floedem.ensemble import define
    from floedem.ensemble.cluster import check_address

    try:
        if scheduler is not None:
            check_address(scheduler)
        return define(target, out, *how, _command_line(), clear_overlaps)
    except ConfigError as exc:
        _fail(exc.problems)
    except FloedemError as exc:
        _fail(str(exc))


def _dry_run(definition, scheduler: str | None, workers: int | None, threads: int | None) -> None:
    """``floedem ensemble --dry-run``: the checks that need no cluster, and the members."""
    from floedem.ensemble.cluster import check_address
    from floedem.ensemble.definition import check_folder

    console = _console()
    problems = [
        f"{option} {value}: must be >= 1"
        for option, value in (("--workers", workers), ("--threads-per-member", threads))
        if value is not None and value < 1
    ]
    try:
        if scheduler is not None:
            check_address(scheduler)
        existing = check_folder(definition)
    except ConfigError as exc:
        problems += exc.problems
    except FloedemError as exc:
        problems.append(str(exc))
    if problems:
        _fail(problems)
    for m in definition.members[:DRY_RUN_LISTED]:
        values = ", ".join(f"{k}={v!r}" for k, v in m.values.items())
        console.print(f"  {m.name}" + (f": {values}" if values else ""), highlight=False)
    if len(definition.members) > DRY_RUN_LISTED:
        console.print(f"  ... and {len(definition.members) - DRY_RUN_LISTED} more", highlight=False)
    where = "a rerun of the ensemble there" if existing is not None else "a new ensemble"
    console.print(
        f"dry run: {len(definition.members)} members valid, {where}; nothing was run or written",
        highlight=False,
    )


def _report(outcome, out: Path) -> None:
    console = _console()
    finished = [n for n, r in outcome.results.items() if r.get("status") == "finished"]
    for name, error in outcome.failed.items():
        console.print(f"[red]{name} failed:[/red] {escape(error)}", highlight=False)
    console.print(
        f"{len(finished)} members run, {len(outcome.skipped)} finished before, "
        f"{len(outcome.failed)} failed"
        + (f"; collected: {outcome.collected}" if outcome.collected else "; nothing collected"),
        highlight=False,
    )
    if outcome.failed:
        console.print(
            f"rerun the same command to try the failed members again (their files are in {out})",
            highlight=False,
        )
        sys.exit(EXIT_MEMBERS_FAILED)


@click.command("ensemble-collect")
@click.argument("folder", type=click.Path(file_okay=False, path_type=Path))
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="The dataset to write [default: FOLDER/ensemble.nc].",
)
@click.option("--overwrite", is_flag=True, help="Replace --out if it exists.")
def ensemble_collect(folder: Path, out: Path | None, overwrite: bool) -> None:
    """Collect the finished members of the ensemble in FOLDER into one NetCDF dataset: a
    member dimension with each varied key as a coordinate, summaries (mean, spread,
    quantiles) of the gridded fields and of the diagnostics. Prints its path."""
    from floedem.ensemble import collect

    try:
        with _collection_warnings() as said:
            path = collect(folder, out, overwrite)
    except ConfigError as exc:
        _fail(exc.problems)
    except FloedemError as exc:
        _warn(said)
        _fail(str(exc))
    _warn(said)
    click.echo(str(path))


@click.command("ensemble-plot")
@click.argument("source", type=click.Path(exists=True, path_type=Path))
@click.option(
    "--kind",
    type=click.Choice(["spread", "response"]),
    default="spread",
    show_default=True,
    help="spread: a time series of every member with the mean and 5-95% band; response: a "
    "per-member value against a varied key.",
)
@click.option(
    "--diagnostic",
    default=None,
    help="What to draw [default: max_thickness, or final_max_thickness with response]; "
    "--list names them.",
)
@click.option(
    "--parameter",
    default=None,
    metavar="KEY",
    help="The varied key of the response figure [default: the first].",
)
@click.option(
    "--mark",
    "marks",
    type=float,
    multiple=True,
    help="Draw a vertical line at this value of the key (repeatable), e.g. a published value.",
)
@click.option(
    "--list", "list_names", is_flag=True, help="List the diagnostics and varied keys, draw nothing."
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Figure file [default: beside the dataset].",
)
@click.option("--dpi", type=click.IntRange(min=10, max=1200), default=150, show_default=True)
def ensemble_plot(
    source: Path,
    kind: str,
    diagnostic: str | None,
    parameter: str | None,
    marks: tuple[float, ...],
    list_names: bool,
    out: Path | None,
    dpi: int,
) -> None:
    """Draw an ensemble (its folder or its ensemble.nc): the members' spread over time, or a
    diagnostic against a varied key. Prints the path of the figure."""
    import xarray as xr

    from floedem.ensemble import figures
    from floedem.ensemble.collection import COLLECTED

    path = source / COLLECTED if source.is_dir() else source
    if not path.exists():
        _fail(f"{path}: no such file; run floedem ensemble-collect {source} first")
    try:
        ds = xr.open_dataset(path)
    except (OSError, ValueError) as exc:
        _fail(f"{path}: cannot be read as NetCDF ({exc})")
    with ds:
        if "member" not in ds.dims:
            _fail(
                f"{path}: not an ensemble dataset (no member dimension); give the folder or "
                "ensemble.nc"
            )
        if list_names:
            click.echo("time series: " + ", ".join(figures.time_series_names(ds)))
            click.echo("per member: " + ", ".join(figures.scalar_names(ds)))
            click.echo("varied keys: " + ", ".join(figures.parameter_names(ds)))
            return
        try:
            if kind == "spread":
                diagnostic = diagnostic or "max_thickness"
                fig = figures.spread_figure(ds, diagnostic)
            else:
                diagnostic = diagnostic or "final_max_thickness"
                fig = figures.response_figure(ds, diagnostic, parameter, marks)
        except FloedemError as exc:
            _fail(str(exc))
    out = out or path.with_name(f"{path.stem}_{kind}_{diagnostic}.png")
    try:
        fig.savefig(out, dpi=dpi)
    except (OSError, ValueError) as exc:
        _fail(f"{out}: cannot write the figure: {exc}")
    click.echo(str(out))


@click.command("calibrate")
@click.argument("target")
@click.argument("more_keys", nargs=-1, metavar="")
@click.option(
    "--observations",
    type=click.Path(dir_okay=False, path_type=Path),
    required=True,
    help="Buoy tracks: CSV or NetCDF with id, time (s since the start, or dates) and x, y (m) "
    "or lon, lat.",
)
@click.option(
    "--fit",
    "keys",
    multiple=True,
    metavar="KEY [KEY ...]",
    help="The configuration keys to fit, e.g. --fit drag.air_drag_coefficient "
    "drag.water_drag_coefficient.",
)
@_set_option
@click.option(
    "--days", type=float, default=None, help="Simulated days of every evaluation (time.days)."
)
@click.option(
    "--out",
    type=click.Path(file_okay=False, path_type=Path),
    required=True,
    help="The calibration's folder: evaluations/ (one run each) and calibration.json.",
)
@click.option(
    "--max-evaluations",
    type=click.IntRange(min=1),
    default=None,
    help="Most misfit evaluations (runs) [default: 60].",
)
@_with_cluster_options
@click.option(
    "--dry-run",
    is_flag=True,
    help="Check the configuration, the keys and the observations, and stop: nothing is run or "
    "written, no scheduler contacted.",
)
def calibrate(
    target: str,
    more_keys: tuple[str, ...],
    observations: Path,
    keys: tuple[str, ...],
    settings: tuple[str, ...],
    days: float | None,
    out: Path,
    max_evaluations: int | None,
    scheduler: str | None,
    workers: int | None,
    threads: int | None,
    dry_run: bool,
) -> None:
    """Fit configuration keys of TARGET to observed drift (buoy tracks).

    Each buoy is followed by the particle nearest its first position; the keys are fitted by
    least squares on the particles' position errors, each evaluation a run on Dask (the
    Jacobian's at once). Start values are the configuration's (change them with --set).
    Prints the misfit per iteration, the best values and their standard errors; writes
    OUT/calibration.json.
    """
    from floedem.ensemble.calibration import MAX_EVALUATIONS
    from floedem.ensemble.calibration import calibrate as fit
    from floedem.ensemble.cluster import check_address

    console = _console()
    if more_keys and not keys:
        _fail(f"unexpected arguments {' '.join(more_keys)}; name the keys to fit after --fit")
    wanted = [k.strip() for text in (*keys, *more_keys) for k in text.split(",") if k.strip()]

    def said(record: dict) -> None:
        values = ", ".join(f"{k} = {v:.6g}" for k, v in record["values"].items())
        console.print(
            f"iteration {record['iteration']}: RMS misfit {record['rms_misfit_m']:.4g} m "
            f"at {values}",
            highlight=False,
        )

    if dry_run:
        _calibration_dry_run(
            target, observations, wanted, _base_settings(settings, days), scheduler
        )
        return
    try:
        if scheduler is not None:
            check_address(scheduler)  # before the inputs are read: a typo is said at once
        with _stop_signals():
            result = fit(
                target, observations, wanted, out, _base_settings(settings, days),
                scheduler=scheduler, workers=workers, threads=threads,
                max_evaluations=max_evaluations or MAX_EVALUATIONS, on_iteration=said,
                command=_command_line(),
            )  # fmt: skip
    except KeyboardInterrupt as exc:
        console.print(
            "[yellow]interrupted[/yellow]; rerun the same command to go on (finished "
            "evaluations are reused)"
        )
        sys.exit(_exit_status(exc))
    except ConfigError as exc:
        _fail(exc.problems)
    except FloedemError as exc:
        _fail(str(exc))
    console.print(
        f"{result.message} after {len(result.evaluations)} evaluations; "
        f"{result.observations} observations",
        highlight=False,
    )
    for key in result.keys:
        console.print(
            f"{key} = {result.best[key]:.6g} +- {result.standard_error[key]:.2g} "
            f"(start {result.start[key]:.6g})",
            highlight=False,
        )
    console.print(
        f"RMS misfit {result.rms_misfit:.4g} m; correlation {json.dumps(result.correlation)}",
        highlight=False,
    )
    click.echo(str(out / "calibration.json"))


def _calibration_dry_run(
    target: str, observations: Path, keys: list[str], settings: list[str], scheduler: str | None
) -> None:
    """``floedem calibrate --dry-run``: the inputs checked, what would be fitted said."""
    from floedem.ensemble.calibration import check_calibration
    from floedem.ensemble.cluster import check_address

    try:
        if scheduler is not None:
            check_address(scheduler)
        plan = check_calibration(target, observations, keys, settings)
    except ConfigError as exc:
        _fail(exc.problems)
    except FloedemError as exc:
        _fail(str(exc))
    obs = plan.observations
    starts = ", ".join(f"{k} = {v:.6g}" for k, v in zip(plan.keys, plan.start, strict=True))
    _console().print(
        f"dry run: {obs.time.size} observations of {len(obs.buoys())} buoys; would fit {starts}; "
        "nothing was run or written",
        highlight=False,
    )


COMMANDS = (ensemble, ensemble_collect, ensemble_plot, calibrate)

"""Command line: ``floedem run | list | show-config | resume | plot | animate | info``, and the
ensemble commands (``ensemble | ensemble-collect | ensemble-plot | calibrate``,
:mod:`floedem.cli.ensemble`).

Mistakes in the input end with one clear message per problem and a non-zero exit status, not a
traceback.
"""

from __future__ import annotations

import _thread
import contextlib
import signal
import sys
import threading
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import click
from rich.markup import escape

import floedem
from floedem.cli.ensemble import COMMANDS as ENSEMBLE_COMMANDS
from floedem.cli.figures import animate as animate_command
from floedem.cli.figures import info as info_command
from floedem.cli.figures import plot as plot_command
from floedem.config import (
    MAX_OUTPUT_BYTES,
    MAX_STEPS,
    Config,
    ConfigError,
    load_config,
    toml_string,
)
from floedem.errors import FloedemError, FloedemWarning, SimulationError
from floedem.progress import ProgressBar, terminal_console
from floedem.scenarios import SCENARIOS
from floedem.signals import STOP_SIGNALS
from floedem.simulation import RunState
from floedem.units import DAY

COMPILE_NOTE_SECONDS = 5.0
"""Kernel loading longer than this (a compilation) is named in the closing line."""

console = terminal_console()

EXIT_INPUT = 2
EXIT_RUN_FAILED = 3
"""The run started but its state went wrong (floedem.safety); the output keeps what was done."""
EXIT_WALL_TIME = 4
"""The run stopped at its wall-time limit (time.wall_hours) and can be resumed."""
EXIT_INTERRUPTED = 130
"""Ctrl-C; SIGTERM and SIGHUP give 128 + their number (143, 129), as shells do."""


def _fail(problems: str | list[str]) -> None:
    for line in [problems] if isinstance(problems, str) else problems:
        console.print(f"[red]error:[/red] {escape(line)}", highlight=False)
    sys.exit(EXIT_INPUT)


class _StartupStop(KeyboardInterrupt):
    """A stop signal that came before the run started."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


_startup_signals: list[int] = []
"""Stop signals that came during start-up. The handler's exception can be lost when the signal
lands in a finaliser (numba's compiler frees LLVM objects in ``__del__``, where Python only
prints an exception), so the start-up also checks this before the run begins."""


def _stop_during_startup(signum: int, frame: object) -> None:
    _startup_signals.append(signum)
    raise _StartupStop(signum)


_RETRIES = 3
"""How often a start-up stop swallowed by a finaliser or a C callback is raised again."""
_RAISE_AGAIN_AFTER = 0.01
"""Seconds after which a swallowed start-up stop is raised again."""


def _swallowed_stop_hook(default: Callable) -> Callable:
    """An ``sys.unraisablehook`` for the start-up: a stop raised where Python can only print it
    (llvmlite's cache callbacks and numba's ``__del__`` during the first compile) prints nothing
    and is raised again at the next line of Python, so Ctrl-C still stops the start-up at once
    and without a traceback. Other unraisable exceptions go to ``default``."""

    def hook(unraisable) -> None:
        if not isinstance(unraisable.exc_value, _StartupStop):
            default(unraisable)
        elif len(_startup_signals) <= _RETRIES:  # from another thread, so it lands after this
            again = threading.Timer(
                _RAISE_AGAIN_AFTER, _raise_again, (unraisable.exc_value.signum, _starting[0])
            )
            again.daemon = True
            again.start()

    return hook


_starting = [threading.Event()]
"""Set while a command starts up, one event per start-up: a swallowed stop is raised again
only during the start-up it came in."""


def _stop_if_signalled() -> None:
    """The start-up ends here: raise the stop whose exception a finaliser swallowed."""
    _starting[0].clear()
    if _startup_signals:
        raise _StartupStop(_startup_signals[-1])


def _raise_again(signum: int, starting: threading.Event) -> None:
    if starting.is_set():
        _thread.interrupt_main(signum)


@contextlib.contextmanager
def _errors_reported() -> Iterator[None]:
    """Errors the user can fix become red lines naming the problem and exit status EXIT_INPUT;
    a stop signal (Ctrl-C, SIGTERM, SIGHUP) before the run starts ends it without a traceback
    (the run's own stops are handled by the simulation: checkpoint, then exit)."""
    _startup_signals.clear()
    _starting[0] = threading.Event()
    _starting[0].set()
    previous = {s: signal.signal(s, _stop_during_startup) for s in STOP_SIGNALS}
    previous_hook = sys.unraisablehook
    sys.unraisablehook = _swallowed_stop_hook(previous_hook)
    try:
        yield
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        console.print(
            f"[yellow]stopped[/yellow] by {signal.Signals(signum).name} before the run started; "
            "no output was written",
            highlight=False,
        )
        sys.exit(128 + signum)
    except ConfigError as exc:
        _fail(exc.problems)
    except FloedemError as exc:
        _fail(str(exc))
    except OSError as exc:
        from floedem.runner import file_size_limit_note

        what = exc.filename or "a file could not be written or read"
        _fail(f"{what}: {exc.strerror or exc}{file_size_limit_note(exc)}")
    finally:
        _starting[0].clear()
        sys.unraisablehook = previous_hook
        for s, handler in previous.items():
            signal.signal(s, handler)


def _overrides(
    settings: tuple[str, ...],
    days: float | None,
    out: Path | None,
    dt: str | None,
    output_interval: float | None,
) -> list[str]:
    """Command-line options as ``section.key=value`` overrides (after any --set)."""
    extra = list(settings)
    if days is not None:
        extra.append(f"time.days={days!r}")
    if out is not None:
        extra.append(f"output.path={toml_string(out)}")
    if dt is not None:
        extra.append(f"time.time_step={dt if _is_number(dt) else toml_string(dt)}")
    if output_interval is not None:
        extra.append(f"output.interval_hours={output_interval!r}")
    return extra


def _is_number(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def _load(target: str, preset: str | None, overrides: list[str]) -> Config:
    if target in SCENARIOS:
        source: dict | str = {"run": {"scenario": target, **({"preset": preset} if preset else {})}}
    else:
        path = Path(target)
        if path.suffix != ".toml" and not path.exists():
            _fail(f"{target!r} is neither a scenario ({', '.join(SCENARIOS)}) nor a TOML file")
        source = target
        if preset is not None:
            overrides = [f'run.preset="{preset}"', *overrides]
    return load_config(source, overrides)


def _execute(
    config: Config,
    quiet: bool,
    checkpoint: dict | None = None,
    clear_overlaps: bool = False,
    force: bool = False,
) -> None:
    """Run a configuration (or resume it) with a progress bar and a closing summary; a run
    that looks like a runaway (steps, output size) is refused unless ``force``."""
    with _compile_shown(config, quiet):
        _run_configuration(config, quiet, checkpoint, clear_overlaps, force)


@contextlib.contextmanager
def _compile_shown(config: Config, quiet: bool) -> Iterator[None]:
    """Where the kernels are not in the cache yet, say so, and print the compile's progress
    (kernels done of those a run compiles) while the run starts."""
    from floedem.progress import CompileLines
    from floedem.warmup import CompileProgress, kernels_cached, run_kernels

    if kernels_cached() is not False:
        yield
        return
    console.print(
        "compiling kernels (the first run after an install or update: minutes, more on a "
        "loaded machine; later runs start at once; `floedem warmup` does this ahead)",
        highlight=False,
    )
    if quiet:
        yield
        return
    with CompileProgress(run_kernels(config.thermodynamics.enabled), CompileLines(console)):
        yield


def _run_configuration(
    config: Config, quiet: bool, checkpoint: dict | None, clear_overlaps: bool, force: bool
) -> None:
    from floedem.runner import build_simulation, release_files, run_size, write_failure_report

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FloedemWarning)
        sim, case = build_simulation(
            config, {"command": " ".join(["floedem", *sys.argv[1:]])}, checkpoint, clear_overlaps
        )
    try:  # a stop before the run starts releases the files
        for w in caught:
            console.print(f"[yellow]warning:[/yellow] {escape(str(w.message))}", highlight=False)
        size = run_size(sim, config)
        if size.problems() and not force:
            release_files(sim)
            _fail([*size.problems(), "nothing was run; give --force to run it anyway"])
        if "initial_overlaps_cleared" in case.metadata:
            console.print(
                f"initial overlaps cleared: {case.metadata['initial_overlaps_cleared']}",
                highlight=False,
            )
        _stop_if_signalled()
    except KeyboardInterrupt:
        release_files(sim)
        raise
    out = config.output.path
    interactive = console.is_terminal and not quiet
    try:
        with ProgressBar(case.stop_time, sim.clock.time, interactive, console) as bar:
            stats = sim.run(progress=bar)
    except KeyboardInterrupt:
        signum = sim.stop_signal or signal.SIGINT
        where = f"by {signal.Signals(signum).name} at t = {sim.clock.time / DAY:.4f} d"
        ck = config.output.checkpoint_file if config.output.checkpoint_interval_hours else None
        console.print(
            f"[yellow]interrupted[/yellow] {where}; finished snapshots are in {out}"
            + (f"; resume with: floedem resume {ck}" if ck is not None and ck.exists() else "")
        )
        sys.exit(128 + signum)  # 130 for Ctrl-C, 143 for SIGTERM, 129 for SIGHUP
    except SimulationError as exc:
        console.print(f"[red]error:[/red] {escape(str(exc))}", highlight=False)
        console.print(
            f"the run stopped; the snapshots written before it are in {out} (its run_status "
            "attribute says why)",
            highlight=False,
        )
        sys.exit(EXIT_RUN_FAILED)
    except (OSError, RuntimeError) as exc:  # writing failed: a full disk, a file-size limit
        first, *rest = write_failure_report(sim, config, exc)
        console.print(f"[red]error:[/red] {escape(first)}", highlight=False)
        for line in rest:
            console.print(escape(line), highlight=False)
        sys.exit(EXIT_RUN_FAILED)
    ns = stats.ns_per_particle_step
    cut = stats.extra.get("stiffened_batches", 0)
    console.print(
        f"{config.run.scenario}: {stats.steps:,} steps to t = {sim.clock.time / DAY:.3f} d in "
        f"{stats.wall_seconds:.1f} s ({ns:.1f} ns per particle-step, dt "
        f"{stats.dt_min:.4g}-{stats.dt_max:.4g} s"
        + (f"; {cut:,} batches cut short as a contact stiffened" if cut else "")
        + (
            f"; kernels compiled in {stats.compile_seconds:.0f} s before"
            if stats.compile_seconds > COMPILE_NOTE_SECONDS
            else ""
        )
        + f"); output: {out}",
        highlight=False,
    )
    if sim.state is RunState.WALL_TIME:
        ck = config.output.checkpoint_file
        console.print(
            f"[yellow]stopped at the wall-time limit[/yellow] ({config.time.wall_hours:g} h) at "
            f"t = {sim.clock.time / DAY:.4f} d"
            + (f"; resume with: floedem resume {ck}" if ck.exists() else "; no checkpoint"),
            highlight=False,
        )
        sys.exit(EXIT_WALL_TIME)


@click.group()
@click.version_option(floedem.__version__, prog_name="floedem")
def main() -> None:
    """floedem: discrete-element simulation of sea-ice dynamics (Li et al., 2014)."""


@main.command("list")
def list_scenarios() -> None:
    """List the ready-made scenarios."""
    width = max(map(len, SCENARIOS))
    for name, spec in SCENARIOS.items():
        presets = f" (presets: {', '.join(spec.presets)})" if spec.presets else ""
        click.echo(f"{name:{width}s}  {spec.description}{presets}")


_preset_option = click.option(
    "--preset", default=None, help="The scenario's preset (floedem list names them)."
)
_overwrite_option = click.option(
    "--overwrite",
    is_flag=True,
    help="Replace outputs that exist already (output.overwrite); without it the run refuses.",
)
_force_option = click.option(
    "--force",
    is_flag=True,
    help=f"Run even if the run would take more than {MAX_STEPS:.0e} steps or write more than "
    f"{MAX_OUTPUT_BYTES / 1e9:g} GB.",
)
_set_option = click.option(
    "--set",
    "settings",
    multiple=True,
    metavar="SECTION.KEY=VALUE",
    help="Override any configuration key (repeatable), e.g. --set drag.air_drag_coefficient=0.0015",
)


@main.command()
@click.argument("target")
@_set_option
@click.option("--days", type=float, default=None, help="Simulated days (time.days).")
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Output NetCDF file (output.path).",
)
@click.option(
    "--dt",
    default=None,
    help="Time step: seconds, 'auto' (T_bc/20 of Eq. 10) or 'paper' (time.time_step).",
)
@click.option(
    "--output-interval",
    type=float,
    default=None,
    help="Hours between snapshots (output.interval_hours).",
)
@_preset_option
@click.option("--quiet", is_flag=True, help="No progress bar (the closing summary stays).")
@click.option(
    "--clear-overlaps",
    is_flag=True,
    help="Push ice that starts overlapping walls or other particles clear (particles centred "
    "on a wall line are removed) instead of refusing the run.",
)
@_overwrite_option
@_force_option
def run(
    target: str,
    settings: tuple[str, ...],
    days: float | None,
    out: Path | None,
    dt: str | None,
    output_interval: float | None,
    preset: str | None,
    quiet: bool,
    clear_overlaps: bool,
    overwrite: bool,
    force: bool,
) -> None:
    """Run TARGET: a scenario name (see `floedem list`) or a TOML configuration file.

    Writes particle snapshots (CF NetCDF), optional gridded fields and checkpoints; Ctrl-C stops
    cleanly with a checkpoint that `floedem resume` continues from.
    """
    with _errors_reported():
        extra = _overrides(settings, days, out, dt, output_interval)
        if overwrite:
            extra.append("output.overwrite=true")
        config = _load(target, preset, extra)
        _execute(config, quiet, clear_overlaps=clear_overlaps, force=force)


@main.command("show-config")
@click.argument("scenario", type=click.Choice(sorted(SCENARIOS)))
@_preset_option
@_set_option
def show_config(scenario: str, preset: str | None, settings: tuple[str, ...]) -> None:
    """Print the complete resolved configuration of SCENARIO as TOML (copy it, edit it, run it)."""
    try:
        click.echo(_load(scenario, preset, list(settings)).to_toml(), nl=False)
    except ConfigError as exc:
        _fail(exc.problems)


@main.command()
@click.argument("checkpoint", type=click.Path(dir_okay=False, path_type=Path))
@click.option(
    "--days", type=float, default=None, help="New total simulated days (default: the run's own)."
)
@click.option(
    "--wall-hours",
    type=float,
    default=None,
    help="Wall-time limit of this part of the run (h); default: the run's own time.wall_hours.",
)
@click.option(
    "--out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Write a new output file (with the records from the checkpoint on) instead of "
    "continuing the run's own.",
)
@click.option("--quiet", is_flag=True, help="No progress bar (the closing summary stays).")
@_overwrite_option
@_force_option
def resume(
    checkpoint: Path,
    days: float | None,
    wall_hours: float | None,
    out: Path | None,
    quiet: bool,
    overwrite: bool,
    force: bool,
) -> None:
    """Continue a run from CHECKPOINT; its output file continues where the checkpoint was taken.

    The output must be the run's own (its run id and records are checked; it is never changed
    otherwise); with --out a new file is written instead. A run stopped at its wall-time limit
    (time.wall_hours, exit status 4) is continued the same way; each part gets the limit
    afresh."""
    from floedem.runner import config_from_checkpoint

    with _errors_reported():
        overrides = [f"time.days={days!r}"] if days is not None else []
        if wall_hours is not None:
            overrides.append(f"time.wall_hours={wall_hours!r}")
        if out is not None:
            overrides.append(f"output.path={toml_string(out)}")
        if overwrite:
            overrides.append("output.overwrite=true")
        config, data = config_from_checkpoint(checkpoint, overrides)
        reached = float(data["clock"][0]) / DAY
        if reached >= config.time.days * (1 - 1e-12):
            asked = "asked for" if days is not None else "the run's end"
            _fail(
                f"{checkpoint}: the run is at t = {reached:.6g} d, already past {asked} "
                f"({config.time.days:g} d); give --days above {reached:.6g} to go on"
            )
        _execute(config, quiet, data, force=force)


@main.command()
def warmup() -> None:
    """Compile the kernels now (after an install or update), so that the first run starts at
    once; runs a tiny case in a temporary folder."""
    from floedem.progress import CompileLines
    from floedem.warmup import CompileProgress, kernels_cached, run_kernels, warm_up

    with _errors_reported():
        before = kernels_cached()
        with CompileProgress(run_kernels(thermodynamics=True), CompileLines(console)):
            seconds = warm_up()
    done = "were in the cache already" if before else "are compiled and cached"
    console.print(f"kernels {done} ({seconds:.1f} s)", highlight=False)


main.add_command(plot_command)
main.add_command(animate_command)
main.add_command(info_command)
for _command in ENSEMBLE_COMMANDS:
    main.add_command(_command)


if __name__ == "__main__":  # pragma: no cover
    main()

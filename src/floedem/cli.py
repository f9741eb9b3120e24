"""Command line: ``floedem run SCENARIO``, ``floedem list``.

Mistakes in the input end with one clear message and a non-zero exit status, not a traceback.
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import click
from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

import floedem
from floedem.errors import FloedemError, FloedemWarning
from floedem.io.netcdf import NetCDFWriter
from floedem.scenarios import SCENARIOS
from floedem.scenarios.common import DAY
from floedem.simulation import Simulation, TimeInterval

console = Console(stderr=True)


def _parse_dt(value: str | None) -> float | str | None:
    if value is None or value == "auto":
        return None
    if value == "paper":
        return "paper"
    try:
        return float(value)
    except ValueError:
        raise click.BadParameter(
            f"{value!r}; give seconds, 'auto' (T_bc/20) or 'paper'", param_hint="--dt"
        ) from None


class _ProgressBar:
    """Rich progress bar: simulated time, steps per second, particles and ETA."""

    def __init__(self, stop_time: float, enabled: bool) -> None:
        self.stop_time = stop_time
        self.enabled = enabled
        self._progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("{task.fields[simulated]}"),
            TextColumn("{task.fields[speed]} steps/s"),
            TextColumn("{task.fields[particles]} particles"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=console,
            disable=not enabled,
        )
        self._task = None

    def __enter__(self) -> _ProgressBar:
        self._progress.__enter__()
        self._task = self._progress.add_task(
            "run", total=self.stop_time, simulated="", speed="-", particles="-"
        )
        return self

    def __exit__(self, *exc) -> None:
        self._progress.__exit__(*exc)

    def __call__(self, sim: Simulation) -> None:
        stats = sim.statistics
        speed = stats.steps / stats.wall_seconds if stats.wall_seconds > 0 else 0.0
        self._progress.update(
            self._task,
            completed=sim.clock.time,
            simulated=f"{sim.clock.time / DAY:.3f} / {self.stop_time / DAY:.3f} d",
            speed=f"{speed:,.0f}",
            particles=f"{int(sim.model.state.active.sum()):,}",
        )


@click.group()
@click.version_option(floedem.__version__, prog_name="floedem")
def main() -> None:
    """floedem: discrete-element simulation of sea-ice dynamics (Li et al., 2014)."""


@main.command("list")
def list_scenarios() -> None:
    """List the ready-made scenarios."""
    for name, (_, description) in SCENARIOS.items():
        click.echo(f"{name:10s} {description}")


@main.command()
@click.argument("scenario", type=click.Choice(sorted(SCENARIOS)))
@click.option("--days", type=float, default=None, help="Simulated days (default: the paper's).")
@click.option(
    "--out",
    "out",
    type=click.Path(dir_okay=False, path_type=Path),
    default=None,
    help="Output NetCDF file (default: SCENARIO.nc).",
)
@click.option(
    "--dt",
    "dt",
    default=None,
    help="Time step in s, 'auto' (T_bc/20 of Eq. 10, default) or 'paper'.",
)
@click.option(
    "--output-interval",
    type=float,
    default=None,
    help="Hours between snapshots (default: the scenario's).",
)
@click.option("--preset", default=None, help="Channel preset: table1 (default) or ca-0.0015.")
@click.option("--quiet", is_flag=True, help="No progress bar (the closing summary stays).")
def run(
    scenario: str,
    days: float | None,
    out: Path | None,
    dt: str | None,
    output_interval: float | None,
    preset: str | None,
    quiet: bool,
) -> None:
    """Run a scenario and write particle snapshots to NetCDF."""
    builder, _ = SCENARIOS[scenario]
    kwargs: dict = {"dt": _parse_dt(dt)}
    if days is not None:
        kwargs["days"] = days
    if output_interval is not None:
        if not output_interval > 0:
            raise click.BadParameter(
                f"{output_interval}; must be > 0 hours", param_hint="--output-interval"
            )
        kwargs["output_interval"] = output_interval * 3600.0
    if preset is not None:
        if scenario != "channel":
            raise click.BadParameter("only the channel scenario has presets", param_hint="--preset")
        kwargs["preset"] = preset
    out = out or Path(f"{scenario}.nc")
    sim = None
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", FloedemWarning)
            case = builder(**kwargs)
            sim = Simulation(case.model, dt=case.dt, stop_time=case.stop_time)
        for w in caught:
            console.print(f"[yellow]warning:[/yellow] {w.message}")
        metadata = dict(case.metadata)
        metadata["title"] = f"floedem {scenario} scenario"
        metadata["command"] = " ".join(["floedem", *sys.argv[1:]])
        sim.add_writer(NetCDFWriter(out, metadata), TimeInterval(case.output_interval))
        interactive = console.is_terminal and not quiet
        with _ProgressBar(case.stop_time, interactive) as bar:
            stats = sim.run(progress=bar)
    except FloedemError as exc:
        console.print(f"[red]error:[/red] {exc}")
        sys.exit(2)
    except KeyboardInterrupt:
        when = f" at t = {sim.clock.time / DAY:.4f} d" if sim is not None else ""
        console.print(f"[yellow]interrupted[/yellow]{when}; finished snapshots are in {out}")
        sys.exit(130)
    ns = 1e9 * stats.wall_seconds / max(stats.particle_steps, 1)
    console.print(
        f"{scenario}: {stats.steps:,} steps to t = {sim.clock.time / DAY:.3f} d in "
        f"{stats.wall_seconds:.1f} s ({ns:.1f} ns per particle-step, dt "
        f"{stats.dt_min:.4g}-{stats.dt_max:.4g} s); output: {out}"
    )


if __name__ == "__main__":  # pragma: no cover
    main()

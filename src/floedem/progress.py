"""A progress bar for runs: simulated time, steps per second, particles, elapsed time and ETA.

``Simulation.run(progress=True)`` draws one (in a terminal or a notebook, through rich); the
``floedem`` command draws the same. The ETA comes from the simulated time gained over a moving
window of the last SPEED_WINDOW seconds, so it follows a run whose steps slow down (a jam
forming, dt shrinking) instead of the average since the start. Kernel compilation happens
before the bar starts and is not counted.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from floedem.units import DAY

if TYPE_CHECKING:
    from floedem.simulation import Simulation

SPEED_WINDOW = 20.0
"""Seconds of wall time over which the ETA's speed is measured."""


def terminal_console(stderr: bool = True) -> Console:
    """The console floedem writes to: user values (paths, keys, names) are printed as they are,
    so ``[`` needs only :func:`rich.markup.escape` and ``:b:`` stays ``:b:`` (no emoji codes)."""
    return Console(stderr=stderr, soft_wrap=True, emoji=False)


class ProgressBar:
    """Call it after each batch (``Simulation.run(progress=bar)``) inside ``with bar:``.

    Args:
        stop_time: the run's stop time (s); None for a run to a step count.
        start_time: where the bar starts (s), e.g. a resumed run's time.
        enabled: False draws nothing (a quiet run).
        console: where to draw (default: rich's, standard error for the command line).
        get_time: the clock (s) the speed and ETA are measured with (default: monotonic).
    """

    def __init__(
        self,
        stop_time: float | None,
        start_time: float = 0.0,
        enabled: bool = True,
        console: Console | None = None,
        get_time: Callable[[], float] | None = None,
    ) -> None:
        self.stop_time = stop_time
        self.start_time = start_time
        self._progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            TextColumn("{task.fields[simulated]}"),
            TextColumn("{task.fields[speed]} steps/s"),
            TextColumn("{task.fields[particles]} particles"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=console or terminal_console(),
            disable=not enabled,
            speed_estimate_period=SPEED_WINDOW,
            get_time=get_time,
        )
        self._task = None

    def __enter__(self) -> ProgressBar:
        self._progress.__enter__()
        total = None if self.stop_time is None else self.stop_time - self.start_time
        self._task = self._progress.add_task(
            "run", total=total, simulated="", speed="-", particles="-"
        )
        return self

    def __exit__(self, *exc: object) -> None:
        self._progress.__exit__(*exc)

    def __call__(self, sim: Simulation) -> None:
        stats = sim.statistics
        speed = stats.steps / stats.wall_seconds if stats.wall_seconds > 0 else 0.0
        end = "" if self.stop_time is None else f" / {self.stop_time / DAY:.3f}"
        self._progress.update(
            self._task,
            completed=sim.clock.time - self.start_time,
            simulated=f"{sim.clock.time / DAY:.3f}{end} d",
            speed=f"{speed:,.0f}",
            particles=f"{int(sim.model.state.active.sum()):,}",
        )

    @property
    def time_remaining(self) -> float | None:
        """The ETA the bar shows (s), or None before it can tell."""
        return self._progress.tasks[0].time_remaining if self._progress.tasks else None


COMPILE_REPORT_STEP = 0.1
"""The compile's progress is printed each time another tenth of the kernels is done."""


class CompileLines:
    """Prints the first compile's progress as lines, ``compiling kernels: 22 of 73 done (30%),
    41 s``, each time another COMPILE_REPORT_STEP of them is done: a compile on a loaded
    machine can take ten times as long as on an idle one, so the count says how far it is
    where a time could not. Call it as the ``report`` of :class:`floedem.warmup.CompileProgress`;
    lines go above a running progress bar."""

    def __init__(self, console: Console, get_time: Callable[[], float] | None = None) -> None:
        import time

        self.console = console
        self.get_time = get_time or time.monotonic
        self.started = self.get_time()
        self.printed = 0.0
        self.last_done = 0

    def __call__(self, done: int, total: int, name: str) -> None:
        fraction = done / max(total, done, 1)
        crossed = fraction >= self.printed + COMPILE_REPORT_STEP
        if not (crossed or (done == total and done > self.last_done)):
            return
        self.printed, self.last_done = fraction, done
        seconds = self.get_time() - self.started
        self.console.print(
            f"compiling kernels: {done} of {total} done ({100 * fraction:.0f}%), {seconds:.0f} s "
            f"(last: {name})",
            highlight=False,
        )

"""The progress display of an ensemble: one bar per member (rich), in a terminal or notebook.

With more than ``MAX_ROWS`` members to run, one bar for the whole ensemble (members done,
and the simulated time of those running) stands in for the rows.
"""

from __future__ import annotations

from rich.console import Console
from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

from floedem.ensemble.definition import Ensemble
from floedem.progress import terminal_console

MAX_ROWS = 24
"""Members shown one bar each; above this, one bar for all."""
BAR_STEPS = 1000
"""Resolution of a bar."""


class MemberProgress:
    """Context manager: ``start`` and ``update`` are the callbacks of
    :func:`floedem.ensemble.driver.execute`."""

    def __init__(
        self, ensemble: Ensemble, console: Console | None = None, live: bool = True
    ) -> None:
        self.ensemble = ensemble
        self.console = console or terminal_console()
        self.live = live and (self.console.is_terminal or self.console.is_jupyter)
        self.progress = Progress(
            TextColumn("{task.description}"),
            BarColumn(),
            TextColumn("{task.percentage:>5.1f}%"),
            TextColumn("{task.fields[state]}"),
            TimeElapsedColumn(),
            console=self.console,
            disable=not self.live,
        )
        self.tasks: dict[str, int] = {}
        self.fractions: dict[str, float] = {}
        self.states: dict[str, str] = {}
        self.overall: int | None = None

    def __enter__(self) -> MemberProgress:
        self.progress.__enter__()
        return self

    def __exit__(self, *exc) -> None:
        self.progress.__exit__(*exc)

    def start(self, outcome, pending) -> None:
        """Say where the members run (and the dashboard), and make the bars."""
        say = self.progress.console.print
        total = len(self.ensemble.members)
        if outcome.skipped:
            say(f"{len(outcome.skipped)} of {total} members finished before; kept as they are",
                highlight=False)  # fmt: skip
        if not pending:
            return
        say(f"running {len(pending)} member{'s' if len(pending) > 1 else ''} on "
            f"{outcome.cluster}", highlight=False)  # fmt: skip
        if outcome.dashboard:
            say(f"Dask dashboard: {outcome.dashboard}", highlight=False)
        else:
            say("Dask dashboard: none (install bokeh for it)", highlight=False)
        if len(pending) > MAX_ROWS:
            self.overall = self.progress.add_task(
                f"{len(pending)} members", total=len(pending) * BAR_STEPS, state=""
            )
        else:
            for m in pending:
                self.tasks[m.name] = self.progress.add_task(
                    m.name, total=BAR_STEPS, state="waiting"
                )

    def update(self, name: str, fraction: float, state: str) -> None:
        """A member's fraction of its simulated time done, and its state in words."""
        if self.states.get(name) != state and state not in ("running", "waiting") and not self.live:
            self.console.print(f"{name}: {state}", highlight=False)
        self.fractions[name], self.states[name] = fraction, state
        if self.overall is not None:
            done = sum(1 for s in self.states.values() if s not in ("running", "waiting"))
            self.progress.update(
                self.overall,
                completed=BAR_STEPS * sum(self.fractions.values()),
                state=f"{done} done",
            )
        elif name in self.tasks:
            self.progress.update(self.tasks[name], completed=BAR_STEPS * fraction, state=state)

"""An ensemble from start to end: manifest, members on Dask, collection.

:func:`execute` is what ``floedem ensemble`` and :func:`floedem.ensemble.run` do: check the
folder's manifest (a folder of another ensemble is refused), write each member's
configuration, lock the folder, run the members that have not finished (resuming the
interrupted ones), and collect the finished ones into ``ensemble.nc``.
"""

from __future__ import annotations

import contextlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from filelock import FileLock, Timeout

from floedem.ensemble.cluster import ProgressCallback, check_scheduler, open_client, run_members
from floedem.ensemble.collection import collect
from floedem.ensemble.definition import Ensemble, check_manifest, write_member_configs
from floedem.ensemble.members import FAILED, FINISHED, is_finished
from floedem.errors import InputError

LOCK_SUFFIX = ".lock"


@dataclass
class Outcome:
    """What an ensemble command did: each member's result, and the collected file."""

    manifest: dict
    results: dict[str, dict] = field(default_factory=dict)
    skipped: list[str] = field(default_factory=list)
    collected: Path | None = None
    cluster: str = ""
    dashboard: str | None = None

    @property
    def failed(self) -> dict[str, str]:
        """The members that failed, with their errors."""
        return {
            name: str(r.get("error", r.get("status")))
            for name, r in self.results.items()
            if r.get("status") != FINISHED
        }


def lock_path(folder: Path) -> Path:
    """The lock of an ensemble folder: ``FOLDER.lock`` beside the folder the path leads to
    (symbolic links resolved, so that ``real/`` and ``link -> real`` share one lock)."""
    real = Path(folder).resolve()
    return real.with_name(real.name + LOCK_SUFFIX)


@contextlib.contextmanager
def folder_lock(folder: Path) -> Iterator[None]:
    """Hold the ensemble folder's lock (:func:`lock_path`): one command at a time."""
    path = lock_path(folder)
    lock = FileLock(path, timeout=0)
    try:
        lock.acquire()
    except Timeout:
        real = Path(folder).resolve()
        shown = f"{folder}" if real == Path(folder).absolute() else f"{folder} (that is {real})"
        raise InputError(
            f"{shown}: another ensemble command is running on this folder (it holds "
            f"{path}); wait for it to end"
        ) from None
    try:
        yield
    finally:
        lock.release()


def execute(
    ensemble: Ensemble,
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
    on_start=None,
    on_progress: ProgressCallback | None = None,
    collect_results: bool = True,
) -> Outcome:
    """Run the ensemble's unfinished members and collect it; see the module docstring.

    ``on_start(outcome, pending_members)`` is called once the cluster is up (the CLI prints
    where the members run and the dashboard's address there).
    """
    folder = ensemble.folder
    if client is None and scheduler is not None:
        check_scheduler(scheduler)  # a wrong address before anything is written
    folder.parent.mkdir(parents=True, exist_ok=True)
    with folder_lock(folder):
        manifest = check_manifest(ensemble)
        write_member_configs(ensemble)
        outcome = Outcome(manifest)
        pending = [m for m in ensemble.members if not is_finished(m.folder)]
        outcome.skipped = [m.name for m in ensemble.members if m not in pending]
        if pending:
            with open_client(client, scheduler, workers, threads) as cluster:
                outcome.cluster, outcome.dashboard = cluster.description, cluster.dashboard
                if on_start is not None:
                    on_start(outcome, pending)
                outcome.results = run_members(ensemble, pending, cluster, manifest, on_progress)
        elif on_start is not None:
            on_start(outcome, pending)
        finished = [n for n, r in outcome.results.items() if r.get("status") == FINISHED]
        if collect_results and (finished or outcome.skipped):
            outcome.collected = collect(folder)
    return outcome


__all__ = ["FAILED", "FINISHED", "Outcome", "execute", "folder_lock", "lock_path"]

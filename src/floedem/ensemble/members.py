"""One member, run where a Dask worker runs it: an ordinary run of its configuration.

:func:`run_member` is the task the ensemble sends to the workers. It runs the member's
configuration as ``floedem run`` does (:func:`floedem.runner.build_simulation`: files checked
and locked, NetCDF output and checkpoints in the member's folder) and leaves in the folder:

- ``result.json``: how the member ended (``finished`` or ``failed`` with its error), its steps
  and wall time, and which worker ran it;
- ``progress.json``: while it runs, the simulated time reached (the driver's progress display
  reads it), the worker and its process id.

A member that finished before is not run again. One that was interrupted (a worker killed, the
command stopped) resumes from its checkpoint, so its result is the same, bit for bit, as an
uninterrupted run's; one that stopped before its first checkpoint, or whose output cannot be
continued, starts again, replacing the partial files in its own folder (and only those).
"""

from __future__ import annotations

import json
import math
import os
import socket
import threading
import time
import tomllib
import traceback
from dataclasses import dataclass
from pathlib import Path

from floedem.units import DAY

RESULT_FILE = "result.json"
PROGRESS_FILE = "progress.json"
PROGRESS_SECONDS = 0.5
"""Least wall time (s) between two writes of a member's progress file."""
FINISHED = "finished"
FAILED = "failed"
STOP_EVENT_PREFIX = "floedem-stop-"
"""Name prefix of the Dask event by which a driver stops its members (then the ensemble id)."""

_one_member_at_a_time = threading.Lock()
"""Members in one worker process run one after the other: numba's thread pool serves one
parallel kernel at a time, and each member uses the threads it was given."""


@dataclass(frozen=True)
class MemberTask:
    """What a worker needs to run a member: its name, folder, configuration and threads."""

    name: str
    folder: str
    config_toml: str
    threads: int = 1
    metadata: tuple[tuple[str, str], ...] = ()
    """Extra global attributes of the member's output (ensemble id, member name, command)."""
    stop_event: str | None = None
    """The Dask event that stops the member cleanly (checkpoint written) when it is set."""
    clear_overlaps: bool = False
    """A member that starts afresh pushes overlapping ice clear (``floedem run
    --clear-overlaps``); a resumed one goes on from its checkpoint as it was."""


class DriverStop:
    """A stop condition: the driver set the ensemble's stop event (it was interrupted). The
    run then stops at the end of its batch with its checkpoint, as after Ctrl-C, and a rerun
    resumes it. The event is asked at most every ``PROGRESS_SECONDS``."""

    from floedem.simulation import RunState as _RunState

    state = _RunState.INTERRUPTED

    def __init__(self, name: str) -> None:
        from distributed import Event

        self.event = Event(name)
        self.last = time.monotonic()

    def reached(self, simulation) -> bool:
        now = time.monotonic()
        if now - self.last < PROGRESS_SECONDS:
            return False
        self.last = now
        try:
            return bool(self.event.is_set())
        except (OSError, TimeoutError, RuntimeError, ValueError):  # the scheduler is gone
            return False

    def next_time(self, time: float) -> float:
        return math.inf

    def next_iteration(self, iteration: int) -> int | None:
        return None


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(f"{path.name}.{os.getpid()}.{threading.get_ident()}.tmp")
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def read_result(folder: str | Path) -> dict | None:
    """A member's ``result.json``, or None if it has none (or an unreadable one)."""
    path = Path(folder) / RESULT_FILE
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return None


def read_progress(folder: str | Path) -> dict | None:
    """A member's ``progress.json`` (simulated time reached, stop time, worker), or None."""
    try:
        return json.loads((Path(folder) / PROGRESS_FILE).read_text())
    except (OSError, json.JSONDecodeError):
        return None


def is_finished(folder: str | Path) -> bool:
    """Whether the member in ``folder`` finished (its result says so and its output is there)."""
    from floedem.ensemble.definition import MEMBER_OUTPUT

    result = read_result(folder)
    return bool(
        result and result.get("status") == FINISHED and (Path(folder) / MEMBER_OUTPUT).exists()
    )


def _worker_name() -> str:
    try:
        from distributed import get_worker

        return str(get_worker().address)
    except (ImportError, ValueError):
        return f"{socket.gethostname()} (no Dask worker)"


def _set_threads(threads: int) -> int:
    import numba

    n = max(1, min(int(threads), numba.config.NUMBA_NUM_THREADS))
    numba.set_num_threads(n)
    return n


class _Progress:
    """Writes the member's progress file after a batch, at most every PROGRESS_SECONDS."""

    def __init__(self, folder: Path, stop_time: float, worker: str, threads: int) -> None:
        self.path = folder / PROGRESS_FILE
        self.stop_time = stop_time
        self.worker = worker
        self.threads = threads
        self.last = 0.0

    def __call__(self, sim) -> None:
        now = time.monotonic()
        if now - self.last >= PROGRESS_SECONDS:
            self.write(sim.clock.time)
            self.last = now

    def write(self, t: float) -> None:
        _write_json(
            self.path,
            {
                "time": t,
                "stop_time": self.stop_time,
                "worker": self.worker,
                "pid": os.getpid(),
                "threads": self.threads,
                "updated": time.time(),
            },
        )


def _stale_files(config) -> list[Path]:
    from floedem.runner import output_paths

    return [p for p in output_paths(config).values() if p.exists()]


def _start_state(config):
    """The checkpoint to resume from (None: start afresh) and whether the member had finished."""
    from floedem.errors import InputError
    from floedem.output.checkpoint import read_checkpoint
    from floedem.simulation import RunState

    ck = config.output.checkpoint_file
    if config.output.checkpoint_interval_hours is None or not ck.exists():
        return None, False
    try:
        data = read_checkpoint(ck)
    except InputError:
        return None, False  # damaged: start again
    reached = float(data["clock"][0])
    if reached >= config.time.days * DAY * (1 - 1e-12):
        import netCDF4

        try:
            with netCDF4.Dataset(config.output.path) as ds:
                status = str(getattr(ds, "run_status", ""))
        except OSError:
            status = ""
        return data, status == RunState.FINISHED.value
    return data, False


def _build(config, metadata: dict, checkpoint, clear_overlaps: bool = False):
    """The simulation, resumed from ``checkpoint`` if it can be; else started afresh with
    the member's own partial files removed (and, with ``clear_overlaps``, its ice pushed clear
    of overlaps, as ``floedem run --clear-overlaps`` does)."""
    from floedem.output.files import OutputError
    from floedem.runner import build_simulation

    if checkpoint is not None:
        try:
            sim, _ = build_simulation(config, metadata, checkpoint)
            return sim, float(checkpoint["clock"][0])
        except OutputError as exc:
            if "in use" in str(exc) or "being written" in str(exc):
                raise
    for path in _stale_files(config):
        path.unlink()
    sim, _ = build_simulation(config, metadata, clear_overlaps=clear_overlaps)
    return sim, 0.0


def _stopped(name: str) -> bool:
    from distributed import Event

    try:
        return bool(Event(name).is_set())
    except (OSError, TimeoutError, RuntimeError, ValueError):  # no scheduler: go on
        return False


def run_member(task: MemberTask) -> dict:
    """Run one member to its end (or resume it); returns its result (also in ``result.json``).

    Errors of the run (a blow-up, a bad input found late) are not raised: the result says
    ``failed`` with the error, so that the other members go on.
    """
    from floedem.config import load_config

    folder = Path(task.folder)
    previous = read_result(folder)
    if is_finished(folder):
        return {**(previous or {}), "skipped": True}
    worker = _worker_name()
    with _one_member_at_a_time:
        if task.stop_event is not None and _stopped(task.stop_event):
            return {"name": task.name, "status": "not started", "error": "the ensemble was stopped"}
        started = time.time()
        result: dict = {"name": task.name, "worker": worker, "pid": os.getpid()}
        try:
            threads = _set_threads(task.threads)
            result["threads"] = threads
            config = load_config(tomllib.loads(task.config_toml))
            checkpoint, done = _start_state(config)
            if done:
                result.update(status=FINISHED, resumed_from=float(checkpoint["clock"][0]))
            else:
                sim, resumed = _build(config, dict(task.metadata), checkpoint, task.clear_overlaps)
                if task.stop_event is not None:
                    sim.add_stop(DriverStop(task.stop_event))
                progress = _Progress(folder, config.time.days * DAY, worker, threads)
                progress.write(sim.clock.time)
                stats = sim.run(progress=progress, handle_interrupt=False)
                progress.write(sim.clock.time)
                result.update(
                    status=sim.state.value,
                    resumed_from=resumed,
                    steps=int(stats.steps),
                    simulated_days=sim.clock.time / DAY,
                    run_wall_seconds=stats.wall_seconds,
                    compile_seconds=stats.compile_seconds,
                )
                if result["status"] != FINISHED:
                    result["error"] = sim.status
        except Exception as exc:
            result.update(status=FAILED, error=f"{type(exc).__name__}: {exc}")
            result["traceback"] = traceback.format_exc(limit=8)
        result["wall_seconds"] = time.time() - started
        _write_json(folder / RESULT_FILE, result)
    return result

"""Running an ensemble's members on Dask distributed: a local cluster or any scheduler.

:func:`open_client` gives the client the members run on: the caller's own
:class:`distributed.Client`, one connected to a scheduler's address, or a
:class:`distributed.LocalCluster` of worker processes sized to the machine. :func:`run_members`
sends one task per unfinished member (:func:`floedem.ensemble.members.run_member`), reports
each member's progress, and returns every member's result; a member that fails, or whose
worker dies more often than the scheduler allows, is reported with its error while the others
go on. The members write into the ensemble's folder, so every worker must see that folder
(one machine, or a shared file system).

Threads: each worker process of a local cluster runs one member at a time, with the machine's
cores shared out between the workers (2 cores, 2 workers: 1 numba thread per member); on
another scheduler each member uses ``threads`` numba threads (default 1). Give such workers
one thread each (``dask worker --nthreads 1 --nworkers K``): a worker process runs its members
one at a time.
"""

from __future__ import annotations

import contextlib
import logging
import os
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass

from floedem.ensemble.definition import Ensemble, Member
from floedem.ensemble.members import (
    FAILED,
    STOP_EVENT_PREFIX,
    MemberTask,
    read_progress,
    run_member,
)

POLL_SECONDS = 0.5
"""How often the driver looks at the members' progress files."""
CONNECT_SECONDS = 10
"""How long to wait for a scheduler to answer (Dask's own default is 30 s: a command given a
wrong address should say so soon)."""
STOP_SECONDS = 30
"""After an interruption, how long the driver waits for its running members to stop cleanly
(each at the end of its batch, with a checkpoint)."""


@dataclass
class Cluster:
    """The client members run on and what the driver says about it."""

    client: object
    member_threads: int
    description: str
    dashboard: str | None


def machine_cores() -> int:
    """The cores this process may use."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _dashboard(client) -> str | None:
    try:
        import bokeh  # noqa: F401  (the dashboard needs it)
    except ImportError:
        return None
    return getattr(client, "dashboard_link", None)


ADDRESS_EXAMPLE = "e.g. tcp://10.0.0.5:8786 (host and port, as dask scheduler prints it)"


def check_address(address: str) -> None:
    """Raise :class:`~floedem.errors.InputError` unless ``address`` reads as a Dask scheduler's
    address (a known scheme; a host and a port for tcp, tls, ws, wss); nothing is contacted."""
    from distributed.comm.addressing import parse_address, parse_host_port

    from floedem.errors import InputError

    try:
        scheme, location = parse_address(address)
        if scheme in ("tcp", "tls", "ws", "wss"):
            parse_host_port(location)
        else:
            from distributed.comm.registry import get_backend

            get_backend(scheme)
    except (ValueError, TypeError) as exc:
        raise InputError(
            f"--scheduler {address!r}: not a scheduler address ({exc}); {ADDRESS_EXAMPLE}"
        ) from None


def check_scheduler(address: str, timeout: float | None = None) -> None:
    """Raise :class:`~floedem.errors.InputError` unless a Dask scheduler answers at ``address``
    within ``timeout`` seconds (default CONNECT_SECONDS): an address that is not one
    (``localhost`` has no port, ``not a url``) is named at once; one where nothing answers
    after ``timeout``.

    The probe is a bare connection with Dask's handshake, in a thread of its own (so that it
    works beside a running event loop, as in a notebook), not a :class:`distributed.Client`:
    a Client that fails to connect leaves an object whose finaliser waits and prints a
    traceback when it is collected."""
    import asyncio
    from concurrent.futures import ThreadPoolExecutor

    from distributed.comm import connect

    from floedem.errors import InputError

    check_address(address)
    timeout = CONNECT_SECONDS if timeout is None else timeout

    async def probe() -> None:
        comm = await connect(address, timeout=timeout)
        await comm.close()

    try:
        with ThreadPoolExecutor(1, thread_name_prefix="floedem-scheduler-probe") as pool:
            pool.submit(asyncio.run, probe()).result()
    except ValueError as exc:  # an unknown scheme, a bad location
        raise InputError(
            f"--scheduler {address!r}: not a scheduler address ({exc}); {ADDRESS_EXAMPLE}"
        ) from None
    except (OSError, TimeoutError) as exc:
        raise InputError(
            f"--scheduler {address}: could not connect to a Dask scheduler at that address "
            f"within {timeout:g} s ({exc}); is `dask scheduler` running there, and is the port "
            "right?"
        ) from None


@contextlib.contextmanager
def open_client(
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
) -> Iterator[Cluster]:
    """The Dask client to run on, closed at the end if it was opened here.

    ``client``: use this one (a notebook's); ``scheduler``: connect to that address (e.g.
    ``tcp://10.0.0.5:8786``); neither: a LocalCluster of ``workers`` processes (default: one
    per core), one member at a time each. ``threads``: numba threads per member (default: the
    cores shared out between a local cluster's workers, else 1).
    """
    from floedem.errors import InputError

    if workers is not None and workers < 1:
        raise InputError(f"--workers {workers}: must be >= 1")
    if threads is not None and threads < 1:
        raise InputError(f"--threads-per-member {threads}: must be >= 1")
    if client is not None:
        n = len(client.scheduler_info().get("workers", {}))
        yield Cluster(client, threads or 1, f"the given client ({n} workers)", _dashboard(client))
        return
    from distributed import Client, LocalCluster

    if scheduler is not None:
        check_scheduler(scheduler)
        try:
            own = Client(scheduler, timeout=CONNECT_SECONDS)
        except (OSError, TimeoutError, ValueError) as exc:
            raise InputError(
                f"--scheduler {scheduler}: could not connect to a Dask scheduler at that "
                f"address ({exc})"
            ) from None
        try:
            n = len(own.scheduler_info().get("workers", {}))
            yield Cluster(
                own, threads or 1, f"scheduler {scheduler} ({n} workers)", _dashboard(own)
            )
        finally:
            own.close()
        return
    cores = machine_cores()
    n = workers or cores
    per_member = threads or max(1, cores // n)
    cluster = LocalCluster(
        n_workers=n,
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",  # any free port: several clusters may run side by side
        silence_logs=logging.ERROR,
    )
    own = Client(cluster)
    try:
        yield Cluster(
            own,
            per_member,
            f"local cluster: {n} worker process{'es' if n > 1 else ''}, {per_member} thread"
            f"{'s' if per_member > 1 else ''} per member",
            _dashboard(own),
        )
    finally:
        own.close()
        cluster.close()


ProgressCallback = Callable[[str, float, str], None]
"""Called as (member name, fraction done, state in words) while members run."""


def _fraction(member: Member) -> float:
    progress = read_progress(member.folder)
    if not progress or not progress.get("stop_time"):
        return 0.0
    return min(1.0, float(progress["time"]) / float(progress["stop_time"]))


def run_members(
    ensemble: Ensemble,
    members: Sequence[Member],
    cluster: Cluster,
    manifest: dict,
    on_progress: ProgressCallback | None = None,
) -> dict[str, dict]:
    """Run ``members`` on the cluster; each one's result, by name (failures included).

    On KeyboardInterrupt the members are stopped cleanly first (:func:`_stop_members`)."""
    from distributed import Event

    client = cluster.client
    metadata = (
        ("ensemble_id", manifest["ensemble_id"]),
        ("command", ensemble.command or "floedem.ensemble.run"),
    )

    stop = Event(f"{STOP_EVENT_PREFIX}{manifest['ensemble_id']}", client)
    stop.clear()
    futures = {}
    for m in members:
        task = MemberTask(
            name=m.name,
            folder=str(m.folder.resolve()),
            config_toml=m.config.to_toml(),
            threads=cluster.member_threads,
            metadata=(*metadata, ("ensemble_member", m.name)),
            stop_event=stop.name,
            clear_overlaps=ensemble.clear_overlaps,
        )
        key = f"floedem-member-{manifest['ensemble_id'][:8]}-{m.name}-{time.time_ns()}"
        futures[client.submit(run_member, task, key=key, pure=False)] = m
    try:
        return _gather(futures, on_progress)
    except KeyboardInterrupt:
        _stop_members(client, stop, futures)
        raise


def _stop_members(client, stop, futures: dict) -> None:
    """Stop the members: running ones at the end of their batch, with their checkpoints;
    those not started yet do not start. What has not ended after STOP_SECONDS is cancelled."""
    from distributed import wait

    stop.set()
    try:
        wait(list(futures), timeout=STOP_SECONDS)
    except TimeoutError:
        pass
    client.cancel([f for f in futures if not f.done()])


def _gather(futures: dict, on_progress: ProgressCallback | None) -> dict[str, dict]:
    from distributed import wait

    results: dict[str, dict] = {}
    pending = set(futures)
    while pending:
        try:
            done, pending = wait(pending, timeout=POLL_SECONDS, return_when="FIRST_COMPLETED")
        except TimeoutError:
            done = set()
        for future in done:
            member = futures[future]
            if future.status == "error":
                exc = future.exception()
                results[member.name] = {
                    "name": member.name,
                    "status": FAILED,
                    "error": f"{type(exc).__name__}: {exc}",
                }
            else:
                results[member.name] = future.result()
            if on_progress is not None:
                r = results[member.name]
                state = "skipped (finished before)" if r.get("skipped") else r["status"]
                on_progress(member.name, 1.0 if r["status"] != FAILED else _fraction(member), state)
        if on_progress is not None:
            for future in pending:
                member = futures[future]
                on_progress(
                    member.name, _fraction(member), "running" if _fraction(member) else "waiting"
                )
    return results

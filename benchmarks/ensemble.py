"""Ensembles on Dask: the speed-up of 2 workers over 1, and the cost per member around the runs.

    python benchmarks/ensemble.py               # 8 members of the jam case, about 2 minutes
    python benchmarks/ensemble.py --members 4 --days 0.5

Runs the same ensemble (the jam case, contact.restitution varied over MEMBERS values) three
times, each into a fresh folder, on a local cluster of

- 1 worker process, 1 numba thread per member (members one after the other);
- 2 worker processes, 1 thread each (two members at a time);
- 1 worker process, 2 numba threads per member (each member on both cores);

and prints the wall time of each (cluster start included, and without it), the speed-up of the
second over the first, and the overhead per member: the ensemble's wall time, less the cluster's
start, less the members' own run time (their ``run_wall_seconds``), per member. It also times
the bare Dask round trip of a no-op task. No number here is asserted anywhere.
"""

from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

from floedem.ensemble import define
from floedem.ensemble.cluster import open_client, run_members
from floedem.ensemble.definition import check_manifest, write_member_configs
from floedem.ensemble.members import read_result

SCENARIO = "jam"
NOOP_TASKS = 50
"""No-op tasks timed for the bare round trip."""


def _setup(folder: Path, members: int, days: float):
    values = ",".join(f"{0.1 + 0.8 * k / max(1, members - 1):.4f}" for k in range(members))
    e = define(
        SCENARIO,
        folder,
        vary=[f"contact.restitution={values}"],
        settings=[f"time.days={days}", 'output.checkpoint_interval_hours="none"'],
    )
    manifest = check_manifest(e)
    write_member_configs(e)
    return e, manifest


def run_case(members: int, days: float, workers: int, threads: int) -> dict:
    """One ensemble on a fresh local cluster: wall times and the members' own run times."""
    with tempfile.TemporaryDirectory() as tmp:
        e, manifest = _setup(Path(tmp) / "e", members, days)
        start = time.perf_counter()
        with open_client(workers=workers, threads=threads) as cluster:
            up = time.perf_counter()
            run_members(e, list(e.members), cluster, manifest)
            done = time.perf_counter()
        results = [read_result(m.folder) for m in e.members]
    runs = [r["run_wall_seconds"] for r in results]
    wall = done - up
    return {
        "workers": workers,
        "threads": threads,
        "cluster_start_s": up - start,
        "wall_s": wall,
        "member_run_s": statistics.mean(runs),
        "overhead_per_member_s": (wall * workers - sum(runs)) / members,
    }


def noop_round_trip() -> float:
    """Seconds per no-op task submitted and gathered one at a time (1 worker)."""
    with open_client(workers=1) as cluster:
        client = cluster.client
        client.submit(int, 0, pure=False).result()
        start = time.perf_counter()
        for k in range(NOOP_TASKS):
            client.submit(int, k, pure=False).result()
        return (time.perf_counter() - start) / NOOP_TASKS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--members", type=int, default=8)
    parser.add_argument("--days", type=float, default=1.5, help="simulated days per member")
    args = parser.parse_args()
    cases = [run_case(args.members, args.days, w, t) for w, t in ((1, 1), (2, 1), (1, 2))]
    print(f"{args.members} members of {SCENARIO}, {args.days:g} d each")
    print(
        "workers  threads/member  cluster start (s)  wall (s)  member run (s)  overhead/member (s)"
    )
    for c in cases:
        print(
            f"{c['workers']:7d}  {c['threads']:14d}  {c['cluster_start_s']:17.1f}  "
            f"{c['wall_s']:8.1f}  {c['member_run_s']:14.2f}  {c['overhead_per_member_s']:19.2f}"
        )
    one, two, threaded = cases
    print(f"speed-up, 2 workers over 1 (1 thread each): {one['wall_s'] / two['wall_s']:.2f}x")
    ratio = threaded["wall_s"] / two["wall_s"]
    print(f"speed-up, 2 workers over 1 worker with 2 threads: {ratio:.2f}x")
    print(f"bare Dask round trip of a no-op task: {1e3 * noop_round_trip():.1f} ms")
    print(json.dumps({"cases": cases}))


if __name__ == "__main__":
    main()

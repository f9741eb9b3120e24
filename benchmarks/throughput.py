"""Throughput of the engine: ns per particle-step on a compacting pack, 1 and 2 threads.

    python benchmarks/throughput.py                       # 5k, 20k, 80k, 320k on 1 and 2 threads
    python benchmarks/throughput.py --sizes 5k 20k --threads 1 --steps 4000
    python benchmarks/throughput.py --direct              # also the paper's O(N^2) search

The workload matches the LAMMPS deck in benchmarks/lammps/ (see that folder's README): disks of
1 km, h = 0.2 m, N = 1 (so K_n = E h), e = 0.4, mu = 0.5, K_s = K_n, no tangential damping, on
a jittered hexagonal lattice at area fraction 0.79 in a box 44 lattice columns long; wind and
current drive the pack at about 0.4 m/s against the far wall, where it compacts and (in floedem)
yields plastically; dt = 0.982 s (T_bc/20 of the initial pack). Each size runs in a fresh
process; the first call compiles on a tiny pack, so the timing covers stepping only. Prints one
line per run and the process's peak memory.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import time

SIZES = {"5k": 115, "20k": 460, "80k": 1840, "320k": 7360}
"""Rows of the lattice per size; 44 columns along the flow, as in the LAMMPS deck."""
COLUMNS = 44
AREA_FRACTION = 0.79
DIAMETER = 1000.0
TIME_STEP = 0.982


def build(rows: int, search: str = "cells", elastic: bool = False):
    """The benchmark model: a hexagonal pack in a box, wind and current along +x."""
    import numpy as np

    from floedem import (
        ContactParameters,
        DragParameters,
        Model,
        ModelParameters,
        ParticleState,
        PlasticityParameters,
        UniformField,
        Walls,
    )

    spacing = DIAMETER * math.sqrt(math.pi / (2.0 * math.sqrt(3.0) * AREA_FRACTION))
    row_step = 0.5 * math.sqrt(3.0) * spacing
    x_lo, x_hi = -0.5 * spacing, (COLUMNS - 0.5) * spacing
    y_lo, y_hi = -0.5 * spacing, (rows - 1) * row_step + 0.5 * spacing
    xs, ys = [], []
    for k in range(rows):
        shift = 0.5 * spacing if k % 2 else 0.0
        x = np.arange(COLUMNS) * spacing + shift
        x = x[(x - 0.5 * DIAMETER >= x_lo) & (x + 0.5 * DIAMETER <= x_hi)]
        xs.append(x)
        ys.append(np.full(len(x), k * row_step))
    pos = np.column_stack([np.concatenate(xs), np.concatenate(ys)])
    rng = np.random.default_rng(4928459)
    pos += rng.uniform(-0.3, 0.3, pos.shape) * (spacing - DIAMETER)
    state = ParticleState.from_floes(pos, DIAMETER, 1.0, 0.2)
    params = ModelParameters(
        contact=ContactParameters(restitution=0.4, friction_coefficient=0.5),
        plasticity=PlasticityParameters(enabled=not elastic),
        drag=DragParameters(air_drag_coefficient=0.0015),
    )
    return Model(
        state,
        params,
        walls=Walls.box(x_lo, y_lo, x_hi, y_hi),
        wind=UniformField(10.0, 0.0),
        current=UniformField(0.2, 0.0),
        search=search,
        skin=0.1 * DIAMETER,
    )


def model_bytes(model) -> int:
    """Bytes held in the model's arrays (state, neighbour rows and springs, scratch, work)."""
    arrays = [
        *model.state_arrays(),
        *model.contacts.lists,
        *model.contacts.scratch,
        model.contacts.pair_values,  # the pair numbers live in the scratch rows
        model.contacts.reference,
        *model._work,
        model.coriolis,
        *model.forcing.samples.values(),
    ]
    return sum(a.nbytes for a in arrays)


def measure(
    size: str, steps: int, search: str, elastic: bool = False, pass_from: float | None = None
) -> dict:
    """Run one size in this process and return its figures; ``pass_from`` overrides
    ``Model.pair_pass_from`` (0: each pair once, inf: whole rows)."""
    import resource

    import numba

    build(4, search, elastic).step(10, TIME_STEP)  # compile (or load the cache) before timing
    baseline = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    model = build(SIZES[size], search, elastic)
    if pass_from is not None:
        model.pair_pass_from = pass_from
    n = model.state.size
    quarters = []
    rebuilds0 = model.contacts.rebuilds
    start = time.perf_counter()
    for _ in range(4):
        t0 = time.perf_counter()
        model.step(steps // 4, TIME_STEP)
        quarters.append(1e9 * (time.perf_counter() - t0) / (n * (steps // 4)))
    wall = time.perf_counter() - start
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
    return {
        "size": size,
        "particles": n,
        "steps": 4 * (steps // 4),
        "threads": numba.get_num_threads(),
        "search": search,
        "plasticity": not elastic,
        "seconds": wall,
        "ns_per_particle_step": 1e9 * wall / (n * 4 * (steps // 4)),
        "quarters_ns": [round(q, 1) for q in quarters],
        "contacts_per_particle": 2.0 * model.contact_count() / n,
        "rebuilds": model.contacts.rebuilds - rebuilds0,
        "array_bytes_per_particle": model_bytes(model) / n,
        "peak_rss_bytes_per_particle": peak / n,
        "baseline_rss_bytes": baseline,
        "added_rss_bytes_per_particle": (peak - baseline) / n,
        "shrunk_particles": int((model.state.diameter < DIAMETER).sum()),
        "pair_pass": model.pair_pass(),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", default=list(SIZES), choices=list(SIZES))
    parser.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--steps", type=int, default=12000)
    parser.add_argument(
        "--direct", action="store_true", help="also time the direct O(N^2) search (5k and 20k only)"
    )
    parser.add_argument(
        "--elastic", action="store_true", help="plasticity off: the elastic contacts LAMMPS has"
    )
    parser.add_argument(
        "--pass-from",
        type=float,
        default=None,
        help="touching pairs per particle from which each pair is computed once "
        "(Model.pair_pass_from; 0: always, inf: never, whole rows); default: the model's",
    )
    parser.add_argument(
        "--one", nargs=3, metavar=("SIZE", "STEPS", "SEARCH"), help=argparse.SUPPRESS
    )
    args = parser.parse_args()
    if args.one:
        print(json.dumps(measure(args.one[0], int(args.one[1]), args.one[2], args.elastic,
                                 args.pass_from)))  # fmt: skip
        return
    runs = [(s, t, "cells") for s in args.sizes for t in args.threads]
    if args.direct:
        runs += [(s, t, "direct") for s in args.sizes if s in ("5k", "20k") for t in args.threads]
    print(f"# machine: {os.cpu_count()} cores; workload: see the docstring of {__file__}")
    for size, threads, search in runs:
        env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
        out = subprocess.run(
            [sys.executable, __file__, "--one", size, str(args.steps), search]
            + (["--elastic"] if args.elastic else [])
            + ([] if args.pass_from is None else ["--pass-from", str(args.pass_from)]),
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        if out.returncode != 0:
            print(f"size={size} threads={threads} search={search} FAILED: {out.stderr[-500:]}")
            continue
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(
            f"floedem size={r['size']} N={r['particles']} threads={r['threads']} "
            f"search={r['search']} plasticity={r['plasticity']} steps={r['steps']} "
            f"seconds={r['seconds']:.2f} "
            f"ns_per_particle_step={r['ns_per_particle_step']:.1f} "
            f"quarters_ns={r['quarters_ns']} "
            f"contacts_per_particle={r['contacts_per_particle']:.2f} "
            f"rebuilds={r['rebuilds']} array_B_per_particle={r['array_bytes_per_particle']:.0f} "
            f"peak_rss_B_per_particle={r['peak_rss_bytes_per_particle']:.0f} "
            f"(interpreter and compiled code {r['baseline_rss_bytes'] / 2**20:.0f} MiB, "
            f"added by the run {r['added_rss_bytes_per_particle']:.0f} B) "
            f"shrunk={r['shrunk_particles']} pair_pass_at_end={r['pair_pass']}",
            flush=True,
        )


if __name__ == "__main__":
    main()

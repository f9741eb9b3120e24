"""What the particles' order in memory costs: the same run with its particles as built, shuffled,
and sorted by cell (row-major) or along a Morton curve.

    python benchmarks/ordering.py                                # pack 20k and 320k, channel
    python benchmarks/ordering.py --cases pack-320k --threads 1 --steps 400

The engine's loops index partners through the neighbour rows, so a particle's partners are read
from wherever they sit in the state arrays. Here each order is applied once, before the first
step (a permutation of every state array; the rows are rebuilt), and the same steps are timed
for each, interleaved by repetition so that a busy moment of the machine falls on all orders.
The locality of an order is the spread of |i - j| over the touching and near pairs of the rows
(median and 90th percentile, in particles). This measures how much a sort at rebuilds could
save before one is built; the ordering itself is not timed.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import subprocess
import sys
import time

ORDERS = ("built", "shuffled", "cells", "morton")


def morton_keys(ix, iy):
    """Interleaved bits of two non-negative integer arrays (16 bits each)."""
    import numpy as np

    def spread(v):
        v = v.astype(np.uint64) & np.uint64(0xFFFF)
        v = (v | (v << np.uint64(8))) & np.uint64(0x00FF00FF)
        v = (v | (v << np.uint64(4))) & np.uint64(0x0F0F0F0F)
        v = (v | (v << np.uint64(2))) & np.uint64(0x33333333)
        v = (v | (v << np.uint64(1))) & np.uint64(0x55555555)
        return v

    return spread(ix) | (spread(iy) << np.uint64(1))


def permutation(model, order: str, seed: int = 20261216):
    """The index order ``order`` of the model's particles (inactive ones last)."""
    import numpy as np

    s = model.state
    n = s.size
    if order == "built":
        return np.arange(n)
    rng = np.random.default_rng(seed)
    shuffled = rng.permutation(n)
    if order == "shuffled":
        return shuffled
    pos = s.position[shuffled]
    size = float(s.diameter.max()) + model.contacts.skin
    ix = np.floor((pos[:, 0] - pos[:, 0].min()) / size).astype(np.int64)
    iy = np.floor((pos[:, 1] - pos[:, 1].min()) / size).astype(np.int64)
    if order == "cells":
        key = iy * (ix.max() + 1) + ix
    elif order == "morton":
        key = morton_keys(ix, iy).astype(np.int64)
    else:
        raise ValueError(order)
    key = np.where(s.active[shuffled], key, np.iinfo(np.int64).max)
    return shuffled[np.argsort(key, kind="stable")]


def reorder(model, perm) -> None:
    """Permute every state array (and the per-particle Coriolis) in place, then rebuild."""
    s = model.state
    for name in (f.name for f in dataclasses.fields(s)):
        a = getattr(s, name)
        a[...] = a[perm]
    f = model.forcing.coriolis
    f[: len(perm)] = f[: len(perm)][perm]
    model.contacts.springs[...] = 0.0
    model.rebuild()


def locality(model) -> tuple[float, float]:
    """Median and 90th percentile of |i - j| over the rows' pairs."""
    import numpy as np

    partners, counts = model.contacts.partners, model.contacts.counts
    rows = np.repeat(np.arange(len(counts)), counts)
    mask = np.arange(partners.shape[1])[None, :] < counts[:, None]
    gaps = np.abs(partners[mask] - rows)
    if len(gaps) == 0:
        return 0.0, 0.0
    return float(np.median(gaps)), float(np.percentile(gaps, 90))


def build_case(case: str):
    """A model for ``case``: ``pack-SIZE`` (benchmarks/throughput.py) or a scenario, advanced
    ``warm`` steps so that the timed steps see the case's contacts."""
    if case.startswith("pack-"):
        sys.path.insert(0, os.path.dirname(__file__))
        import throughput

        return throughput.build(throughput.SIZES[case[5:]]), throughput.TIME_STEP
    from floedem.config import load_config

    scenario = load_config({"run": {"scenario": case}}, []).build()  # a model, no files
    return scenario.model, scenario.model.time_step_limits().automatic


def measure(case: str, steps: int, repeats: int, warm: int) -> list[str]:
    """Time ``steps`` steps of each order, ``repeats`` rounds interleaved; lines to print."""
    import numba
    import numpy as np

    models = {}
    for order in ORDERS:
        model, dt = build_case(case)
        if warm:
            model.step(warm, dt)
        reorder(model, permutation(model, order))
        models[order] = (model, dt)
    times = {order: [] for order in ORDERS}
    for _ in range(repeats):
        for order in ORDERS:
            model, dt = models[order]
            t0 = time.perf_counter()
            model.step(steps, dt)
            times[order].append(time.perf_counter() - t0)
    lines = []
    for order in ORDERS:
        model, _ = models[order]
        n = int(model.state.active.sum())
        best = min(times[order])
        med, p90 = locality(model)
        lines.append(
            f"case={case} threads={numba.get_num_threads()} order={order} particles={n} "
            f"steps={steps} ns_per_particle_step={1e9 * best / (n * steps):.1f} "
            f"(median {1e9 * float(np.median(times[order])) / (n * steps):.1f}) "
            f"pair_gap_median={med:.0f} pair_gap_p90={p90:.0f}"
        )
    return lines


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    p.add_argument("--cases", nargs="+", default=["pack-20k", "pack-320k", "channel"])
    p.add_argument("--threads", nargs="+", type=int, default=[1, 2])
    p.add_argument("--steps", type=int, default=0, help="steps per timing (default per case)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--one", nargs=4, metavar=("CASE", "STEPS", "REPEATS", "WARM"), help="internal")
    args = p.parse_args()
    if args.one:
        case, steps, repeats, warm = args.one
        print("\n".join(measure(case, int(steps), int(repeats), int(warm))), flush=True)
        return
    for case in args.cases:
        steps = args.steps or {"pack-320k": 200, "pack-80k": 800}.get(case, 2000)
        warm = 0 if case.startswith("pack-") else 20000
        for threads in args.threads:
            env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
            cmd = [sys.executable, __file__, "--one", case, str(steps), str(args.repeats)]
            cmd.append(str(warm))
            subprocess.run(cmd, env=env, check=True)


if __name__ == "__main__":
    main()

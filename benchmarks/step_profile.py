"""Where a time step's time goes: each pass of ``integrate.run_steps`` timed apart, per case.

    python benchmarks/step_profile.py                     # pack 5k, channel, bohai-example
    python benchmarks/step_profile.py --threads 1 --steps 2000 --repeat 5
    python benchmarks/step_profile.py --crossover         # 1 against 2 threads, 250-20k particles
    python benchmarks/step_profile.py --case channel --threads 1 --checkpoint channel.checkpoint.npz

The passes are called from Python one by one, in the order ``run_steps`` calls them, on the
same arrays: contacts (pair and wall forces, facets where used), advance (forcing, momentum,
plasticity, open boundaries), merge (crushed particles) and rebuild (neighbour and wall rows,
numbering their pairs). Each step the contacts are also computed from both sides of every pair
(``accumulate_contact_forces_by_rows``, the kernel the pair pass replaced) on copies of the
same arrays, timed apart and checked to give the same bits, so that the two are compared
step by step on the same VM minute.
The Python call between passes adds a few microseconds each, so the sum slightly exceeds a
``run_steps`` batch, which the last column gives for comparison. Cases start from a state the
run has reached (``--warm-days`` of simulated time), so that the pack is in contact.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time

CASES = ("pack-5k", "channel", "bohai-example")


def build_case(name: str, warm_days: float):
    """The model of a case, advanced ``warm_days`` (paper cases) from its start."""
    from floedem.config import load_config
    from floedem.units import DAY

    if name.startswith("pack"):
        sys.path.insert(0, os.path.dirname(__file__))
        from throughput import SIZES, TIME_STEP, build

        model = build(SIZES[name.split("-")[1]])
        model.step(3000, TIME_STEP, 0.0)  # compacted against the far wall
        return model, TIME_STEP, 3000 * TIME_STEP
    case = load_config({"run": {"scenario": name}}).build()
    model = case.model
    dt = case.dt or model.time_step_limits().automatic
    t = 0.0
    while t < warm_days * DAY:
        steps = min(20000, max(1, int((warm_days * DAY - t) / dt)))
        done = model.step(steps, dt, t)
        t += done * dt
        dt = case.dt or model.time_step_limits().automatic
    return model, dt, t


def from_checkpoint(path: str):
    """The model of a run's checkpoint (its state, rows and clock), and its automatic dt."""
    from floedem.output.checkpoint import restore
    from floedem.runner import config_from_checkpoint
    from floedem.simulation import Simulation

    config, data = config_from_checkpoint(path)
    case = config.build()
    sim = Simulation(case.model, dt=case.dt, stop_time=case.stop_time)
    restore(sim, data)
    model = case.model
    return model, case.dt or model.time_step_limits().automatic, sim.clock.time


def profile(model, dt: float, t0: float, steps: int) -> dict[str, float]:
    """Seconds in each pass over ``steps`` steps, and the same steps by run_steps."""
    import math

    import numpy as np

    from floedem.integrate import (
        accumulate_contact_forces_by_rows,
        advance_particles,
        contact_facets,
        contact_forces,
        merge_crushed,
        run_steps,
    )
    from floedem.neighbours import index_pairs, rebuild_lists

    c = model.contacts
    state = model.state_arrays()
    model.forcing.prepare(t0, model.state.position)  # the records of this window's time
    forcing = tuple(model.forcing.arrays())
    force, torque, shrink, crush, _ = model._work
    times = dict.fromkeys(("contacts", "advance", "merge", "rebuild", "by_rows"), 0.0)
    c.index()
    rebuilds = 0
    moved = 0
    for step in range(steps):
        if moved > 0:
            start = time.perf_counter()
            rebuild_lists(c.method_code, state[0], state[4], state[7], c.skin, model.segments,
                          model.vertices, c.lists, c.scratch, c.reference)  # fmt: skip
            index_pairs(c.lists[0], c.lists[1], c.pair_ids, c.pairs[2])
            times["rebuild"] += time.perf_counter() - start
            c.index()  # the buffer grows where needed (outside the timing)
            rebuilds += 1
        rows = tuple(a.copy() for a in c.lists)
        work = tuple(a.copy() for a in model._work)
        start = time.perf_counter()
        contact_facets(state, rows, model.segments, model.vertices, model.constants, work[4])
        accumulate_contact_forces_by_rows(*state, *rows, model.segments, model.vertices,
                                          model.constants, dt, *work)  # fmt: skip
        times["by_rows"] += time.perf_counter() - start
        start = time.perf_counter()
        crushing = contact_forces(state, c.lists, c.pairs, model.segments, model.vertices,
                                  model.constants, dt, model._work, True)  # fmt: skip
        times["contacts"] += time.perf_counter() - start
        same = all(np.array_equal(a, b) for a, b in zip(work[:4], model._work[:4], strict=True))
        if not (same and np.array_equal(rows[2], c.lists[2])):
            raise SystemExit(f"step {step}: the pair pass and the rows differ")
        start = time.perf_counter()
        moved = advance_particles(
            *state, *forcing, model.constants, force, torque, shrink, model.open_boundary_rows,
            c.reference, c.skin, dt, t0 + step * dt,
        )  # fmt: skip
        times["advance"] += time.perf_counter() - start
        if crushing > 0:
            start = time.perf_counter()
            merge_crushed(*state[1:8], crush, model.constants)
            times["merge"] += time.perf_counter() - start
    start = time.perf_counter()
    c.index()
    by_pairs = model.pair_pass()
    run_steps(
        steps, dt, state, forcing, model.constants, c.lists, c.scratch, c.pairs, by_pairs,
        c.reference,
        c.method_code, c.skin, model.segments, model.vertices, model.open_boundary_rows,
        model._work, t0 + steps * dt, math.inf, model._rates, model._thresholds, model.bonds.arrays,
    )  # fmt: skip
    times["run_steps"] = time.perf_counter() - start
    times["rebuilds"] = rebuilds
    times["by_pairs"] = float(by_pairs)
    times["particles"] = int(np.count_nonzero(model.state.active))
    times["contacts_per_particle"] = float(model.contact_count()) / max(times["particles"], 1)
    return times


def report(name: str, times: dict, steps: int) -> str:
    n = times["particles"]
    per = {k: 1e9 * times[k] / (steps * n) for k in ("contacts", "advance", "merge", "rebuild")}
    total = sum(per.values())
    by_rows = 1e9 * times["by_rows"] / (steps * n)
    batch = 1e9 * times["run_steps"] / (steps * n)
    shares = " | ".join(f"{per[k]:.1f} ({100 * per[k] / total:.0f}%)" for k in per)
    return (
        f"| {name} | {n:,} | {times['contacts_per_particle']:.2f} | {shares} | {total:.1f} | "
        f"{batch:.1f} | {times['rebuilds']} | {by_rows:.1f} |"
    )


def one(args) -> None:
    import numba

    numba.set_num_threads(args.threads)
    import numpy as np

    if args.checkpoint:
        model, dt, t0 = from_checkpoint(args.checkpoint)
    else:
        model, dt, t0 = build_case(args.case, args.warm_days)
    profile(model, dt, t0, 5)  # compile
    t = t0 + 5 * dt
    windows = []
    for _ in range(args.repeat):  # consecutive windows of the same run
        windows.append(profile(model, dt, t, args.steps))
        t += 2 * args.steps * dt  # the passes, then run_steps, each advanced the run
    label = f"{args.case}{' (checkpoint)' if args.checkpoint else ''}, {args.threads} thr"
    if args.repeat > 1:
        label += f", median of {args.repeat}"
    median = {k: float(np.median([w[k] for w in windows])) for k in windows[0]}
    median["rebuilds"] = int(median["rebuilds"])
    median["particles"] = int(median["particles"])
    print(report(label, median, args.steps), flush=True)


def crossover(args) -> None:
    """ns per particle-step of run_steps on the pack, 1 and 2 threads, by size."""
    sys.path.insert(0, os.path.dirname(__file__))
    import numba
    from throughput import TIME_STEP, build

    print("| rows | particles | 1 thread (ns) | 2 threads (ns) | 2 / 1 speed-up |")
    print("|---|---|---|---|---|")
    for rows in args.rows:
        cost = {}
        for threads in (1, 2):
            numba.set_num_threads(threads)
            model = build(rows)
            model.single_thread_below = 0  # the raw cost of the threads asked for
            model.step(10, TIME_STEP, 0.0)  # compile
            model.step(1500, TIME_STEP, 0.0)  # into contact
            start = time.perf_counter()
            model.step(args.steps, TIME_STEP, 0.0)
            cost[threads] = 1e9 * (time.perf_counter() - start) / (args.steps * model.state.size)
        print(
            f"| {rows} | {model.state.size:,} | {cost[1]:.1f} | {cost[2]:.1f} | "
            f"{cost[1] / cost[2]:.2f} |",
            flush=True,
        )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--case", choices=CASES)
    parser.add_argument("--threads", type=int, default=None)
    parser.add_argument("--steps", type=int, default=2000)
    parser.add_argument("--warm-days", type=float, default=1.0)
    parser.add_argument("--crossover", action="store_true")
    parser.add_argument(
        "--checkpoint",
        default=None,
        help="profile the state of a run's checkpoint instead (with --case naming it)",
    )
    parser.add_argument(
        "--repeat",
        type=int,
        default=1,
        help="median of this many consecutive windows (the VM "
        "varies by tens of percent from one minute to the next)",
    )
    parser.add_argument("--rows", type=int, nargs="*", default=[6, 12, 23, 46, 115, 460])
    args = parser.parse_args()
    if args.crossover:
        crossover(args)
        return
    if args.case is not None:
        one(args)
        return
    print("| case, threads | particles | contacts per particle | contacts ns (%) | advance ns (%) "
          "| merge ns (%) | rebuild ns (%) | sum ns | run_steps ns | rebuilds "
          "| contacts by rows ns |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for threads in (1, 2) if args.threads is None else (args.threads,):
        for case in CASES:
            env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
            command = [sys.executable, __file__, "--case", case, "--threads", str(threads),
                       "--steps", str(args.steps), "--warm-days", str(args.warm_days),
                       "--repeat", str(args.repeat)]  # fmt: skip
            subprocess.run(command, env=env, check=True)


if __name__ == "__main__":
    main()

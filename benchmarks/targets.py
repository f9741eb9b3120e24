"""The performance targets in one run: every figure they need, measured back to back, then a
table of each target against what this run measured.

    python benchmarks/targets.py                 # everything: about 35 min on 2 cores
    python benchmarks/targets.py --skip-long     # without the channel's 11.9 d (about 15 min)
    python benchmarks/targets.py --sizes 5k 20k  # a smaller LAMMPS table

What it runs, each in a fresh process, in this order:

- ``floedem run channel --days 1`` and ``floedem run bohai-example`` (3 d) on ``--workers``
  threads, each writing into a temporary folder;
- the pack against LAMMPS (``lammps_compare.py``'s runs: floedem elastic and plastic, LAMMPS on
  the same deck) at each of ``--sizes`` on 1 and on ``--workers`` workers;
- peak memory of the plastic pack at 320k particles on one thread (``throughput.py``'s run);
- ``floedem run channel`` (the default preset, 11.9 d, automatic dt) on ``--workers`` threads.

The targets (thresholds below) are those of the performance issue: the pack elastic at most
``LAMMPS_RATIO`` of LAMMPS at every size on 1 and 2 workers; the paper's channel and
bohai-example within ``CASE_RATIO`` of the pack's ns per particle-step (the 5k pack, elastic and
plastic, on the same workers); ``--workers`` workers at least ``SPEED_UP`` times one at 20k and
more; peak memory under ``MEMORY_BYTES`` per particle at 320k; the channel's 11.9 d under
``CHANNEL_MINUTES``. A run on a VM varies by 10-30%: compare figures from one run only.
"""

from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from lammps_compare import WORK, lammps_binary, run_floedem, run_lammps  # noqa: E402
from throughput import SIZES  # noqa: E402

LAMMPS_RATIO = 0.5
"""floedem's elastic pack at most this fraction of LAMMPS's ns per particle-step."""
CASE_RATIO = 1.3
"""The paper's cases at most this many times the pack's ns per particle-step."""
SPEED_UP = 1.8
"""Two workers at least this many times as fast as one, from ``SPEED_UP_FROM`` particles."""
SPEED_UP_FROM = 20_000
MEMORY_BYTES = 1024
"""Peak memory per particle at 320k particles (B)."""
CHANNEL_MINUTES = 10.0
"""The channel's 11.9 d (default preset) on ``--workers`` threads (min)."""
PACK_STEPS = 4000
"""Steps of each pack run (the drift and the start of the compaction)."""
MEMORY_STEPS = 2000

RUN_LINE = re.compile(r"in ([\d.]+) s \(([\d.]+) ns per particle-step")
"""What ``floedem run --quiet`` prints at the end: wall seconds and ns per particle-step."""


def run_case(
    case: str, threads: int, folder: Path, days: float | None = None
) -> tuple[float, float]:
    """(seconds, ns per particle-step) of ``floedem run CASE`` on ``threads`` threads."""
    cmd = [sys.executable, "-m", "floedem.cli", "run", case, "--quiet"]
    cmd += ["--out", str(folder / f"{case}-{days or 'full'}.nc")]
    if days is not None:
        cmd += ["--days", str(days)]
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
    done = subprocess.run(cmd, env=env, capture_output=True, text=True, check=False)
    found = RUN_LINE.search(done.stdout + done.stderr)
    if done.returncode != 0 or found is None:
        raise SystemExit(f"floedem run {case} failed:\n{done.stdout[-800:]}{done.stderr[-800:]}")
    return float(found.group(1)), float(found.group(2))


def verdict(met: bool) -> str:
    return "met" if met else "**not met**"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--sizes", nargs="+", default=["5k", "20k", "80k", "320k"], choices=list(SIZES)
    )
    parser.add_argument("--workers", type=int, default=2, help="the second worker count (threads)")
    parser.add_argument("--skip-long", action="store_true", help="leave out the 11.9 d channel")
    args = parser.parse_args()
    if "5k" not in args.sizes:
        raise SystemExit("--sizes must include 5k: the paper's cases are compared with the 5k pack")
    workers = (1, args.workers)
    rows: list[str] = []

    def say(line: str) -> None:
        print(line, flush=True)

    with tempfile.TemporaryDirectory(prefix="floedem-targets-") as tmp:
        folder = Path(tmp)
        cases = {
            "channel, 1 d": run_case("channel", args.workers, folder, days=1.0),
            "bohai-example, 3 d": run_case("bohai-example", args.workers, folder),
        }
        for name, (seconds, ns) in cases.items():
            say(
                f"# {name}, {args.workers} threads: {ns:.1f} ns per particle-step ({seconds:.1f} s)"
            )
        WORK.mkdir(parents=True, exist_ok=True)
        binaries = lammps_binary()
        pack: dict[tuple[str, int], dict] = {}
        for size in args.sizes:
            for w in workers:
                elastic = run_floedem(size, w, PACK_STEPS, True)
                plastic = run_floedem(size, w, PACK_STEPS, False)
                theirs = run_lammps(*binaries, size, w, PACK_STEPS) if binaries else None
                pack[size, w] = {
                    "elastic": elastic["ns_per_particle_step"],
                    "plastic": plastic["ns_per_particle_step"],
                    "lammps": theirs["ns"] if theirs else None,
                    "particles": elastic["particles"],
                }
                p = pack[size, w]
                lmp = f"{p['lammps']:.1f}" if p["lammps"] else "-"
                say(f"# pack {size}, {w} workers: elastic {p['elastic']:.1f}, plastic "
                    f"{p['plastic']:.1f}, LAMMPS {lmp} ns")  # fmt: skip
        memory = run_floedem("320k", 1, MEMORY_STEPS, False)["peak_rss_bytes_per_particle"]
        say(f"# peak memory at 320k, 1 thread: {memory:.0f} B per particle")
        channel = None
        if not args.skip_long:
            channel = run_case("channel", args.workers, folder)
            say(
                f"# channel, 11.9 d, {args.workers} threads: {channel[0]:.1f} s, "
                f"{channel[1]:.1f} ns"
            )

    rows.append("| target | measured | |")
    rows.append("|---|---|---|")
    ratios = [
        (size, w, pack[size, w]["elastic"] / pack[size, w]["lammps"])
        for size in args.sizes
        for w in workers
        if pack[size, w]["lammps"]
    ]
    if ratios:
        text = ", ".join(f"{s}/{w}: {r:.2f}" for s, w, r in ratios)
        met = all(r <= LAMMPS_RATIO for _, _, r in ratios)
        rows.append(
            f"| pack elastic <= {LAMMPS_RATIO} of LAMMPS (size/workers) | {text} | {verdict(met)} |"
        )
    else:
        rows.append("| pack elastic against LAMMPS | LAMMPS not run | - |")
    small = pack["5k", args.workers]
    for name, (_, ns) in cases.items():
        low, high = (
            ns / max(small["elastic"], small["plastic"]),
            ns / min(small["elastic"], small["plastic"]),
        )
        rows.append(
            f"| {name} within {CASE_RATIO}x of the 5k pack, {args.workers} workers | {ns:.1f} ns: "
            f"{low:.2f}-{high:.2f}x | {verdict(high <= CASE_RATIO)} |"
        )
    for size in args.sizes:
        if pack[size, 1]["particles"] < SPEED_UP_FROM:
            continue
        one, two = pack[size, 1], pack[size, args.workers]
        e, p = one["elastic"] / two["elastic"], one["plastic"] / two["plastic"]
        rows.append(
            f"| {args.workers} workers >= {SPEED_UP}x one, {size} | elastic {e:.2f}x, plastic "
            f"{p:.2f}x | {verdict(min(e, p) >= SPEED_UP)} |"
        )
    rows.append(
        f"| peak memory < {MEMORY_BYTES} B per particle at 320k | {memory:.0f} B | "
        f"{verdict(memory < MEMORY_BYTES)} |"
    )
    if channel is not None:
        minutes = channel[0] / 60.0
        rows.append(
            f"| channel 11.9 d under {CHANNEL_MINUTES:g} min, {args.workers} threads | "
            f"{minutes:.1f} min ({channel[1]:.1f} ns) | {verdict(minutes < CHANNEL_MINUTES)} |"
        )
    print("\n".join(rows))


if __name__ == "__main__":
    main()

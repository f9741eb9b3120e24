"""floedem against LAMMPS on the same compacting pack, side by side in one run.

    python benchmarks/lammps_compare.py                     # 5k, 20k, 80k; 1 and 2 ranks/threads
    python benchmarks/lammps_compare.py --sizes 5k --steps 4000

LAMMPS (``lammps[mpi]`` from PyPI, with MPICH) is installed into its own virtual environment
under $FLOEDEM_BENCH_WORK (default: ~/.cache/floedem-bench); where it cannot be installed the
LAMMPS half is skipped with a message. The deck is benchmarks/lammps/in.compaction. LAMMPS with
2 MPI ranks is compared with floedem on 2 threads. floedem runs twice: elastic (plasticity off,
the physics LAMMPS has; the pack jams with about 3.4 contacts per particle) and plastic (the
model's own law; yielding particles shrink, so far fewer stay in contact). Prints one line per
size and worker count with the ratios floedem / LAMMPS of ns per particle-step (below 1:
floedem is faster).
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
import venv
from pathlib import Path

HERE = Path(__file__).parent
DECK = HERE / "lammps" / "in.compaction"
LAMMPS_SPEC = "lammps[mpi]==2025.7.22.4.0"
WORK = Path(os.environ.get("FLOEDEM_BENCH_WORK", Path.home() / ".cache" / "floedem-bench"))
sys.path.insert(0, str(HERE))
from throughput import SIZES  # noqa: E402


def lammps_binary() -> tuple[Path, Path] | None:
    """(lmp, mpiexec) from a virtual environment of their own, installing it if needed."""
    env_dir = WORK / "lammps-venv"
    python = env_dir / "bin" / "python"
    if not python.exists():
        venv.create(env_dir, with_pip=True)
    check = subprocess.run([str(python), "-c", "import lammps"], capture_output=True)
    if check.returncode != 0:
        print(f"# installing {LAMMPS_SPEC} into {env_dir}", flush=True)
        done = subprocess.run(
            [str(python), "-m", "pip", "install", "-q", LAMMPS_SPEC], capture_output=True, text=True
        )
        if done.returncode != 0:
            print(f"# LAMMPS skipped: it could not be installed ({done.stderr.strip()[-300:]})")
            return None
    found = subprocess.run(
        [
            str(python),
            "-c",
            "import lammps, os; print(os.path.join(os.path.dirname(lammps.__file__), 'lmp'))",
        ],
        capture_output=True,
        text=True,
    )
    lmp = Path(found.stdout.strip())
    mpiexec = env_dir / "bin" / "mpiexec.hydra"
    if found.returncode != 0 or not lmp.exists():
        print("# LAMMPS skipped: the installed package has no lmp binary")
        return None
    return lmp, mpiexec


def run_lammps(lmp: Path, mpiexec: Path, size: str, ranks: int, steps: int) -> dict | None:
    env = {
        **os.environ,
        "LD_LIBRARY_PATH": str(WORK / "lammps-venv" / "lib"),
        "OMP_NUM_THREADS": "1",
    }
    cmd = [
        str(lmp),
        "-in",
        str(DECK),
        "-log",
        "none",
        "-var",
        "rows",
        str(SIZES[size]),
        "-var",
        "nsteps",
        str(steps),
    ]
    if ranks > 1:
        cmd = [str(mpiexec), "-n", str(ranks), "-bind-to", "core", *cmd]
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, cwd=WORK)
    if out.returncode != 0:
        print(f"lammps size={size} ranks={ranks} FAILED: {out.stdout[-300:]}{out.stderr[-300:]}")
        return None
    loops = re.findall(
        r"Loop time of ([\d.eE+-]+) on \d+ procs for (\d+) steps with (\d+) atoms", out.stdout
    )
    seconds = sum(float(t) for t, s, _ in loops if int(s) > 0)
    nsteps = sum(int(s) for _, s, _ in loops)
    atoms = int(loops[-1][2])
    return {"seconds": seconds, "ns": 1e9 * seconds / (atoms * nsteps), "atoms": atoms}


def run_floedem(size: str, threads: int, steps: int, elastic: bool) -> dict:
    env = {**os.environ, "NUMBA_NUM_THREADS": str(threads)}
    cmd = [sys.executable, str(HERE / "throughput.py"), "--one", size, str(steps), "cells"]
    if elastic:
        cmd.append("--elastic")
    out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", nargs="+", default=["5k", "20k", "80k"], choices=list(SIZES))
    parser.add_argument("--workers", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--steps", type=int, default=12000)
    args = parser.parse_args()
    WORK.mkdir(parents=True, exist_ok=True)
    binaries = lammps_binary()
    print(f"# {os.cpu_count()} cores; deck {DECK.name}; {args.steps} steps per run")
    for size in args.sizes:
        for workers in args.workers:
            elastic = run_floedem(size, workers, args.steps, True)
            plastic = run_floedem(size, workers, args.steps, False)
            line = (
                f"size={size} N={elastic['particles']} workers={workers} "
                f"floedem_elastic_ns={elastic['ns_per_particle_step']:.1f} "
                f"(contacts/particle {elastic['contacts_per_particle']:.2f}) "
                f"floedem_plastic_ns={plastic['ns_per_particle_step']:.1f} "
                f"(contacts/particle {plastic['contacts_per_particle']:.2f})"
            )
            if binaries is not None:
                theirs = run_lammps(*binaries, size, workers, args.steps)
                if theirs is not None:
                    line += (
                        f" lammps_ns={theirs['ns']:.1f} (N={theirs['atoms']}) ratio_elastic="
                        f"{elastic['ns_per_particle_step'] / theirs['ns']:.2f} ratio_plastic="
                        f"{plastic['ns_per_particle_step'] / theirs['ns']:.2f}"
                    )
            print(line, flush=True)


if __name__ == "__main__":
    main()

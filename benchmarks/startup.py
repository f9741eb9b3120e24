"""Start-up time of ``floedem run``: how long a second run takes before it is stepping.

    python benchmarks/startup.py                  # vortex and channel, 3 runs each

Each run is a fresh process of ``floedem run SCENARIO --days D`` with a few hundred steps, so
its wall time is start-up (imports, loading the compiled kernels from numba's cache, building
the scenario, opening the output) plus a short stepping time that the run's closing line
reports. Start-up = wall time - that stepping time. The first run may compile (its time is
printed, not counted); the next ones load the cache.
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

CASES = {"vortex": 0.01, "channel": 0.002}
"""Scenario and days simulated (a few hundred steps each)."""

STEPPING = re.compile(r"steps to t = .* in ([0-9.]+) s")


def one_run(scenario: str, days: float, folder: Path) -> tuple[float, float]:
    """Wall time of one run and the stepping time its closing line reports (s)."""
    out = folder / f"{scenario}.nc"
    command = [sys.executable, "-m", "floedem.cli", "run", scenario, "--days", str(days)]
    command += ["--out", str(out), "--quiet", "--overwrite"]
    start = time.perf_counter()
    result = subprocess.run(command, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - start
    if result.returncode != 0:
        raise SystemExit(f"{scenario}: floedem run failed:\n{result.stderr[-2000:]}")
    match = STEPPING.search(result.stdout + result.stderr)
    stepping = float(match.group(1)) if match else float("nan")
    return wall, stepping


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for scenario, days in CASES.items():
            first, _ = one_run(scenario, days, folder)
            print(f"{scenario}: first run {first:.2f} s (may include compiling)", flush=True)
            for k in range(args.repeats):
                wall, stepping = one_run(scenario, days, folder)
                print(
                    f"{scenario}: run {k + 2}: wall {wall:.2f} s, stepping {stepping:.2f} s, "
                    f"start-up {wall - stepping:.2f} s",
                    flush=True,
                )


if __name__ == "__main__":
    main()

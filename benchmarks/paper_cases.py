"""End-to-end wall time of the paper's two cases, at the paper's time step and the automatic one.

    python benchmarks/paper_cases.py                          # all four runs (about 30 minutes)
    python benchmarks/paper_cases.py --cases vortex           # vortex only (under a minute)
    python benchmarks/paper_cases.py --cases channel --dt paper
    python benchmarks/paper_cases.py --cases channel --dt auto --presets table1 ca-0.0015

Each run is what ``floedem run CASE --dt paper|auto`` does: the scenario's configuration is
built, snapshots are written to NetCDF at the scenario's output interval (into a temporary
folder) and the whole span is run; the wall time counts building, stepping and writing, not
the interpreter's start-up (``benchmarks/startup.py`` measures that). A run that stops with an
error (the channel at the paper's 1.83 s becomes unstable as the ice ridges) reports how far
it got and why.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numba

from floedem.config import load_config, toml_string
from floedem.errors import FloedemError
from floedem.runner import build_simulation
from floedem.units import DAY


def one_run(case: str, dt: str, days: float | None, folder: Path, preset: str | None = None) -> str:
    """Run one case; a line with its wall time, steps, ns per particle-step and end time."""
    name = f"{case}-{preset}-{dt}" if preset else f"{case}-{dt}"
    overrides = [f'time.time_step="{dt}"', f"output.path={toml_string(folder / f'{name}.nc')}"]
    overrides.append("output.overwrite=true")  # a benchmark writes its files afresh
    if preset:
        overrides.append(f'run.preset="{preset}"')
    if days is not None:
        overrides.append(f"time.days={days!r}")
    start = time.perf_counter()
    config = load_config({"run": {"scenario": case}}, overrides)
    sim, scenario = build_simulation(config)
    error = ""
    try:
        stats = sim.run()
    except FloedemError as exc:
        stats = sim.statistics
        error = f" stopped: {type(exc).__name__}: {exc}"
    wall = time.perf_counter() - start
    ns = stats.ns_per_particle_step
    return (
        f"case={case} preset={preset or '-'} dt={dt} particles={scenario.model.state.size} "
        f"threads={numba.get_num_threads()} target_days={scenario.stop_time / DAY:.2f} "
        f"reached_days={sim.clock.time / DAY:.3f} steps={stats.steps} "
        f"dt_range={stats.dt_min:.4g}-{stats.dt_max:.4g} wall_s={wall:.1f} "
        f"ns_per_particle_step={ns:.1f} "
        f"batches_cut_for_stiffening={stats.extra.get('stiffened_batches', 0)}{error}"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cases", nargs="+", choices=["vortex", "channel"], default=None)
    parser.add_argument("--dt", nargs="+", choices=["paper", "auto"], default=["paper", "auto"])
    parser.add_argument("--days", type=float, default=None, help="days (default: the case's)")
    parser.add_argument(
        "--presets", nargs="+", default=[None], help="channel presets (default: table1)"
    )
    args = parser.parse_args()
    cores = numba.config.NUMBA_NUM_THREADS
    print(f"# {cores} cores, {numba.get_num_threads()} threads", flush=True)
    with tempfile.TemporaryDirectory() as tmp:
        for case in args.cases or ["vortex", "channel"]:
            for preset in args.presets if case == "channel" else [None]:
                for dt in args.dt:
                    print(one_run(case, dt, args.days, Path(tmp), preset), flush=True)


if __name__ == "__main__":
    main()

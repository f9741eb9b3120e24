"""Run the full validation cases and write their output to validation/output/ (hours of CPU).

    python validation/run_cases.py                 # every case
    python validation/run_cases.py channel-table1  # one case (names below)

Each run writes NetCDF snapshots and appends its wall time to validation/output/runs.json,
which ``validation/report.py`` reads to write REPORT.md.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numba

from floedem.io.netcdf import NetCDFWriter
from floedem.scenarios import channel, jam, vortex
from floedem.scenarios.common import DAY
from floedem.simulation import Simulation, TimeInterval

OUTPUT = Path(__file__).parent / "output"

CASES = {
    # the paper's time steps: 1.83 s (channel) and 6 s (vortex)
    "channel-table1": lambda: channel(preset="table1", dt="paper", output_interval=0.05 * DAY),
    "channel-ca-0.0015": lambda: channel(preset="ca-0.0015", dt="paper",
                                         output_interval=0.05 * DAY),
    "vortex": lambda: vortex(dt="paper", output_interval=0.1 * DAY),
    "jam-frictionless": lambda: jam(width=8e3, loose_length=57e3, days=3.0, lattice="hexagonal",
                                    jitter=20.0, bank_friction=0.0),
    "jam-friction": lambda: jam(width=4e3, loose_length=150e3, days=6.0, lattice="hexagonal",
                                jitter=20.0, bank_friction=None, output_interval=0.25 * DAY),
}


def run(name: str) -> dict:
    case = CASES[name]()
    OUTPUT.mkdir(exist_ok=True)
    path = OUTPUT / f"{name}.nc"
    sim = Simulation(case.model, dt=case.dt, stop_time=case.stop_time)
    sim.add_writer(NetCDFWriter(path, {**case.metadata, "case": name}),
                   TimeInterval(case.output_interval))
    start = time.perf_counter()
    stats = sim.run()
    record = {
        "case": name,
        "wall_seconds": time.perf_counter() - start,
        "steps": stats.steps,
        "particles": case.model.state.size,
        "threads": numba.get_num_threads(),
        "ns_per_particle_step": 1e9 * stats.wall_seconds / max(stats.particle_steps, 1),
        "dt_min": stats.dt_min,
        "dt_max": stats.dt_max,
    }
    log = OUTPUT / "runs.json"
    runs = json.loads(log.read_text()) if log.exists() else {}
    runs[name] = record
    log.write_text(json.dumps(runs, indent=2))
    print(json.dumps(record), flush=True)
    return record


if __name__ == "__main__":
    for name in sys.argv[1:] or list(CASES):
        run(name)

"""Run the full validation cases and write their output to validation/output/ (hours of CPU).

    python validation/run_cases.py                 # every case
    python validation/run_cases.py channel-table1  # one case (names below)

Each run writes NetCDF snapshots and a record of its wall time to validation/output/NAME.run.json,
which ``validation/report.py`` reads to write REPORT.md. Cases can run side by side in separate
processes (e.g. one thread each: NUMBA_NUM_THREADS=1).
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import netCDF4
import numba
import numpy as np

from floedem.errors import FloedemError
from floedem.io.netcdf import NetCDFWriter
from floedem.scenarios import channel, jam, vortex
from floedem.scenarios.common import DAY
from floedem.scenarios.jam import measure_jam
from floedem.simulation import Simulation, TimeInterval

OUTPUT = Path(__file__).parent / "output"

CASES = {
    # The channel runs use the automatic T_bc/20: with the paper's 1.83 s both presets ridge at
    # the boom until 1.83 s is above the stability limit (the "-paper-dt" cases, which stop with
    # a StabilityError; report.py reports how far they got).
    "channel-table1": lambda: channel(preset="table1", output_interval=0.05 * DAY),
    "channel-ca-0.0015": lambda: channel(preset="ca-0.0015", output_interval=0.05 * DAY),
    "channel-table1-paper-dt": lambda: channel(
        preset="table1", dt="paper", output_interval=0.05 * DAY
    ),
    "channel-ca-0.0015-paper-dt": lambda: channel(
        preset="ca-0.0015", dt="paper", output_interval=0.05 * DAY
    ),
    "vortex": lambda: vortex(dt="paper", output_interval=0.1 * DAY),
    "jam-frictionless": lambda: jam(
        width=8e3, loose_length=57e3, days=3.0, lattice="hexagonal", jitter=20.0, bank_friction=0.0
    ),
    "jam-friction": lambda: jam(
        width=4e3,
        loose_length=150e3,
        days=6.0,
        lattice="hexagonal",
        jitter=20.0,
        bank_friction=None,
        output_interval=0.25 * DAY,
    ),
}


def run(name: str) -> dict:
    case = CASES[name]()
    OUTPUT.mkdir(exist_ok=True)
    path = OUTPUT / f"{name}.nc"
    sim = Simulation(case.model, dt=case.dt, stop_time=case.stop_time)
    sim.add_writer(
        NetCDFWriter(path, {**case.metadata, "case": name}), TimeInterval(case.output_interval)
    )
    start = time.perf_counter()
    error = None
    try:
        stats = sim.run()
    except FloedemError as exc:  # keep going with the other cases; the output so far is kept
        stats = sim.statistics
        error = str(exc)
    if name.startswith("jam"):
        # the lateral stress ratio needs the live contacts (springs), so measure now
        measured = measure_jam(case.model, case.metadata["width_m"])
        with netCDF4.Dataset(path, "a") as ds:
            ds.jam_measurement = json.dumps(
                {k: np.asarray(v).tolist() for k, v in measured.items()}
            )
    record = {
        "case": name,
        "wall_seconds": time.perf_counter() - start,
        "steps": stats.steps,
        "particles": case.model.state.size,
        "threads": numba.get_num_threads(),
        "ns_per_particle_step": stats.ns_per_particle_step,
        "dt_min": stats.dt_min,
        "dt_max": stats.dt_max,
        "simulated_days": sim.clock.time / DAY,
        "error": error,
    }
    (OUTPUT / f"{name}.run.json").write_text(json.dumps(record, indent=2))
    print(json.dumps(record), flush=True)
    return record


if __name__ == "__main__":
    for name in sys.argv[1:] or [c for c in CASES if not c.endswith("paper-dt")]:
        run(name)

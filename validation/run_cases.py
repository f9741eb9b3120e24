"""Run the full validation cases and write their output to validation/output/ (hours of CPU).

    python validation/run_cases.py                 # every case
    python validation/run_cases.py channel-table1  # one case (names below)
    python validation/run_cases.py ridging-cell    # validation/ridging.py with one reading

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

from floedem.analysis.jam_theory import measure_jam
from floedem.config import load_config, toml_string
from floedem.errors import FloedemError
from floedem.runner import build_simulation
from floedem.units import DAY

OUTPUT = Path(__file__).parent / "output"

READINGS = {
    # name suffix: PlasticityParameters fields (docs/model.md Sec. 4.1)
    "": {},
    "-paper-literal": {"reading": "paper-literal"},
    "-facet": {"contact_length": "facet"},
    "-cell": {"contact_length": "cell"},
}
"""The plasticity readings the jam and ridging checks are run with (default first)."""


def _settings(plasticity: dict) -> list[str]:
    return [f"plasticity.{k}={json.dumps(v)}" for k, v in plasticity.items()]


JAM = ['domain.lattice="hexagonal"', "domain.jitter=20.0"]
JAM_FRICTIONLESS = [*JAM, "domain.width=8e3", "domain.loose_length=57e3", "time.days=3.0"]

CASES: dict[str, tuple[str, list[str]]] = {
    # name: (scenario, --set overrides), run as `floedem run` would (runner.build_simulation).
    # The channel runs use the automatic T_bc/20: with the paper's 1.83 s both presets ridge at
    # the boom until 1.83 s is above the stability limit (the "-paper-dt" cases, which stop with
    # a StabilityError; report.py reports how far they got).
    **{
        f"channel-{preset}{suffix}": (
            "channel",
            [f'run.preset="{preset}"', "output.interval_hours=1.2", *dt],
        )
        for preset in ("table1", "ca-0.0015")
        for suffix, dt in (("", []), ("-paper-dt", ['time.time_step="paper"']))
    },
    "vortex": ("vortex", ['time.time_step="paper"', "output.interval_hours=2.4"]),
    **{
        f"jam-frictionless{suffix}": ("jam", [*JAM_FRICTIONLESS, *_settings(plasticity)])
        for suffix, plasticity in READINGS.items()
    },
    "bohai-winter": ("bohai-winter", ["output.interval_hours=6.0"]),
    "bohai-winter-bonds": ("bohai-winter", ["time.days=10.0", "output.interval_hours=6.0"]),
    "landfast": ("landfast", []),
    "landfast-head": ("landfast", ['domain.anchored="head"', "domain.thickness_spread=0.0"]),
    "jam-friction": (
        "jam",
        [
            *JAM,
            "domain.width=4e3",
            "domain.loose_length=150e3",
            "time.days=6.0",
            "output.interval_hours=6.0",
            "contact.wall_friction_coefficient=0.5",  # the banks as rough as the ice
        ],
    ),
}


RIDGING = {f"ridging{suffix}": plasticity for suffix, plasticity in READINGS.items()}
"""validation/ridging.py's setups with each reading; report.py prints their tables."""


def _plain(value):
    """A numpy scalar as the Python number JSON can write."""
    return value.item() if hasattr(value, "item") else value


def run_ridging(name: str) -> dict:
    """All setups of validation/ridging.py with one reading: NAME.md (its table) and
    NAME.run.json."""
    import ridging  # validation/ridging.py, beside this script

    parameters = ridging.ridging_parameters(**RIDGING[name])
    start = time.perf_counter()
    results = [ridging.run_setup(setup, parameters) for setup in ridging.SETUPS]
    OUTPUT.mkdir(exist_ok=True)
    (OUTPUT / f"{name}.md").write_text(ridging.markdown_section(results, parameters, False))
    keys = ("setup", "particles", "initial_particles", "ratio_max", "steps", "dt_min")
    keys += ("mass_drift", "wrong_side", "wall_row_h_mean", "h_c_wall_force", "steady")
    summary = {
        "plasticity": parameters.plasticity.model_dump(),
        "setups": [{k: _plain(r[k]) for k in keys} for r in results],
    }
    (OUTPUT / f"{name}.json").write_text(json.dumps(summary, indent=2))
    record = {
        "case": name,
        "wall_seconds": time.perf_counter() - start,
        "steps": sum(r["steps"] for r in results),
        "particles": sum(r["initial_particles"] for r in results),
        "threads": numba.get_num_threads(),
        "ns_per_particle_step": float("nan"),
        "dt_min": min(r["dt_min"] for r in results),
        "dt_max": float("nan"),
        "simulated_days": sum(r["simulated_hours"] for r in results) / 24.0,
        "error": None,
    }
    (OUTPUT / f"{name}.run.json").write_text(json.dumps(record, indent=2))
    print(json.dumps(record), flush=True)
    return record


def run(name: str) -> dict:
    if name in RIDGING:
        return run_ridging(name)
    scenario, settings = CASES[name]
    OUTPUT.mkdir(exist_ok=True)
    path = OUTPUT / f"{name}.nc"
    config = load_config(
        {"run": {"scenario": scenario}},
        [*settings, f"output.path={toml_string(path)}", "output.overwrite=true"],
    )
    sim, case = build_simulation(config, {"case": name})
    start = time.perf_counter()
    error = None
    try:
        stats = sim.run()
    except FloedemError as exc:  # keep going with the other cases; the output so far is kept
        stats = sim.statistics
        error = str(exc)
    if name.startswith("jam"):
        # the lateral stress ratio needs the live contacts (springs), so measure now
        measured = measure_jam(case.model, config.domain.width)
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
    names = sys.argv[1:] or [c for c in CASES if not c.endswith("paper-dt")] + list(RIDGING)
    unknown = sorted(set(names) - set(CASES) - set(RIDGING))
    if unknown:
        sys.exit(f"unknown case(s) {unknown}; known: {sorted(CASES) + sorted(RIDGING)}")
    for name in names:
        run(name)

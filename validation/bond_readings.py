"""Two readings of a bonded pair in compression (docs/model.md, Sec. 13.6): does ridging break a
bond (``bonds.ridging_breaks = true``, the default) or only its strengths?

    python validation/bond_readings.py            # prints the markdown table

A bonded cover (the jam case's channel, every pair and the banks frozen at the start, h = 0.5 m)
driven by a 0.3 m/s current and a 20 m/s wind (C_a = 0.0015) against the boom for 2 days, once
with each reading. The table
gives what broke, how far the ridging reached and how thick the ice at the boom became.
"""

from __future__ import annotations

import time

import numpy as np

from floedem.config import load_config
from floedem.runner import build_simulation

DAYS = 2.0
SETTINGS = [
    "refreezing.enabled=true",
    "refreezing.initial=true",
    "refreezing.form=false",
    "refreezing.grow=false",
    f"time.days={DAYS}",
    "output.checkpoint_interval_hours=1000.0",
    "output.overwrite=true",
    "forcing.wind_speed=20.0",
    "drag.air_drag_coefficient=0.0015",
]


def run(ridging_breaks: bool, folder: str) -> dict:
    overrides = [*SETTINGS, f"bonds.ridging_breaks={str(ridging_breaks).lower()}"]
    overrides.append(f'output.path="{folder}/jam-{ridging_breaks}.nc"')
    config = load_config({"run": {"scenario": "jam"}}, overrides)
    start = time.perf_counter()
    sim, case = build_simulation(config)
    sim.run()
    model = case.model
    s = model.state
    table = model.bonds
    table.compact()
    a = s.active
    d0 = config.domain.diameter
    ridged = a & (s.diameter < d0 * (1 - 1e-9))
    x = s.position[:, 0]
    boom = a & (x > -2.0 * d0)
    return {
        "reading": "ridging breaks the bond" if ridging_breaks else "only the strengths",
        "broken": dict(table.broken),
        "intact": table.count(),
        "formed": table.formed,
        "ridged": int(ridged.sum()),
        "ridged_reach_km": float(-x[ridged].min() / 1e3) if ridged.any() else 0.0,
        "boom_thickness": float(np.mean(s.thickness[boom] * s.concentration[boom])),
        "max_thickness": float(s.thickness[a].max()),
        "seconds": time.perf_counter() - start,
    }


def main() -> None:
    import tempfile

    with tempfile.TemporaryDirectory() as folder:
        rows = [run(True, folder), run(False, folder)]
    print(
        f"A bonded cover driven by current and a 20 m/s wind against the boom of the jam "
        f"channel for {DAYS:.0f} d "
        "(`python validation/bond_readings.py`):\n"
    )
    print(
        "| reading | bonds formed | broken: tension / shear / ridging | intact at the end | "
        "particles ridged | ridging reached (km from the boom) | N h within 2 D of the boom "
        "| largest h | wall time |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        b = r["broken"]
        print(
            f"| {r['reading']} | {r['formed']:,} | {b['tension']:,} / {b['shear']:,} / "
            f"{b['ridging']:,} | {r['intact']:,} | {r['ridged']:,} | {r['ridged_reach_km']:.1f} | "
            f"{r['boom_thickness']:.2f} m | {r['max_thickness']:.2f} m | {r['seconds']:.0f} s |"
        )


if __name__ == "__main__":
    main()

"""The compiled kernels: whether they are ready, and compiling them ahead (``floedem warmup``).

numba compiles floedem's kernels on the first run after an install or an update and keeps them
in its cache; later runs load them in a second or two. The first compilation takes about
COMPILE_SECONDS on a laptop's two cores. :func:`kernels_cached` says whether the step's kernels
are in the cache for this version of the code (so the command line can say what the wait is),
and :func:`warm_up` compiles them by running a tiny case.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

COMPILE_SECONDS = 90
"""Rough time of the first compilation on two cores (s): 76-88 s were measured here for the
channel's first run (a fresh clone, 2026-12-16)."""


def kernels_cached() -> bool | None:
    """Whether the time step's kernels are in numba's cache for this code (None: unknown)."""
    from floedem.integrate import run_steps
    from floedem.neighbours import rebuild_lists

    try:
        return all(bool(k._cache._cache_file._load_index()) for k in (run_steps, rebuild_lists))
    except Exception:  # numba's cache layout is not public: say nothing rather than guess
        return None


def warm_up() -> float:
    """Compile the kernels of a run (step, neighbour search, thermodynamics, checks, output) by
    running a tiny jam case with gridded output, a checkpoint and thermodynamics in a temporary
    folder; returns seconds."""
    from floedem.config import load_config, toml_string
    from floedem.runner import build_simulation

    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="floedem-warmup-") as folder:
        out = Path(folder) / "warmup.nc"
        config = load_config(
            {"run": {"scenario": "jam"}},
            [
                "domain.width=3000.0",
                "domain.loose_length=6000.0",
                "time.days=0.002",
                f"output.path={toml_string(out)}",
                "output.interval_hours=0.02",
                "output.grid_spacing=1000.0",
                "output.checkpoint_interval_hours=0.02",
                "thermodynamics.enabled=true",
                "thermodynamics.interval_hours=0.01",
                "thermodynamics.dew_point=250.0",
            ],
        )
        sim, _ = build_simulation(config)
        sim.run(handle_interrupt=False)
    return time.perf_counter() - start

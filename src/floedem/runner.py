"""From a configuration to a running simulation: writers, checkpoints, resuming.

The command line and scripts share these functions, so that a run started from a TOML file and
a run resumed from its checkpoint are set up identically (which is what makes a resumed run
give the same result as an uninterrupted one).
"""

from __future__ import annotations

import tomllib
from collections.abc import Sequence
from pathlib import Path

from floedem.config import Config, ConfigError, load_config
from floedem.output.checkpoint import CheckpointWriter, read_checkpoint, restore
from floedem.output.gridded import GriddedWriter
from floedem.output.netcdf import NetCDFWriter
from floedem.safety import clear_initial_overlaps
from floedem.scenarios.common import Scenario
from floedem.simulation import Simulation, TimeInterval
from floedem.units import HOUR


def build_simulation(
    config: Config,
    metadata: dict | None = None,
    checkpoint: dict | None = None,
    clear_overlaps: bool = False,
) -> tuple[Simulation, Scenario]:
    """The Simulation a configuration describes, with its writers; resumed from ``checkpoint``.

    ``clear_overlaps`` pushes ice that starts overlapping walls or other particles clear
    (:func:`floedem.safety.clear_initial_overlaps`) instead of refusing it; what was done is
    recorded as ``initial_overlaps_cleared`` in the scenario's metadata (and so in the output).
    A resumed run is never changed.
    """
    case = config.build()
    if clear_overlaps and checkpoint is None:
        case.metadata["initial_overlaps_cleared"] = clear_initial_overlaps(case.model).summary()
    wall = config.time.wall_hours
    sim = Simulation(
        case.model,
        dt=case.dt,
        stop_time=case.stop_time,
        batch_steps=config.time.batch_steps,
        wall_time_limit=None if wall is None else wall * HOUR,
    )
    resume_time = None
    if checkpoint is not None:
        restore(sim, checkpoint)
        resume_time = sim.clock.time
    toml = config.to_toml()
    out = config.output
    every = TimeInterval(out.interval_hours * 3600.0)
    meta = {**case.metadata, **(metadata or {})}

    def on_schedule(t: float) -> bool:
        return every.due(t, 0)

    sim.add_writer(NetCDFWriter(out.path, meta, toml, resume_time, keep=on_schedule), every)
    if out.grid_spacing is not None:
        grid_writer = GriddedWriter(
            out.grid_file, out.grid_spacing, resume_time=resume_time, keep=on_schedule
        )
        sim.add_writer(grid_writer, every)
    if out.checkpoint_interval_hours is not None:
        sim.add_writer(
            CheckpointWriter(out.checkpoint_file, toml),
            TimeInterval(out.checkpoint_interval_hours * 3600.0),
        )
    return sim, case


def config_from_checkpoint(path: str | Path, overrides: Sequence[str] = ()) -> tuple[Config, dict]:
    """The configuration stored in a checkpoint (with overrides, e.g. a later stop) and its data."""
    data = read_checkpoint(path)
    try:
        stored = tomllib.loads(str(data["config"]))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(
            [f"checkpoint {path}: its stored configuration is unreadable: {exc}"]
        ) from None
    return load_config(stored, overrides), data

"""Checkpoints: the full state of a run, so that it can be resumed exactly. Units: SI.

A checkpoint holds the particle state, the neighbour rows with their tangential springs (the
contact history), the clock, the run statistics and the run's configuration (TOML). It is a
NumPy ``.npz`` file, written to a temporary name and then renamed, so a crash while writing
never leaves a broken checkpoint behind.
"""

from __future__ import annotations

import dataclasses
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from floedem.errors import InputError
from floedem.neighbours import LIST_NAMES
from floedem.simulation import RunState
from floedem.state import ParticleState

if TYPE_CHECKING:
    from floedem.model import Model
    from floedem.simulation import Simulation

STATE_FIELDS = tuple(f.name for f in dataclasses.fields(ParticleState))
"""Every array of the particle state."""
OPTIONAL_STATE_FIELDS = {"width": "diameter"}
"""Fields that checkpoints written before they existed lack, and what stands in for them."""
LIST_FIELDS = LIST_NAMES
STATISTICS_FIELDS = (
    "steps",
    "dt_min",
    "dt_max",
    "dt_last",
    "wall_seconds",
    "rebuilds",
    "particle_steps",
)
FORMAT_VERSION = 1


def write_checkpoint(path: str | Path, simulation: Simulation, config_toml: str = "") -> Path:
    """Write ``simulation``'s full state to ``path`` (atomically)."""
    path = Path(path)
    model = simulation.model
    data: dict[str, np.ndarray] = {f"state_{k}": getattr(model.state, k) for k in STATE_FIELDS}
    data.update({f"lists_{k}": a for k, a in zip(LIST_FIELDS, model.contacts.lists, strict=True)})
    data["lists_reference"] = model.contacts.reference
    data["lists_rebuilds"] = np.array(model.contacts.rebuilds)
    data["clock"] = np.array([simulation.clock.time, float(simulation.clock.iteration)])
    data["clock_iteration"] = np.array(simulation.clock.iteration, dtype=np.int64)
    for k in STATISTICS_FIELDS:
        data[f"stats_{k}"] = np.array(getattr(simulation.statistics, k))
    data["config"] = np.array(config_toml)
    data["format_version"] = np.array(FORMAT_VERSION)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        np.savez(f, **data)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)
    return path


def read_checkpoint(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a checkpoint; a clear error if the file is missing or not a checkpoint."""
    path = Path(path)
    try:
        loaded = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise InputError(f"checkpoint {path}: no such file") from None
    except (OSError, ValueError) as exc:
        raise InputError(f"checkpoint {path}: not a readable floedem checkpoint ({exc})") from None
    if not isinstance(loaded, np.lib.npyio.NpzFile):
        raise InputError(f"checkpoint {path}: not a floedem checkpoint (not an .npz archive)")
    with loaded as f:
        data = {k: f[k] for k in f.files}
    if int(data.get("format_version", -1)) != FORMAT_VERSION:
        raise InputError(f"checkpoint {path}: not a floedem checkpoint (format version missing)")
    return data


def restore(simulation: Simulation, data: dict[str, np.ndarray]) -> None:
    """Put a checkpoint's state, contacts, clock and statistics into ``simulation``."""
    model: Model = simulation.model
    n = model.state.size
    if len(data["state_mass"]) != n:
        raise InputError(
            f"checkpoint has {len(data['state_mass'])} particles but the configuration builds {n}"
        )
    for k in STATE_FIELDS:
        key = f"state_{k}"
        if key not in data and k in OPTIONAL_STATE_FIELDS:
            key = f"state_{OPTIONAL_STATE_FIELDS[k]}"
        np.copyto(getattr(model.state, k), data[key])
    model.contacts.restore(*(data[f"lists_{k}"] for k in LIST_FIELDS))
    np.copyto(model.contacts.reference, data["lists_reference"])
    model.contacts.rebuilds = int(data["lists_rebuilds"])
    simulation.clock.time = float(data["clock"][0])
    simulation.clock.iteration = int(data["clock_iteration"])
    for k in STATISTICS_FIELDS:
        value = data[f"stats_{k}"].item()
        setattr(simulation.statistics, k, type(getattr(simulation.statistics, k))(value))


class CheckpointWriter:
    """Writes a checkpoint on its schedule, when the run stops early (Ctrl-C, SIGTERM, the
    wall-time limit) and at the end."""

    def __init__(self, path: str | Path, config_toml: str = "") -> None:
        self.path = Path(path)
        self.config_toml = config_toml

    def open(self, simulation: Simulation) -> None:
        pass

    def write(self, simulation: Simulation) -> None:
        if simulation.clock.iteration > 0:
            write_checkpoint(self.path, simulation, self.config_toml)

    def stop(self, simulation: Simulation) -> None:
        write_checkpoint(self.path, simulation, self.config_toml)

    def close(self, simulation: Simulation) -> None:
        if simulation.state is RunState.FINISHED:
            write_checkpoint(self.path, simulation, self.config_toml)

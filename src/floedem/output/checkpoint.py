"""Checkpoints: the full state of a run, so that it can be resumed exactly. Units: SI.

A checkpoint holds the particle state, the neighbour rows with their tangential springs (the
contact history), the bonds (where a run has any), the clock, the run statistics and the run's
configuration (TOML). It also
names the run (``run_id``, written into the outputs' attributes too) and, for each output file,
its absolute path and how many records it held, so that a resumed run can check that it appends
to the files of the same run (:func:`floedem.output.netcdf.check_resume_target`).

It is a NumPy ``.npz`` file without pickles, with a format version and a SHA-256 checksum of
every array; it is written to a temporary name and then renamed, so a crash while writing never
leaves a broken checkpoint behind, and a damaged, truncated or foreign file is named as such.
"""

from __future__ import annotations

import contextlib
import dataclasses
import hashlib
import json
import os
import zipfile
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
OPTIONAL_STATE_FIELDS: dict[str, str | float] = {
    "width": "diameter",
    "snow_depth": 0.0,
    "surface_temperature": float("nan"),
}
"""Fields that checkpoints written before they existed lack, and what stands in for them (a
field's name or a value)."""
LIST_FIELDS = LIST_NAMES
STATISTICS_FIELDS = (
    "steps",
    "dt_min",
    "dt_max",
    "dt_last",
    "wall_seconds",
    "rebuilds",
    "particle_steps",
    "particles_left",
    "particles_merged",
    "particles_removed",
)
FATE_FIELDS = ("particles_left", "particles_merged", "particles_removed")
"""Statistics that checkpoints written before them lack (see :func:`_fates_of`)."""
FORMAT_VERSION = 2
"""Version 2: run id, output records and a checksum (version 1 had none of them)."""
READABLE_VERSIONS = (1, 2)
CHECKSUM = "checksum"


def checksum(data: dict[str, np.ndarray]) -> str:
    """SHA-256 over every array's name, dtype, shape and bytes, in name order."""
    digest = hashlib.sha256()
    for key in sorted(k for k in data if k != CHECKSUM):
        a = np.ascontiguousarray(data[key])
        digest.update(f"{key}|{a.dtype.str}|{a.shape}|".encode())
        digest.update(a.tobytes())
    return digest.hexdigest()


def output_records(simulation: Simulation) -> dict[str, dict]:
    """Each output writer's absolute path and number of records now (for the checkpoint)."""
    out = {}
    for writer, _ in simulation.writers:
        records = getattr(writer, "records", None)
        if records is not None and getattr(writer, "role", None):
            out[writer.role] = {"path": str(Path(writer.path).resolve()), "records": records}
    return out


def checkpoint_arrays(
    simulation: Simulation, config_toml: str = "", run_id: str = ""
) -> dict[str, np.ndarray]:
    """Every array a checkpoint of ``simulation`` holds now, without the checksum."""
    model = simulation.model
    data: dict[str, np.ndarray] = {f"state_{k}": getattr(model.state, k) for k in STATE_FIELDS}
    data.update({f"lists_{k}": a for k, a in zip(LIST_FIELDS, model.contacts.lists, strict=True)})
    data["lists_reference"] = model.contacts.reference
    data["lists_rebuilds"] = np.array(model.contacts.rebuilds)
    if len(model.bonds) or model.bonds.formed:
        data.update({f"bonds_{k}": a for k, a in model.bonds.checkpoint_arrays().items()})
    data["clock"] = np.array([simulation.clock.time, float(simulation.clock.iteration)])
    data["clock_iteration"] = np.array(simulation.clock.iteration, dtype=np.int64)
    for k in STATISTICS_FIELDS:
        data[f"stats_{k}"] = np.array(getattr(simulation.statistics, k))
    for operation, _ in simulation.operations:
        if callable(getattr(operation, "checkpoint_arrays", None)):
            for k, a in operation.checkpoint_arrays().items():
                data[f"operation_{operation.name}_{k}"] = a
    data["config"] = np.array(config_toml)
    data["run_id"] = np.array(run_id)
    data["outputs"] = np.array(json.dumps(output_records(simulation)))
    data["format_version"] = np.array(FORMAT_VERSION)
    return data


ZIP_BYTES_PER_ARRAY = 250
"""What an ``.npz`` adds per array (zip headers and the ``.npy`` header), at most."""


def checkpoint_size(simulation: Simulation, config_toml: str = "") -> int:
    """Bytes a checkpoint of ``simulation`` takes now (uncompressed, as it is written)."""
    data = checkpoint_arrays(simulation, config_toml)
    return sum(np.asarray(a).nbytes + ZIP_BYTES_PER_ARRAY for a in data.values()) + 64


def temporary_path(path: str | Path) -> Path:
    """The name a checkpoint is written under before it is renamed to ``path``."""
    path = Path(path)
    return path.with_name(path.name + ".tmp")


def write_checkpoint(
    path: str | Path, simulation: Simulation, config_toml: str = "", run_id: str = ""
) -> Path:
    """Write ``simulation``'s full state to ``path`` (atomically).

    The file is written under a temporary name (:func:`temporary_path`) and renamed over
    ``path`` once it is complete and on disk, so the checkpoint written before stays whole
    until then. When the write fails (a full disk, a file-size limit), the partial temporary
    file is removed, so that it does not keep the disk full, and the error is raised.
    """
    path = Path(path)
    data = checkpoint_arrays(simulation, config_toml, run_id)
    data[CHECKSUM] = np.array(checksum(data))
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = temporary_path(path)
    try:
        with open(tmp, "wb") as f:
            np.savez(f, **data)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    return path


def read_checkpoint(path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a checkpoint; one clear line if the file is missing, damaged or foreign."""
    path = Path(path)
    what = f"checkpoint {path}"
    if path.is_dir():
        raise InputError(f"{what}: is a folder, not a checkpoint file")
    try:
        size = path.stat().st_size
    except FileNotFoundError:
        raise InputError(f"{what}: no such file") from None
    except OSError as exc:
        raise InputError(f"{what}: cannot be read: {exc.strerror or exc}") from None
    if size == 0:
        raise InputError(f"{what}: the file is empty (a checkpoint is never written empty)")
    if not zipfile.is_zipfile(path):
        raise InputError(
            f"{what}: not a floedem checkpoint (not an .npz archive; it may be truncated)"
        )
    try:
        with np.load(path, allow_pickle=False) as f:
            data = {k: f[k] for k in f.files}
    except zipfile.BadZipFile as exc:
        raise InputError(f"{what}: damaged ({exc}); resume from an earlier copy") from None
    except ValueError:  # object arrays need pickle, which is never used
        raise InputError(
            f"{what}: not a floedem checkpoint (it holds Python objects, which are never loaded)"
        ) from None
    except (OSError, EOFError, KeyError) as exc:
        raise InputError(f"{what}: damaged or truncated ({exc})") from None
    version = int(data["format_version"]) if "format_version" in data else None
    if version not in READABLE_VERSIONS:
        raise InputError(f"{what}: not a floedem checkpoint (format version {version})")
    if version >= 2 and str(data.get(CHECKSUM, "")) != checksum(data):
        raise InputError(f"{what}: damaged (its arrays do not match their checksum)")
    return data


def checkpoint_outputs(data: dict[str, np.ndarray]) -> dict[str, dict]:
    """The outputs a checkpoint names: role -> {"path", "records"} (empty for version 1)."""
    return json.loads(str(data["outputs"])) if "outputs" in data else {}


def checkpoint_run_id(data: dict[str, np.ndarray]) -> str:
    """The run a checkpoint belongs to ("" for version 1, which named none)."""
    return str(data["run_id"]) if "run_id" in data else ""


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
        stand_in = OPTIONAL_STATE_FIELDS.get(k)
        if key not in data and isinstance(stand_in, float):
            getattr(model.state, k)[:] = stand_in
            continue
        if key not in data and stand_in is not None:
            key = f"state_{stand_in}"
        np.copyto(getattr(model.state, k), data[key])
    model.contacts.restore(*(data[f"lists_{k}"] for k in LIST_FIELDS))
    np.copyto(model.contacts.reference, data["lists_reference"])
    model.contacts.rebuilds = int(data["lists_rebuilds"])
    bonds = {k.removeprefix("bonds_"): a for k, a in data.items() if k.startswith("bonds_")}
    if bonds:
        model.bonds.restore_arrays(bonds)
    for operation, _ in simulation.operations:
        prefix = f"operation_{getattr(operation, 'name', '')}_"
        kept = {k.removeprefix(prefix): a for k, a in data.items() if k.startswith(prefix)}
        if kept and callable(getattr(operation, "restore_arrays", None)):
            operation.restore_arrays(kept)
        elif callable(getattr(operation, "checkpoint_arrays", None)):
            raise InputError(
                f"checkpoint: has no state of the {operation.name} the configuration attaches "
                "(it was written by a run without it)"
            )
    simulation.clock.time = float(data["clock"][0])
    simulation.clock.iteration = int(data["clock_iteration"])
    fates = _fates_of(simulation) if any(f"stats_{k}" not in data for k in FATE_FIELDS) else {}
    for k in STATISTICS_FIELDS:
        value = data[f"stats_{k}"].item() if f"stats_{k}" in data else fates[k]
        setattr(simulation.statistics, k, type(getattr(simulation.statistics, k))(value))


def _fates_of(simulation: Simulation) -> dict[str, int]:
    """The particle counts of a checkpoint written before it kept them, from its state: the
    inactive particles that kept their mass left through open boundaries; those without mass
    were merged, where no operation can have removed them or reserved empty slots (otherwise
    they are not counted)."""
    s = simulation.model.state
    gone = ~s.active
    left = int(np.count_nonzero(gone & (s.mass > 0.0)))
    merged = 0 if simulation.operations else int(np.count_nonzero(gone & (s.mass <= 0.0)))
    return {"particles_left": left, "particles_merged": merged, "particles_removed": 0}


class CheckpointWriter:
    """Writes a checkpoint on its schedule, when the run stops early (Ctrl-C, SIGTERM, the
    wall-time limit) and at the end."""

    role = "checkpoint"
    """The name checkpoints give this writer's file (its path is recorded with the outputs)."""
    records = 0
    """A checkpoint holds no output records."""

    def __init__(self, path: str | Path, config_toml: str = "", run_id: str = "") -> None:
        self.path = Path(path)
        self.config_toml = config_toml
        self.run_id = run_id

    def open(self, simulation: Simulation) -> None:
        pass

    def write(self, simulation: Simulation) -> None:
        if simulation.clock.iteration > 0:
            write_checkpoint(self.path, simulation, self.config_toml, self.run_id)

    def stop(self, simulation: Simulation) -> None:
        write_checkpoint(self.path, simulation, self.config_toml, self.run_id)

    def close(self, simulation: Simulation) -> None:
        if simulation.state is RunState.FINISHED:
            write_checkpoint(self.path, simulation, self.config_toml, self.run_id)

"""From a configuration to a running simulation: writers, checkpoints, resuming, safe files.

The command line and scripts share these functions, so that a run started from a TOML file and
a run resumed from its checkpoint are set up identically (which is what makes a resumed run
give the same result as an uninterrupted one). Before anything is built, the run's output files
are checked and locked (:class:`floedem.output.files.RunFiles`); a resumed run first checks
that its outputs are the files of the run the checkpoint belongs to.
"""

from __future__ import annotations

import glob
import json
import math
import tomllib
import uuid
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from floedem.config import (
    MAX_OUTPUT_BYTES,
    MAX_STEPS,
    Config,
    ConfigError,
    load_config,
    toml_string,
)
from floedem.errors import FloedemError
from floedem.output.checkpoint import (
    CheckpointWriter,
    checkpoint_outputs,
    checkpoint_run_id,
    checkpoint_size,
    read_checkpoint,
    restore,
)
from floedem.output.files import RunFiles
from floedem.output.gridded import GriddedWriter, grid_for
from floedem.output.netcdf import NetCDFWriter, check_resume_target
from floedem.output.schema import GRID_VARIABLES
from floedem.safety import clear_initial_overlaps
from floedem.scenarios.common import Scenario
from floedem.simulation import Never, RunState, Simulation, TimeInterval
from floedem.units import HOUR

OUTPUT_ROLES = {
    "output": "output.path",
    "grid": "gridded output (output.grid_spacing)",
    "checkpoint": "output.checkpoint_path",
}
"""The writers' roles (as checkpoints name them) and how messages name their files."""


def output_paths(config: Config) -> dict[str, Path]:
    """The files the run writes, by role: particles, grid (if any) and checkpoint (if any)."""
    out = config.output
    paths = {"output": Path(out.path)}
    if out.grid_spacing is not None:
        paths["grid"] = out.grid_file
    if out.checkpoint_interval_hours is not None:
        paths["checkpoint"] = out.checkpoint_file
    return paths


def input_files(config: Config) -> dict[str, Path]:
    """The files the run reads: the configuration file and every file its forcing and domain
    settings name (globs expanded), by the key that names them."""
    found: dict[str, Path] = {}
    if config.source_file is not None:
        found["configuration file"] = config.source_file

    def visit(key: str, value: object) -> None:
        if isinstance(value, dict):
            for k, v in value.items():
                visit(f"{key}.{k}", v)
        elif isinstance(value, list | tuple):
            for v in value:
                visit(key, v)
        elif isinstance(value, str) and value:
            matches = glob.glob(value) if glob.has_magic(value) else [value]
            for k, match in enumerate(m for m in matches if Path(m).is_file()):
                found[f"{key} input" + (f" {k + 1}" if k else "")] = Path(match)

    visit("forcing", config.forcing.model_dump())
    visit("domain", config.domain.model_dump())
    return found


def continued_outputs(config: Config, checkpoint: dict) -> dict[str, bool]:
    """Per output role, whether a run resumed from ``checkpoint`` continues that file: the
    file the checkpoint recorded (or, for a format-1 checkpoint that recorded none, the one in
    the configuration). False: another file, a new one (``--out NEW.nc``)."""
    recorded = checkpoint_outputs(checkpoint)
    out = {}
    for role, path in output_paths(config).items():
        entry = recorded.get(role)
        out[role] = not recorded or (entry is not None and Path(entry["path"]) == path.resolve())
    return out


def run_files(config: Config, checkpoint: dict | None = None) -> RunFiles:
    """The run's outputs, checked against its inputs; for a resumed run, the files the
    checkpoint names may exist (they are checked by :func:`check_resumed_outputs`)."""
    continued = continued_outputs(config, checkpoint) if checkpoint is not None else {}
    return RunFiles(
        {OUTPUT_ROLES[role]: path for role, path in output_paths(config).items()},
        input_files(config),
        overwrite=config.output.overwrite,
        existing={OUTPUT_ROLES[role] for role, going_on in continued.items() if going_on},
    )


def check_resumed_outputs(config: Config, checkpoint: dict) -> dict[str, bool]:
    """Check the NetCDF outputs a resumed run continues; returns, per role, whether the run
    continues that file (:func:`continued_outputs`)."""
    recorded = checkpoint_outputs(checkpoint)
    run_id = checkpoint_run_id(checkpoint)
    time = float(checkpoint["clock"][0])
    stored = None if run_id else str(checkpoint["config"])
    continues = continued_outputs(config, checkpoint)
    paths = output_paths(config)
    for role, going_on in continues.items():
        if going_on and role != "checkpoint":
            records = recorded[role]["records"] if role in recorded else 0
            check_resume_target(OUTPUT_ROLES[role], paths[role], run_id, records, time, stored)
    continues.pop("checkpoint", None)
    return continues


def build_simulation(
    config: Config,
    metadata: dict | None = None,
    checkpoint: dict | None = None,
    clear_overlaps: bool = False,
) -> tuple[Simulation, Scenario]:
    """The Simulation a configuration describes, with its writers; resumed from ``checkpoint``.

    The output files are checked and locked first (released when the run ends); a second run
    on the same files stops here. ``clear_overlaps`` pushes ice that starts overlapping walls
    or other particles clear (:func:`floedem.safety.clear_initial_overlaps`) instead of
    refusing it; what was done is recorded as ``initial_overlaps_cleared`` in the scenario's
    metadata (and so in the output). A resumed run is never changed.
    """
    files = run_files(config, checkpoint)
    files.acquire()
    try:
        sim, case = _build(config, metadata, checkpoint, clear_overlaps)
    except BaseException:
        files.release()
        raise
    sim.add_writer(files, Never())  # last: released after the other files are closed
    return sim, case


def _build(
    config: Config, metadata: dict | None, checkpoint: dict | None, clear_overlaps: bool
) -> tuple[Simulation, Scenario]:
    continues = check_resumed_outputs(config, checkpoint) if checkpoint is not None else {}
    run_id = (checkpoint_run_id(checkpoint) if checkpoint is not None else "") or uuid.uuid4().hex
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
    thermodynamics = config.thermodynamics.build(case.model, case.sea, case.metadata.get("start"))
    if thermodynamics is not None:  # before the restore, which puts back its budget and slots
        thermodynamics.reserve(case.model)
        sim.add_operation(
            thermodynamics,
            TimeInterval(config.thermodynamics.interval, name="thermodynamics.interval_hours"),
        )
        case.metadata["thermodynamics"] = json.dumps(thermodynamics.describe())
    atmosphere = thermodynamics.atmosphere if thermodynamics is not None else None
    refreezing = config.refreezing.build(atmosphere)
    if refreezing is not None:  # before the restore, which puts back its clock and the bonds
        sim.add_operation(
            refreezing, TimeInterval(config.refreezing.interval, name="refreezing.interval_hours")
        )
        case.metadata["refreezing"] = json.dumps(refreezing.describe())
    resume_time = None
    if checkpoint is not None:
        restore(sim, checkpoint)
        resume_time = sim.clock.time
    toml = config.to_toml()
    out = config.output
    every = TimeInterval(out.interval_hours * HOUR, name="output.interval_hours")
    meta = {**case.metadata, **(metadata or {}), "run_id": run_id}

    def on_schedule(t: float) -> bool:
        return every.due(t, 0)

    def resumed(role: str) -> float | None:
        return resume_time if continues.get(role) else None

    writer = NetCDFWriter(
        out.path, meta, toml, resumed("output"), keep=on_schedule, overwrite=out.overwrite
    )
    sim.add_writer(writer, every)
    if out.grid_spacing is not None:
        grid_writer = GriddedWriter(
            out.grid_file,
            out.grid_spacing,
            resume_time=resumed("grid"),
            keep=on_schedule,
            overwrite=out.overwrite,
            run_id=run_id,
            metadata=meta,
            config_toml=toml,
        )
        sim.add_writer(grid_writer, every)
    if out.checkpoint_interval_hours is not None:
        sim.add_writer(
            CheckpointWriter(out.checkpoint_file, toml, run_id),
            TimeInterval(
                out.checkpoint_interval_hours * HOUR, name="output.checkpoint_interval_hours"
            ),
        )
    if checkpoint is None:  # a schedule shorter than dt is refused before anything is written
        sim.check_schedules()
    return sim, case


def config_from_checkpoint(path: str | Path, overrides: Sequence[str] = ()) -> tuple[Config, dict]:
    """The configuration stored in a checkpoint (with overrides, e.g. a later stop) and its data.

    Without an ``output.path`` override the run continues the files the checkpoint recorded
    (absolute paths, so resuming from another folder finds them); with one (``--out NEW.nc``)
    it writes a new output, and its checkpoints beside it unless ``output.checkpoint_path`` is
    given too.
    """
    data = read_checkpoint(path)
    try:
        stored = tomllib.loads(str(data["config"]))
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(
            [f"checkpoint {path}: its stored configuration is unreadable: {exc}"]
        ) from None
    recorded = checkpoint_outputs(data)
    keys = {text.split("=", 1)[0].strip() for text in overrides}
    located: list[str] = []
    if "output.path" not in keys:
        for role, key in (("output", "output.path"), ("checkpoint", "output.checkpoint_path")):
            if role in recorded:
                located.append(f"{key}={toml_string(recorded[role]['path'])}")
    elif "output.checkpoint_path" not in keys:
        located.append('output.checkpoint_path="none"')
    return load_config(stored, [*located, *overrides]), data


VALUES_PER_PARTICLE = 10
"""Values a snapshot stores per particle (x, y, u, v, D, N, h, mass, lon, lat), at most."""


@dataclass(frozen=True)
class RunSize:
    """What a run is about to do: steps, snapshots, checkpoints and bytes written (before
    compression).

    ``steps`` counts the steps the contacts need (the time left over dt) and, on top, one for
    every scheduled time (``forced_steps``: every output, checkpoint and operation time ends a
    step there, cutting it short), an upper bound; ``forced_by`` names the schedule with the
    most. ``checkpoint_bytes`` is one checkpoint's size: each replaces the last, so the disk
    holds one, but every one is written.
    """

    steps: float
    snapshots: float
    output_bytes: float
    dt: float
    forced_steps: float = 0.0
    forced_by: str = ""
    checkpoints: float = 0.0
    checkpoint_bytes: float = 0.0

    @property
    def written_bytes(self) -> float:
        """Bytes the run writes: the outputs and every checkpoint."""
        return self.output_bytes + self.checkpoints * self.checkpoint_bytes

    def problems(self) -> list[str]:
        """Why the run looks like a runaway, one line per bound it exceeds."""
        out = []
        if self.steps > MAX_STEPS:
            forced = ""
            if self.forced_steps > 0.01 * self.steps:
                forced = (
                    f", {self.forced_steps:.3g} of them because every scheduled time ends a step "
                    f"(most: {self.forced_by})"
                )
            out.append(
                f"the run would take about {self.steps:.3g} time steps (dt = {self.dt:.3g} s"
                f"{forced}), more than {MAX_STEPS:.0e}; check time.time_step and the stiffness "
                "(contact.elastic_modulus, ice.ice_density)"
                + (f", and {self.forced_by}" if forced else "")
            )
        if self.written_bytes > MAX_OUTPUT_BYTES:
            parts = f"{self.output_bytes / 1e9:.3g} GB in {self.snapshots:.3g} snapshots"
            keys = "output.interval_hours (--output-interval) and output.grid_spacing"
            if self.checkpoints:
                parts += (
                    f" and {self.checkpoints * self.checkpoint_bytes / 1e9:.3g} GB in "
                    f"{self.checkpoints:.3g} checkpoints of {self.checkpoint_bytes / 1e6:.3g} MB "
                    "(each replaces the last)"
                )
                keys += " and output.checkpoint_interval_hours"
            out.append(
                f"the run would write about {self.written_bytes / 1e9:.3g} GB ({parts}), more "
                f"than {MAX_OUTPUT_BYTES / 1e9:g} GB; check {keys}"
            )
        return out


def _events(schedule: TimeInterval, start: float, stop: float) -> float:
    """How many times of ``schedule`` fall in (start, stop]."""
    first = schedule.next_time(start)
    if first > stop:
        return 0.0
    return math.floor((stop - first) / schedule.interval * (1 + 1e-12)) + 1.0


def run_size(sim: Simulation, config: Config) -> RunSize:
    """Estimate the steps, snapshots, checkpoints and bytes written of what is left of the run
    (every gridded variable counted, and one step more for every scheduled time: upper
    bounds)."""
    start, stop = sim.clock.time, sim.stop_time
    remaining = max(0.0, stop - start)
    dt = sim.current_time_step()
    snapshots = remaining / (config.output.interval_hours * HOUR) + 1.0
    per_snapshot = VALUES_PER_PARTICLE * 8.0 * sim.model.state.size
    checkpoints, checkpoint_bytes = 0.0, 0.0
    for writer, schedule in sim.writers:
        if isinstance(writer, GriddedWriter):
            grid = grid_for(sim, writer.spacing)
            per_snapshot += len(GRID_VARIABLES) * 8.0 * grid.nx * grid.ny
        elif isinstance(writer, CheckpointWriter):
            checkpoint_bytes = float(checkpoint_size(sim, writer.config_toml))
            events = _events(schedule, start, stop) if isinstance(schedule, TimeInterval) else 0
            checkpoints = events + 1.0  # and the one at the end
    forced: dict[int, tuple[str, float]] = {}  # one schedule may serve several writers
    for name, schedule in sim.timed_schedules():
        forced[id(schedule)] = (name, _events(schedule, start, stop))
    forced_steps = sum(n for _, n in forced.values())
    forced_by = max(forced.values(), key=lambda e: e[1])[0] if forced else ""
    return RunSize(
        remaining / dt + forced_steps,
        snapshots,
        snapshots * per_snapshot,
        dt,
        forced_steps=forced_steps,
        forced_by=forced_by,
        checkpoints=checkpoints,
        checkpoint_bytes=checkpoint_bytes,
    )


def release_files(sim: Simulation) -> None:
    """Release the locks of a simulation built by :func:`build_simulation` that will not run."""
    for writer, _ in sim.writers:
        if isinstance(writer, RunFiles):
            writer.release()


ROLE_WORDS = {"output": "output", "grid": "gridded output", "checkpoint": "checkpoint"}
"""The writers' roles in the words of a failure report."""

FULL_DISK_BYTES = 1 << 20
"""Free space (bytes) below which a failed write is put down to a full disk."""


def _why(exc: BaseException, path: Path) -> str:
    """A failed write's cause in words: the error, and what the disk and the process's
    file-size limit say about it (each only where it holds)."""
    import errno
    import shutil

    why = str(getattr(exc, "strerror", None) or exc)
    folder = path.resolve().parent
    try:
        free = shutil.disk_usage(folder).free
    except OSError:
        free = None
    if free is not None and (free < FULL_DISK_BYTES or getattr(exc, "errno", None) == errno.ENOSPC):
        why += f"; the disk holding {folder} filled up ({free:,} bytes free now)"
    return why + file_size_limit_note(exc, path)


def file_size_limit_note(exc: BaseException, path: Path | None = None) -> str:
    """``"; this process may write files of at most N bytes (ulimit -f)"`` where a file-size
    limit is set and the error is EFBIG (or ``path`` has reached the limit); else ""."""
    import errno
    import resource

    limit = resource.getrlimit(resource.RLIMIT_FSIZE)[0]
    if limit == resource.RLIM_INFINITY:
        return ""
    if getattr(exc, "errno", None) != errno.EFBIG and (path is None or _size(path) < limit):
        return ""
    return f"; this process may write files of at most {limit:,} bytes (ulimit -f)"


def _size(path: Path) -> int:
    try:
        return path.stat().st_size
    except OSError:
        return 0


def _netcdf_state(role: str, path: Path) -> str:
    """What an output holds, read back from the file itself: its records, and whether the
    last one is whole where the file can tell (every (time,) series of the particle file is
    written in each record; the gridded file's fields cannot be told from empty sea)."""
    import netCDF4

    from floedem.units import DAY

    try:
        with netCDF4.Dataset(path) as ds:
            times = np.ma.filled(np.ma.asarray(ds["time"][:], dtype=np.float64), np.nan)
            series = [
                v for k, v in ds.variables.items() if k != "time" and v.dimensions == ("time",)
            ]
            whole = times.size == 0 or all(not np.ma.is_masked(v[times.size - 1]) for v in series)
    except (OSError, RuntimeError, KeyError, IndexError) as exc:
        return f"the {role} {path} could not be read back ({exc})"
    if times.size == 0:
        return f"the {role} {path} holds no records"
    span = f"t = {times[0] / DAY:.4g} to {times[-1] / DAY:.4g} d"
    if not series:
        return f"the {role} {path} holds {times.size:,} records, {span}"
    if whole:
        return f"the {role} {path} is intact: {times.size:,} records, {span}"
    kept = times[:-1]
    before = f" (t = {kept[0] / DAY:.4g} to {kept[-1] / DAY:.4g} d)" if kept.size else ""
    return (
        f"the {role} {path} holds {kept.size:,} complete records{before}; its last, at "
        f"t = {times[-1] / DAY:.4g} d, was cut short by the failure"
    )


def _checkpoint_state(config: Config, failed: bool, run_id: str) -> str:
    """Whether a checkpoint can resume the run (``run_id``), from the checkpoint file itself."""
    from floedem.units import DAY

    if config.output.checkpoint_interval_hours is None:
        return "checkpoints are off (output.checkpoint_interval_hours), so it cannot be resumed"
    path = config.output.checkpoint_file
    if not path.exists():
        return f"no checkpoint was written ({path} does not exist), so it cannot be resumed"
    try:
        data = read_checkpoint(path)
    except FloedemError as exc:
        return f"the checkpoint cannot resume it: {exc}"
    if run_id and checkpoint_run_id(data) != run_id:
        return (
            f"no checkpoint of this run was written ({path} is another run's), so it cannot be "
            "resumed"
        )
    before = "the checkpoint written before, " if failed else "the checkpoint "
    return (
        f"{before}{path} (t = {float(data['clock'][0]) / DAY:.4g} d), is intact and resumes the "
        f"run: floedem resume {path}"
    )


def write_failure_report(sim: Simulation, config: Config, exc: BaseException) -> list[str]:
    """What a run stopped by a failed write (a full disk, a file-size limit, a vanished folder)
    has left, in lines: the file that failed and why, then each output and the checkpoint as
    read back from the disk, so that nothing is claimed that the files do not bear out."""
    from floedem.units import DAY

    failures = [(w, e) for w, e in sim.write_failures if getattr(w, "role", None)]
    failed_roles = {w.role for w, _ in failures}
    first = next(((w, e) for w, e in failures if e is exc), failures[0] if failures else None)
    if first is None:
        lines = [f"writing failed ({_why(exc, Path(config.output.path))})"]
    else:
        writer, error = first
        path = Path(writer.path)
        lines = [f"writing the {ROLE_WORDS[writer.role]} {path} failed ({_why(error, path)})"]
        others = sorted(failed_roles - {writer.role})
        if others:
            lines.append(
                "writing failed for the " + ", ".join(ROLE_WORDS[r] for r in others) + " too"
            )
    finished = sim.state is RunState.FINISHED
    t = sim.clock.time / DAY
    lines.append(
        f"the run had finished (t = {t:.4g} d)" if finished else f"the run stopped at t = {t:.4g} d"
    )
    paths = output_paths(config)
    for role in ("output", "grid"):
        if role in paths:
            lines.append(_netcdf_state(ROLE_WORDS[role], paths[role]))
    run_id = next((w.run_id for w, _ in sim.writers if isinstance(w, CheckpointWriter)), "")
    lines.append(_checkpoint_state(config, "checkpoint" in failed_roles, run_id))
    return lines

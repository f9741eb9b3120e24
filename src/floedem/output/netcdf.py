"""Particle snapshots in a CF-style NetCDF file, written and flushed as the run goes.

Layout: a CF-1.10 trajectory file (``featureType = "trajectory"``, one trajectory per
particle, ``particle:cf_role = "trajectory_id"``): dimensions ``time`` (unlimited) and
``particle``; variables x, y, u, v, diameter, concentration, thickness and mass over
(time, particle), NaN once a particle has left the model, each naming its ``coordinates``.
``time`` is ``seconds since`` the run's start date (:mod:`floedem.timeaxis`). The walls
(``wall_segments``) and open boundaries are stored too, for plotting. When the model has a map
projection, ``lon`` and ``lat`` (degrees) of every particle and record are written too, with a
CF grid-mapping variable ``crs`` that every projected variable names. Global attributes carry
``history``, ``source``, ``config`` (the run's TOML), the floedem version, the resolved
parameters (JSON), the time steps used and the number of steps taken. Open with
``xarray.open_dataset``; to read a file while a run is still writing it, set
``HDF5_USE_FILE_LOCKING=FALSE`` in the reader's environment.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

import netCDF4
import numpy as np

import floedem
from floedem.analysis.bonds import bond_particle_fields, bond_series
from floedem.output.files import LONGEST_SUFFIX, OutputError
from floedem.output.schema import (
    BOND_PARTICLE_VARIABLES,
    BOND_RUN_VARIABLES,
    FLOE_ID_VARIABLE,
    GRID_MAPPING,
    LONLAT_VARIABLES,
    PARTICLE_VARIABLES,
    RUN_VARIABLES,
    THERMO_PARTICLE_VARIABLES,
    THERMO_RUN_VARIABLES,
)
from floedem.refreezing import refreezing_of
from floedem.thermodynamics import thermodynamics_of
from floedem.timeaxis import run_origin, write_time_variable

COUNT_VARIABLES = ("step", "particles_left", "particles_merged", "particles_removed")
"""The (time,) run variables that are counts, stored as integers."""

DTYPES = {"float32": "f4", "float64": "f8"}
"""Precisions the writers store their fields in (``dtype=``): NetCDF type codes."""

if TYPE_CHECKING:
    from floedem.setup.projection import MapProjection
    from floedem.simulation import Simulation


def write_grid_mapping(ds: netCDF4.Dataset, projection: MapProjection) -> None:
    """Add the CF grid-mapping variable ``crs`` describing the model plane."""
    var = ds.createVariable(GRID_MAPPING, "i4", ())
    for key, value in projection.cf_grid_mapping().items():
        var.setncattr(key, value)


def particle_lonlat(projection: MapProjection, x: np.ndarray, y: np.ndarray):
    """Longitude and latitude (degrees) of particle centres x, y (m), NaN where x or y is."""
    x = np.asarray(x, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    ok = np.isfinite(x) & np.isfinite(y)
    lon = np.full(x.shape, np.nan)
    lat = np.full(x.shape, np.nan)
    lon[ok], lat[ok] = projection.to_lonlat(x[ok], y[ok])
    return lon, lat


class RecordCount:
    """A writer's count of the records in its file, for checkpoints (``records``)."""

    _ds: netCDF4.Dataset | None = None
    _records: int | None = None

    @property
    def records(self) -> int | None:
        """Records in the file (None before it is opened); still known once it is closed."""
        if self._ds is not None:
            self._records = len(self._ds.dimensions["time"])
        return self._records


class NetCDFWriter(RecordCount):
    """Append particle snapshots to ``path``; every snapshot is flushed to disk when written.

    On closing, the final state is written too, unless the state check stopped the run
    (``simulation.state_failed``): the file then ends with the last good snapshot and its
    ``run_status`` attribute gives the reason.

    Args:
        path: output file; refused if it exists, unless ``overwrite`` (or resuming into it).
        metadata: extra global attributes (scenario name, command line, ...).
        config_toml: the run's resolved configuration, stored as the ``config`` attribute.
        resume_time: when resuming a run, keep the records of the existing file up to this
            time (s) and continue after them.
        keep: when resuming, which of those records to keep (default all), e.g. only those on
            the output schedule, so that an off-schedule record written when the run was
            interrupted is dropped and the resumed file equals an uninterrupted run's.
        overwrite: replace an existing file.
        variables: the (time, particle) variables to write (default all of
            ``PARTICLE_VARIABLES``, and ``lon``/``lat`` with a projection); the (time,) run
            variables are always written.
        dtype: precision of those variables, "float64" (default) or "float32"; time and the
            run variables are always float64.

    A resumed file is rewritten under a temporary name with the records kept, then renamed
    over the old one, so that a crash at any moment leaves one complete file.
    """

    role = "output"
    """The name checkpoints give this writer's file."""

    def __init__(
        self,
        path: str | Path,
        metadata: dict | None = None,
        config_toml: str | None = None,
        resume_time: float | None = None,
        keep=None,
        overwrite: bool = False,
        variables: Sequence[str] | None = None,
        dtype: str = "float64",
    ) -> None:
        self.path = Path(path)
        self.overwrite = overwrite
        self.variables = check_variables(
            variables, (*PARTICLE_VARIABLES, *LONLAT_VARIABLES), "NetCDFWriter"
        )
        self.dtype = check_dtype(dtype)
        self.metadata = dict(metadata or {})
        self.config_toml = config_toml
        self.resume_time = resume_time
        self.keep = keep
        self._ds: netCDF4.Dataset | None = None
        self._records: int | None = None
        self._last_time = math.nan
        self._created = False

    def open(self, simulation: Simulation) -> None:
        if self._created:  # the simulation is run further: go on in the file it wrote
            self._ds = netCDF4.Dataset(self.path, "a")
            return
        self._created = True
        kept = _records_before(self.path, self.resume_time)
        if self.keep is not None:
            kept = [r for r in kept if self.keep(float(r["time"]))]
        ds, temporary = create_dataset(self.path, self.resume_time is not None, self.overwrite)
        model = simulation.model
        self.projection = model.projection
        self.origin = run_origin(self.metadata, getattr(model, "forcing", None))
        write_time_variable(ds, *self.origin)
        self.names = _define_particle_variables(
            ds, model.state.size, model.projection, self.variables, DTYPES[self.dtype]
        )
        self.thermodynamics = thermodynamics_of(simulation)
        if self.thermodynamics is not None:
            _define_thermo_variables(ds, model.state.size, model.projection, DTYPES[self.dtype])
        self.refreezing = refreezing_of(simulation)
        if self.refreezing is not None:
            _define_bond_variables(
                ds, model.state.size, model.projection, DTYPES[self.dtype],
                self.refreezing.settings.floe_ids,
            )  # fmt: skip
        _write_geometry(ds, model)
        self._write_global_attributes(ds, simulation)
        self._ds = ds
        for k, record in enumerate(kept):
            self._write_record(k, record)
            self._last_time = float(record["time"])
        self._update_run_attributes(simulation)
        commit_dataset(ds, temporary, self.path)

    def _write_record(self, k: int, record: dict[str, np.ndarray]) -> None:
        """Record ``k`` of a resumed file; lon/lat from x/y where the old file lacks them."""
        ds = self._ds
        for name, values in record.items():
            if name in ds.variables:
                ds[name][k, ...] = values
        projection = self.projection
        if projection is not None and "lon" in self.names and "lon" not in record:
            ds["lon"][k, :], ds["lat"][k, :] = particle_lonlat(projection, record["x"], record["y"])

    def _write_global_attributes(self, ds: netCDF4.Dataset, simulation: Simulation) -> None:
        model = simulation.model
        ds.Conventions = "CF-1.10"
        ds.featureType = "trajectory"
        ds.title = self.metadata.pop("title", "floedem particle output")
        write_provenance(ds, self.config_toml)
        ds.model = json.dumps(model.describe())
        ds.parameters = json.dumps(model.parameters.model_dump())
        ds.time_step_setting = (
            "automatic (T_bc/20, Eq. 10)"
            if simulation.dt is None
            else (f"{simulation.dt} s (user)")
        )
        for key, value in self.metadata.items():
            ds.setncattr(key, value if isinstance(value, str | int | float) else json.dumps(value))

    def _update_run_attributes(self, simulation: Simulation) -> None:
        stats = simulation.statistics
        ds = self._ds
        ds.number_of_steps = int(simulation.clock.iteration)
        ds.time_step = float(stats.dt_last if stats.steps else simulation.current_time_step())
        ds.time_step_min = float(stats.dt_min if stats.steps else ds.time_step)
        ds.time_step_max = float(stats.dt_max if stats.steps else ds.time_step)
        ds.wall_seconds = float(stats.wall_seconds)
        ds.run_status = simulation.status

    def write(self, simulation: Simulation) -> None:
        ds = self._ds
        if ds is None:
            raise RuntimeError("NetCDFWriter.write called before open")
        k = len(ds.dimensions["time"])
        ds["time"][k] = simulation.clock.time
        fields = simulation.model.state.output_fields()
        for name, values in fields.items():
            if name in self.names:
                ds[name][k, :] = values
        projection = simulation.model.projection
        if projection is not None and "lon" in self.names:
            ds["lon"][k, :], ds["lat"][k, :] = particle_lonlat(projection, fields["x"], fields["y"])
        ds["step"][k] = simulation.clock.iteration
        ds["time_step"][k] = simulation.statistics.dt_last
        ds["mass_left"][k] = simulation.model.mass_left()
        ds["kinetic_energy"][k] = simulation.model.kinetic_energy()
        stats = simulation.statistics
        ds["particles_left"][k] = stats.particles_left
        ds["particles_merged"][k] = stats.particles_merged
        ds["particles_removed"][k] = stats.particles_removed
        if self.thermodynamics is not None:
            for name, values in self.thermodynamics.output_fields(simulation.model).items():
                ds[name][k, :] = values
            for name, value in self.thermodynamics.output_series(simulation.model).items():
                ds[name][k] = value
        if self.refreezing is not None:
            model = simulation.model
            for name, values in bond_particle_fields(
                model, self.refreezing.settings.floe_ids
            ).items():
                ds[name][k, :] = values
            for name, value in bond_series(model).items():
                ds[name][k] = value
        self._update_run_attributes(simulation)
        ds.sync()
        self._last_time = simulation.clock.time

    def close(self, simulation: Simulation) -> None:
        if self._ds is None:
            return
        try:
            # a run stopped by the state check keeps its last good snapshot, not the broken state
            broken = getattr(simulation, "state_failed", False)
            if simulation.clock.time != self._last_time and not broken:
                self.write(simulation)
            self._update_run_attributes(simulation)
        finally:
            self.records  # noqa: B018 (remember the count)
            self._ds.close()
            self._ds = None


RECORD_VARIABLES = (
    *PARTICLE_VARIABLES, *LONLAT_VARIABLES, "time", *RUN_VARIABLES,
    *THERMO_PARTICLE_VARIABLES, *THERMO_RUN_VARIABLES, *BOND_PARTICLE_VARIABLES,
    *FLOE_ID_VARIABLE, *BOND_RUN_VARIABLES,
)  # fmt: skip


def _define_bond_variables(ds: netCDF4.Dataset, n: int, projection, dtype, floe_ids) -> None:
    """The bonds' (time, particle) fields and (time,) counts and floe size distribution."""
    particle = {**BOND_PARTICLE_VARIABLES, **(FLOE_ID_VARIABLE if floe_ids else {})}
    for name, attrs in particle.items():
        _particle_variable(ds, name, attrs, dtype, n, projection)
    for name, attrs in BOND_RUN_VARIABLES.items():
        _run_variable(ds, name, attrs, "f8")


def _define_thermo_variables(ds: netCDF4.Dataset, n: int, projection, dtype) -> None:
    """The thermodynamics' (time, particle) fields and (time,) budget series."""
    for name, attrs in THERMO_PARTICLE_VARIABLES.items():
        _particle_variable(ds, name, attrs, dtype, n, projection)
    for name, attrs in THERMO_RUN_VARIABLES.items():
        _run_variable(ds, name, attrs, "f8")


def _particle_variable(ds: netCDF4.Dataset, name: str, attrs, dtype, n: int, projection) -> None:
    """One (time, particle) variable with its CF attributes (``attrs``: long name, units,
    standard name or None); projected ones (all but lon/lat) name the grid mapping."""
    long_name, units, standard = attrs
    var = ds.createVariable(
        name, dtype, ("time", "particle"), zlib=True, complevel=1, fill_value=np.nan,
        chunksizes=(1, n),
    )  # fmt: skip
    var.long_name = long_name
    var.units = units
    if standard:
        var.standard_name = standard
    var.coordinates = coordinates_of(name, projection)
    if projection is not None and name not in LONLAT_VARIABLES:
        var.grid_mapping = GRID_MAPPING


def _run_variable(ds: netCDF4.Dataset, name: str, attrs, dtype) -> None:
    """One (time,) variable of the particle file (``attrs``: long name, units)."""
    var = ds.createVariable(name, dtype, ("time",))
    var.long_name, var.units = attrs


def check_variables(variables: Sequence[str] | None, known: Sequence[str], who: str):
    """The variables a writer was asked for (None: all); ValueError naming unknown ones."""
    if variables is None:
        return None
    unknown = [name for name in variables if name not in known]
    if unknown:
        raise ValueError(
            f"{who} variables: {', '.join(map(repr, unknown))} unknown; choose from "
            f"{', '.join(known)}"
        )
    return tuple(variables)


def check_dtype(dtype: str) -> str:
    """``dtype`` if it is one of :data:`DTYPES`; ValueError otherwise."""
    if dtype not in DTYPES:
        raise ValueError(f"dtype: {dtype!r}; choose from {', '.join(DTYPES)}")
    return dtype


def write_provenance(ds: netCDF4.Dataset, config_toml: str | None) -> None:
    """The ``source``, ``history``, ``floedem_version`` and ``config`` global attributes."""
    ds.source = f"floedem {floedem.__version__} discrete-element sea-ice model"
    ds.floedem_version = floedem.__version__
    ds.history = f"{datetime.now(UTC).isoformat(timespec='seconds')} created by floedem"
    ds.config = config_toml if config_toml is not None else "not given"


def coordinates_of(name: str, projection) -> str:
    """The CF ``coordinates`` attribute of particle variable ``name``."""
    coords = ["time", "lat", "lon"] if projection is not None else ["time", "y", "x"]
    return " ".join(c for c in coords if c != name)


def _define_particle_variables(
    ds: netCDF4.Dataset, n: int, projection, wanted=None, dtype: str = "f8"
) -> tuple[str, ...]:
    """The particle dimension and the (time, particle) and (time,) variables; returns the
    names of the (time, particle) variables defined."""
    ds.createDimension("particle", n)
    pid = ds.createVariable("particle", "i8", ("particle",))
    pid.long_name = "particle index"
    pid.cf_role = "trajectory_id"
    pid[:] = np.arange(n)
    variables = dict(PARTICLE_VARIABLES)
    if projection is not None:
        variables.update(LONLAT_VARIABLES)
        write_grid_mapping(ds, projection)
    if wanted is not None:
        variables = {k: v for k, v in variables.items() if k in wanted}
    for name, attrs in variables.items():
        _particle_variable(ds, name, attrs, dtype, n, projection)
    for name, attrs in RUN_VARIABLES.items():
        _run_variable(ds, name, attrs, "i8" if name in COUNT_VARIABLES else "f8")
    return tuple(variables)


def _write_geometry(ds: netCDF4.Dataset, model) -> None:
    """The walls and open boundaries of the model."""
    ds.createDimension("wall", model.walls.count)
    ds.createDimension("segment_end", 4)
    walls = ds.createVariable("wall_segments", "f8", ("wall", "segment_end"))
    walls.long_name = "wall segments (x0, y0, x1, y1)"
    walls.units = "m"
    walls[:] = model.walls.segments
    ds.createDimension("open_boundary", len(model.open_boundaries))
    ds.createDimension("open_boundary_field", 6)
    opens = ds.createVariable("open_boundaries", "f8", ("open_boundary", "open_boundary_field"))
    opens.long_name = "open boundary segments (x0, y0, x1, y1) and unit outward normal (nx, ny)"
    opens.units = "m"
    if model.open_boundaries:
        opens[:] = model.open_boundary_rows
    land = getattr(model.walls, "land", None)
    if land is None:  # bare walls: islands drawn as rings of walls
        state = model.state
        land = model.walls.islands(state.position[state.active])
    _write_land(ds, land)


def land_outlines(land) -> np.ndarray:
    """The outer rings of the land polygons (plane m) as one (k, 2) array, rings separated by
    a row of NaN (how the output stores them and :func:`floedem.plotting.plot_land` reads them)."""
    if land is None or land.is_empty:
        return np.zeros((0, 2))
    polygons = getattr(land, "geoms", [land])
    rings = [np.asarray(p.exterior.coords) for p in polygons if hasattr(p, "exterior")]
    gap = np.full((1, 2), np.nan)
    return np.vstack([part for ring in rings for part in (ring[:, :2], gap)])


def _write_land(ds: netCDF4.Dataset, land) -> None:
    """The land the walls bound (a coastline's, or islands drawn as wall rings), for shading
    it on maps."""
    outline = land_outlines(land)
    if not len(outline):
        return
    ds.createDimension("land_vertex", len(outline))
    for k, name in enumerate(("land_x", "land_y")):
        var = ds.createVariable(name, "f8", ("land_vertex",))
        var.long_name = f"land polygon outer rings, {name[-1]} (rings end with NaN)"
        var.units = "m"
        var[:] = outline[:, k]


def _records_before(path: Path, time: float | None) -> list[dict[str, np.ndarray]]:
    """Records of an existing output file at or before ``time`` (for a resumed run)."""
    if time is None or not path.exists():
        return []
    with netCDF4.Dataset(path) as ds:
        times = ds["time"][:]
        count = int(np.searchsorted(times, time * (1 + 1e-12) + 1e-9, side="right"))
        names = [name for name in RECORD_VARIABLES if name in ds.variables]
        return [{name: np.asarray(ds[name][k, ...]) for name in names} for k in range(count)]


def create_dataset(
    path: Path, resuming: bool, overwrite: bool
) -> tuple[netCDF4.Dataset, Path | None]:
    """A new NetCDF-4 file for ``path`` and the temporary name it has until
    :func:`commit_dataset` (None: it is written at ``path`` itself).

    A resumed file is built under a temporary name, so the file it replaces stays whole until
    the rename; otherwise an existing file is refused unless ``overwrite``.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    if resuming and path.exists():
        temporary = path.with_name(path.name + LONGEST_SUFFIX)
        return netCDF4.Dataset(temporary, "w", format="NETCDF4"), temporary
    if path.exists() and not overwrite:
        raise OutputError(
            f"{path}: exists already; give another name, or overwrite=True to replace it"
        )
    return netCDF4.Dataset(path, "w", format="NETCDF4"), None


def commit_dataset(ds: netCDF4.Dataset, temporary: Path | None, path: Path) -> None:
    """Flush ``ds`` and, if it was built under a temporary name, rename it over ``path``."""
    ds.sync()
    if temporary is not None:
        os.replace(temporary, path)


def check_resume_target(
    role: str, path: Path, run_id: str, records: int, time: float, config_toml: str | None = None
) -> None:
    """OutputError unless ``path`` is the file a checkpoint of run ``run_id`` continues: it
    exists, names that run, and holds at least the ``records`` the run had written, none after
    the checkpoint's ``time`` (s). A checkpoint of format 1 names no run; its output must then
    hold the same configuration (``config_toml``)."""
    fresh = (
        f"resume with --out NEW.nc to start a new file holding the records from t = {time:g} s on"
    )
    if not path.exists():
        raise OutputError(f"{role} {path}: missing; the checkpoint continues it. To go on, {fresh}")
    try:
        with netCDF4.Dataset(path) as ds:
            attributes = {k: ds.getncattr(k) for k in ds.ncattrs()}
            times = np.asarray(ds["time"][:], dtype=float)
    except (OSError, KeyError, IndexError, RuntimeError) as exc:
        raise OutputError(
            f"{role} {path}: cannot be read ({exc}); it is not continued. To go on, {fresh}"
        ) from None
    if run_id:
        other = attributes.get("run_id")
        if other != run_id:
            raise OutputError(
                f"{role} {path}: written by another run (run_id {other or 'none'}; the "
                f"checkpoint's run is {run_id}); it is left as it is. To go on, {fresh}"
            )
    elif config_toml is not None and attributes.get("config") != config_toml:
        raise OutputError(
            f"{role} {path}: its configuration differs from the checkpoint's; it is left as it "
            f"is. To go on, {fresh}"
        )
    late = int(np.count_nonzero(times[:records] > time * (1 + 1e-12) + 1e-9))
    if len(times) < records or late:
        raise OutputError(
            f"{role} {path}: holds {len(times)} records, {late} of them after the checkpoint, "
            f"but the run had written {records} by t = {time:g} s; it is not the file the "
            f"checkpoint continues and is left as it is. To go on, {fresh}"
        )

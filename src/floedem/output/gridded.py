"""Gridded output: SIMIP-named ice fields (siconc, sithick, sivol, siu, siv, sidivvel, sishevel,
sistressave, sistressmax) and the paper's kernel fields on a regular grid.

Written as the run goes, one time record per snapshot, in a CF-1.10 NetCDF file with
dimensions (time, y, x); see :mod:`floedem.analysis.gridding` for what each field means and
``docs/output.md`` for their SIMIP and CICE names. Units: SI.
When the model has a map projection, the file also holds the 2-D ``lon``/``lat`` (degrees) of
the cell centres and the CF grid-mapping variable ``crs``, which every field names.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import netCDF4
import numpy as np

from floedem.analysis.bonds import damage_grid
from floedem.analysis.gridding import (
    RegularGrid,
    contact_stress_fields,
    grid_snapshot,
    ice_area_mean,
    ice_volume_per_area,
)
from floedem.output.netcdf import (
    DTYPES,
    GRID_MAPPING,
    RecordCount,
    check_dtype,
    check_variables,
    commit_dataset,
    create_dataset,
    write_grid_mapping,
    write_provenance,
)
from floedem.output.schema import GRID_VARIABLES, STRESS_FIELDS
from floedem.refreezing import refreezing_of
from floedem.thermodynamics import thermodynamics_of
from floedem.timeaxis import run_origin, write_time_variable

if TYPE_CHECKING:
    from floedem.simulation import Simulation


def grid_for(simulation: Simulation, spacing: float) -> RegularGrid:
    """A grid of cell size ``spacing`` covering the walls and the initial ice."""
    model = simulation.model
    points = [model.state.position[model.state.active]]
    if model.walls.count:
        points += [model.walls.segments[:, :2], model.walls.segments[:, 2:]]
    pts = np.vstack(points)
    margin = 0.5 * float(model.state.diameter.max())
    (x0, y0), (x1, y1) = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    return RegularGrid.covering(x0, x1, y0, y1, spacing)


class GriddedWriter(RecordCount):
    """Append gridded fields to ``path`` at every scheduled time; flushed after each record.

    An existing file is refused unless ``overwrite`` or resuming (``resume_time``: the records
    up to then are kept, in a file rebuilt under a temporary name and renamed over the old).
    ``run_id`` is stored as an attribute, as in the particle output.

    Args:
        variables: the gridded fields to write (names of ``GRID_VARIABLES``; default all the
            gridding makes).
        dtype: precision of the fields, "float64" (default) or "float32".
        metadata: the run's metadata (its ``start`` dates the time axis); default that of the
            simulation's particle writer (role "output"), if it has one.
        config_toml: the run's configuration, stored as the ``config`` attribute; default the
            particle writer's.
    """

    role = "grid"
    """The name checkpoints give this writer's file."""

    def __init__(
        self,
        path: str | Path,
        spacing: float,
        kernel_radius: float | None = None,
        resume_time: float | None = None,
        keep=None,
        overwrite: bool = False,
        run_id: str = "",
        variables: Sequence[str] | None = None,
        dtype: str = "float64",
        metadata: dict | None = None,
        config_toml: str | None = None,
    ) -> None:
        self.path = Path(path)
        self.overwrite = overwrite
        self.run_id = run_id
        self.spacing = spacing
        self.kernel_radius = kernel_radius
        self.resume_time = resume_time
        self.keep = keep
        self.variables = check_variables(variables, tuple(GRID_VARIABLES), "GriddedWriter")
        self.dtype = check_dtype(dtype)
        self.metadata = metadata
        self.config_toml = config_toml
        self._ds: netCDF4.Dataset | None = None
        self._records: int | None = None
        self._last = math.nan

    def open(self, simulation: Simulation) -> None:
        previous = _previous_grid(self.path) if self.resume_time is not None else None
        if previous is not None:  # a resumed run keeps the grid and kernel it started with
            self.grid, self.kernel_radius = previous
        else:
            self.grid = grid_for(simulation, self.spacing)
        if self.kernel_radius is None:
            self.kernel_radius = float(simulation.model.state.diameter.max())
        kept = _records_before(self.path, self.resume_time)
        if self.keep is not None:
            kept = [r for r in kept if self.keep(r[0])]
        ds, temporary = create_dataset(self.path, self.resume_time is not None, self.overwrite)
        particles = _particle_writer(simulation)
        metadata = self.metadata if self.metadata is not None else particles.get("metadata", {})
        config = self.config_toml if self.config_toml is not None else particles.get("config")
        write_time_variable(ds, *run_origin(metadata, simulation.model.forcing))
        self.projection = simulation.model.projection
        _write_grid_coordinates(ds, self.grid, self.projection)
        ds.Conventions = "CF-1.10"
        ds.title = "floedem gridded fields"
        write_provenance(ds, config)
        ds.grid_spacing = self.spacing
        ds.kernel_radius = self.kernel_radius
        for key in ("scenario", "start"):
            if key in metadata:
                ds.setncattr(key, str(metadata[key]))
        if self.run_id:
            ds.run_id = self.run_id
        self._ds = ds
        for record in kept:
            self._append(record)
        commit_dataset(ds, temporary, self.path)

    def _fields(self, simulation: Simulation):
        # particles that have left are NaN in output_fields, and the gridding skips them
        model = simulation.model
        gridded = grid_snapshot(model.state, self.grid, self.kernel_radius, model.projection)
        wanted = STRESS_FIELDS if self.variables is None else set(self.variables)
        if any(name in wanted for name in STRESS_FIELDS):
            for name, values in contact_stress_fields(model, self.grid).items():
                gridded[name] = (("y", "x"), values, GRID_VARIABLES[name])
        thermo = thermodynamics_of(simulation)
        if thermo is not None:
            for name, values in thermo_grid_fields(model, thermo, self.grid).items():
                gridded[name] = (("y", "x"), values, GRID_VARIABLES[name])
        if refreezing_of(simulation) is not None:
            gridded["bond_damage"] = (
                ("y", "x"), damage_grid(model, self.grid), GRID_VARIABLES["bond_damage"]
            )  # fmt: skip
        return simulation.clock.time, gridded

    def _append(self, record) -> None:
        time, gridded = record
        ds = self._ds
        k = len(ds.dimensions["time"])
        ds["time"][k] = time
        for name, var in gridded.data_vars.items():
            if self.variables is not None and name not in self.variables:
                continue
            if name not in ds.variables:
                out = ds.createVariable(
                    name, DTYPES[self.dtype], ("time", "y", "x"), zlib=True, complevel=1,
                    fill_value=np.nan,
                )  # fmt: skip
                for key, value in var.attrs.items():
                    out.setncattr(key, value)
                if self.projection is not None:
                    out.grid_mapping = GRID_MAPPING
                    out.coordinates = "lon lat"
            ds[name][k, :, :] = var.values
        ds.sync()
        self._last = time

    def write(self, simulation: Simulation) -> None:
        self._append(self._fields(simulation))

    def close(self, simulation: Simulation) -> None:
        if self._ds is None:
            return
        try:
            if simulation.clock.time != self._last:
                self.write(simulation)
        finally:
            self.records  # noqa: B018 (remember the count)
            self._ds.close()
            self._ds = None


def _particle_writer(simulation: Simulation) -> dict:
    """The metadata and configuration of the simulation's particle writer, if it has one."""
    for writer, _ in getattr(simulation, "writers", []):
        if getattr(writer, "role", None) == "output":
            return {"metadata": getattr(writer, "metadata", {}), "config": writer.config_toml}
    return {}


def _write_grid_coordinates(ds: netCDF4.Dataset, grid: RegularGrid, projection) -> None:
    """The x, y dimensions and coordinates and, with a projection, 2-D lon/lat and ``crs``."""
    ds.createDimension("y", grid.ny)
    ds.createDimension("x", grid.nx)
    for name, values in (("x", grid.x), ("y", grid.y)):
        v = ds.createVariable(name, "f8", (name,))
        v.units = "m"
        v.long_name = f"cell centre, {name} coordinate"
        v.standard_name = f"projection_{name}_coordinate"
        v.axis = name.upper()
        v[:] = values
    if projection is None:
        return
    write_grid_mapping(ds, projection)
    gx, gy = np.meshgrid(grid.x, grid.y)
    lon, lat = projection.to_lonlat(gx, gy)
    for name, values, units in (("lon", lon, "degrees_east"), ("lat", lat, "degrees_north")):
        v = ds.createVariable(name, "f8", ("y", "x"))
        v.units = units
        v.standard_name = "longitude" if name == "lon" else "latitude"
        v.long_name = f"cell centre, {v.standard_name}"
        v[:] = values


def _records_before(path: Path, time: float | None):
    """Gridded records of an earlier run at or before ``time`` (for a resumed run)."""
    if time is None or not path.exists():
        return []
    import xarray as xr

    with xr.open_dataset(path, decode_times=False) as ds:  # time in model seconds
        keep = ds.where(ds.time <= time + 1e-9, drop=True).load()
    keep = keep.drop_vars(["lon", "lat", GRID_MAPPING], errors="ignore")
    return [(float(t), keep.sel(time=t).drop_vars("time")) for t in keep.time.values]


def _previous_grid(path: Path) -> tuple[RegularGrid, float] | None:
    """The grid and kernel radius of an existing gridded file, if there is one."""
    if not path.exists():
        return None
    with netCDF4.Dataset(path) as ds:
        x, y = np.asarray(ds["x"][:]), np.asarray(ds["y"][:])
        spacing = float(ds.grid_spacing)
        radius = float(ds.kernel_radius)
    dx = float(x[1] - x[0]) if len(x) > 1 else spacing
    dy = float(y[1] - y[0]) if len(y) > 1 else spacing
    return RegularGrid(float(x[0]), float(y[0]), dx, dy, len(x), len(y)), radius


def thermo_grid_fields(model, thermo, grid: RegularGrid) -> dict[str, np.ndarray]:
    """The thermodynamics' gridded fields: means over the ice area (sisnthick, sitemptop) and
    the last step's mass tendencies per cell area (sidmass*, kg m-2 s-1)."""
    s = model.state
    out = {}
    for name, values in (("sisnthick", s.snow_depth), ("sitemptop", s.surface_temperature)):
        a = s.active & np.isfinite(values)  # a particle just formed has no T_s yet
        out[name] = ice_area_mean(
            s.position[a, 0], s.position[a, 1], s.diameter[a], s.concentration[a], values[a],
            grid,
        )  # fmt: skip
    a = s.active
    rho = model.parameters.ice.ice_density
    rates = thermo.rates if thermo.rates is not None else np.zeros((s.size, 3))
    x, y, d, n = s.position[a, 0], s.position[a, 1], s.diameter[a], s.concentration[a]
    basal, top = rates[a, 0], rates[a, 1]
    for name, rate in (
        ("sidmassgrowthbot", np.maximum(basal, 0.0)),
        ("sidmassmeltbot", np.minimum(basal, 0.0)),
        ("sidmassmelttop", -top),
    ):
        out[name] = rho * ice_volume_per_area(x, y, d, n, rate, grid)  # m/s over the floes
    per_disk = rates[a, 2] / (0.25 * np.pi * d * d)  # kg s-1 over each disk's area
    out["sidmassgrowthwat"] = ice_volume_per_area(x, y, d, np.ones_like(d), per_disk, grid)
    return out

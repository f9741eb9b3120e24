"""Configuration of forcing from NetCDF files: what a scenario's ``[forcing]`` section can hold.

Units: the files' own (their ``units`` attributes, converted to m/s for velocities and m for
SSH; ``units`` declares them for files without), then times ``scale``. Each settings model is
validated on construction (unknown keys and bad values raise :class:`pydantic.ValidationError`
naming the key and what is allowed; :func:`floedem.config.load_config` turns them into one line
per problem) and builds the objects :class:`floedem.Model` takes::

    wind = WindFileSettings(files="era5/2021-01-*.nc")
    current = CurrentFileSettings(files="cmems/*.nc", tilt="ssh")
    projection = MapProjection(lon_0=120.5, lat_0=39.0)
    model = Model(
        state,
        wind=wind.field(projection, origin="2021-01-15"),
        current=current.field(projection, origin="2021-01-15"),
        tilt=current.surface_tilt(projection, origin="2021-01-15"),
        coriolis="latitude",
        projection=projection,
    )

In TOML, e.g.::

    [forcing.wind_file]
    files = "era5/2021-01-*.nc"       # a path, a glob, or a list of them
    [forcing.current_file]
    files = ["cmems/jan.nc", "cmems/feb.nc"]
    u = "uo"                          # optional: variable and coordinate names
    units = { u = "cm s-1", v = "cm s-1" }  # only for variables whose files have no units
    max_gap_hours = 12.0              # refuse longer gaps between records (default 3 spacings)
    tilt = "ssh"                      # "ssh", "geostrophic" or "none"
"""

from __future__ import annotations

import math
from datetime import datetime
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator, model_validator

from floedem.forcing.fields import SurfaceTilt
from floedem.forcing.file_units import parse_units
from floedem.forcing.gridded import (
    DEFAULT_LOOKUP_REFINEMENT,
    GriddedField,
    SeaSurfaceHeightTilt,
    to_datetime64,
)
from floedem.parameters import Settings
from floedem.setup.projection import MapProjection
from floedem.units import HOUR

DEFAULT_LAND_FILL = 2
"""Grid cells of "sea over land" fill by default: ocean-model files mask land with NaN, and ice
touching the coast samples grid cells with a land corner."""


class ForcingFileSettings(Settings):
    """NetCDF files of a vector field: where they are and, optionally, what things are called."""

    files: str | list[str] = Field(
        description="A NetCDF file, a glob pattern ('era5/*.nc') or a list of them."
    )
    u: str | None = Field(None, description="Eastward (or x) component; unset: detected.")
    v: str | None = Field(None, description="Northward (or y) component; unset: detected.")
    time: str | None = Field(None, description="Time coordinate; unset: time or valid_time.")
    x: str | None = Field(
        None, description="Longitude (1-D or 2-D) or projected x coordinate; unset: detected."
    )
    y: str | None = Field(
        None, description="Latitude (1-D or 2-D) or projected y coordinate; unset: detected."
    )
    depth: str | None = Field(None, description="Depth dimension (its surface level is used).")
    scale: float = Field(
        1.0, description="Further factor applied to the velocities after their units (-), not 0."
    )
    units: dict[str, str] | None = Field(
        None,
        description="Units of variables (u, v; ssh for a current's SSH) or projected "
        "coordinates (x, y) whose files have no units attribute, e.g. {u = 'km h-1', v = "
        "'km h-1'}.",
    )
    max_gap_hours: float | None = Field(
        None,
        gt=0,
        description="Longest gap between records (h); unset: 3 times their median spacing.",
    )
    vectors: Literal["auto", "east_north", "grid"] = Field(
        "auto",
        description="Components: 'auto' (east/north on lon/lat grids; on projected and "
        "curvilinear grids by the CF standard names, else along a projected grid's x/y and "
        "east/north on a curvilinear one), 'east_north' or 'grid' (along the file grid's axes).",
    )
    lookup_refinement: int = Field(
        DEFAULT_LOOKUP_REFINEMENT,
        ge=1,
        le=64,
        description="Lookup nodes per source grid spacing (all grids but the plane's).",
    )
    land_fill: int = Field(
        DEFAULT_LAND_FILL,
        ge=0,
        le=64,
        description="Grid cells the data are extended into missing (NaN, land) nodes; 0: none.",
    )

    @field_validator("files")
    @classmethod
    def _some_files(cls, value):
        entries = [value] if isinstance(value, str) else value
        if not entries or not all(isinstance(e, str) and e.strip() for e in entries):
            raise ValueError("must be a non-empty path or glob, or a non-empty list of them")
        return value

    @field_validator("scale")
    @classmethod
    def _nonzero(cls, value):
        if value == 0.0 or not math.isfinite(value):
            raise ValueError("must be a finite number other than 0")
        return value

    @field_validator("units")
    @classmethod
    def _unit_keys(cls, value):
        if value is None:
            return value
        unknown = sorted(set(value) - set(cls.unit_keys))
        if unknown:
            raise ValueError(
                f"unknown key(s) {', '.join(unknown)}; allowed: {', '.join(cls.unit_keys)}"
            )
        for key, text in value.items():
            parse_units(text, f"units.{key}")
        return value

    def names(self) -> dict[str, str]:
        """The names given explicitly, for :meth:`GriddedField.from_files`."""
        keys = ("u", "v", "time", "x", "y", "depth")
        return {k: getattr(self, k) for k in keys if getattr(self, k) is not None}

    def max_gap(self) -> float | None:
        """The longest gap between records (s), or None for the default."""
        return None if self.max_gap_hours is None else self.max_gap_hours * HOUR

    field_kind: ClassVar[str] = "wind"
    unit_keys: ClassVar[tuple[str, ...]] = ("u", "v", "x", "y")

    def field(
        self,
        projection: MapProjection | None = None,
        origin: str | np.datetime64 | datetime | None = None,
    ) -> GriddedField:
        """The gridded field these settings name (files indexed, nothing read yet)."""
        return GriddedField.from_files(
            self.files,
            self.field_kind,
            projection=projection,
            names=self.names(),
            scale=self.scale,
            origin=origin,
            vectors=self.vectors,
            lookup_refinement=self.lookup_refinement,
            land_fill=self.land_fill,
            units={k: v for k, v in (self.units or {}).items() if k != "ssh"},
            max_gap=self.max_gap(),
        )


class WindFileSettings(ForcingFileSettings):
    """10 m wind from files (ERA5 u10/v10, or eastward_wind/northward_wind)."""

    field_kind: ClassVar[str] = "wind"


class CurrentFileSettings(ForcingFileSettings):
    """Surface ocean current (CMEMS uo/vo) and, optionally, sea-surface height for the tilt."""

    field_kind: ClassVar[str] = "current"
    unit_keys: ClassVar[tuple[str, ...]] = ("u", "v", "ssh", "x", "y")
    tilt: Literal["ssh", "geostrophic", "none"] = Field(
        "ssh",
        description="Sea-surface tilt: 'ssh' (-g grad of the SSH in the files), 'geostrophic' "
        "(balancing the current) or 'none'.",
    )
    ssh: str | None = Field(None, description="SSH variable; unset: zos, ssh, ... detected.")
    ssh_files: str | list[str] | None = Field(
        None, description="Files of the SSH if not those of the current."
    )
    ssh_scale: float = Field(
        1.0, description="Further factor applied to the SSH after its units (-), not 0."
    )

    @field_validator("ssh_scale")
    @classmethod
    def _nonzero_ssh(cls, value):
        if value == 0.0 or not math.isfinite(value):
            raise ValueError("must be a finite number other than 0")
        return value

    @model_validator(mode="after")
    def _ssh_for_tilt(self) -> CurrentFileSettings:
        if self.tilt != "ssh" and (self.ssh is not None or self.ssh_files is not None):
            raise ValueError(
                f"ssh / ssh_files are used only with tilt = 'ssh' (tilt = {self.tilt!r})"
            )
        return self

    def surface_tilt(
        self,
        projection: MapProjection | None = None,
        origin: str | np.datetime64 | datetime | None = None,
    ) -> SurfaceTilt | SeaSurfaceHeightTilt:
        """The tilt term: from the SSH in the files, geostrophic, or none."""
        if self.tilt != "ssh":
            return SurfaceTilt(self.tilt)
        names = {k: v for k, v in self.names().items() if k not in ("u", "v")}
        if self.ssh is not None:
            names["ssh"] = self.ssh
        units = {k: v for k, v in (self.units or {}).items() if k not in ("u", "v")}
        return SeaSurfaceHeightTilt.from_files(
            self.ssh_files if self.ssh_files is not None else self.files,
            projection=projection,
            names=names,
            scale=self.ssh_scale,
            origin=origin,
            lookup_refinement=self.lookup_refinement,
            land_fill=self.land_fill,
            units=units,
            max_gap=self.max_gap(),
        )


class ForcingStart(Settings):
    """The date and time of model time 0, for files with dates."""

    start: str | None = Field(
        None, description="ISO date and time of model time 0; unset: the first record's."
    )

    @field_validator("start")
    @classmethod
    def _is_date(cls, value):
        if value is not None:
            to_datetime64(value, "start")
        return value

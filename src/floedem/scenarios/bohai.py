"""A real-sea example: ice in a Liaodong Bay-like sea, driven by files. Units: m, s, degrees.

Everything comes from files, as it would for a user's own sea: the coastline and the open sea
from GeoJSON, the initial ice (concentration and thickness) from a NetCDF field, the 10 m wind
from ERA5-style files, the surface current and sea-surface height from CMEMS-style files (one
per day). The model plane is a transverse Mercator projection centred on the bay; the Coriolis
parameter follows each particle's latitude; the tilt is -g grad(SSH).

The example's files are small synthetic ones shipped with floedem (written by
``tools/make_bohai_example.py``): a winter northerly over a tidal (M2) current. To run a real
case, point ``domain.coastline``, ``domain.ice_file``, ``forcing.wind_file.files`` and
``forcing.current_file.files`` at your own files (see docs/real-seas.md).
"""

from __future__ import annotations

import math
from importlib.resources import files
from typing import Literal

from pydantic import Field, model_validator

from floedem.errors import InputError
from floedem.forcing_settings import CurrentFileSettings, WindFileSettings
from floedem.geography import Coastline, default_tolerance
from floedem.initial_ice import ICE_EDGE_CONCENTRATION, ice_from_field
from floedem.model import Model
from floedem.parameters import ModelParameters
from floedem.projection import MapProjection
from floedem.scenarios.common import DAY, Scenario, Settings

DATA = files("floedem.scenarios") / "data" / "bohai"
"""The example's shipped input files."""

EXAMPLE_START = "2026-01-10T00:00:00"
"""Model time 0 of the example: the first record of its files."""


def example_file(name: str) -> str:
    """Path of one of the example's shipped files."""
    return str(DATA / name)


class BohaiDomain(Settings):
    """Coastline, initial ice and map projection."""

    coastline: str = Field(
        default_factory=lambda: example_file("coast.geojson"),
        description="Coastline file (GeoJSON or shapefile, lon/lat): land polygons, and lines "
        "with property boundary = 'open' for the open sea.",
    )
    ice_file: str = Field(
        default_factory=lambda: example_file("ice.nc"),
        description="NetCDF ice concentration and thickness (siconc/sithick or CF names).",
    )
    concentration_name: str | None = Field(
        None, description="Concentration variable; unset: detected."
    )
    thickness_name: str | None = Field(None, description="Thickness variable; unset: detected.")
    diameter: float = Field(2000.0, gt=0, description="Particle diameter D (m).")
    concentration_threshold: float = Field(
        ICE_EDGE_CONCENTRATION,
        ge=0,
        lt=1,
        description="No particle where the concentration is below this (-).",
    )
    lattice: Literal["square", "hexagonal"] = Field("square", description="Particle lattice.")
    simplify_tolerance: float | None = Field(
        None, gt=0, description="Coastline simplification (m); unset: a quarter of D."
    )
    lon_0: float = Field(120.9, ge=-180, le=360, description="Projection centre, longitude (deg).")
    lat_0: float = Field(39.85, gt=-90, lt=90, description="Projection centre, latitude (deg).")
    crs: str | None = Field(
        None, description="A projected CRS instead (EPSG code, PROJ string); unset: lon_0/lat_0."
    )


class BohaiForcing(Settings):
    """Wind, current and sea-surface height from files; Coriolis from latitude."""

    start: str = Field(EXAMPLE_START, description="Date and time of model time 0 (ISO 8601).")
    wind_file: WindFileSettings = Field(
        default_factory=lambda: WindFileSettings(files=example_file("era5_wind.nc")),
        description="10 m wind files.",
    )
    current_file: CurrentFileSettings | None = Field(
        default_factory=lambda: CurrentFileSettings(files=example_file("cmems_cur_*.nc")),
        description="Surface current (and SSH) files; unset: ocean at rest, no tilt.",
    )
    coriolis: Literal["latitude", "none"] = Field(
        "latitude", description="'latitude' (f = 2 Omega sin(lat) per particle) or 'none'."
    )

    @model_validator(mode="after")
    def _start_is_a_date(self) -> BohaiForcing:
        import numpy as np

        try:
            np.datetime64(self.start)
        except ValueError:
            raise ValueError(
                f"start = {self.start!r}: not an ISO 8601 date and time (e.g. {EXAMPLE_START!r})"
            ) from None
        return self


def bohai(
    days: float = 3.0,
    output_interval: float = 3.0 * 3600.0,
    dt: float | str | None = None,
    search: str = "cells",
    skin: float | None = None,
    parameters: ModelParameters | None = None,
    domain: BohaiDomain | None = None,
    forcing: BohaiForcing | None = None,
) -> Scenario:
    """The real-sea example (or a user's sea, given their files in ``domain``/``forcing``)."""
    if days <= 0 or not math.isfinite(days):
        raise InputError(f"days: {days!r}; must be > 0")
    if dt == "paper":
        raise InputError("time.time_step: 'paper' — this case is not in the paper; use 'auto'")
    domain = domain or BohaiDomain()
    forcing = forcing or BohaiForcing()
    parameters = parameters or ModelParameters()
    projection = (
        MapProjection(crs=domain.crs)
        if domain.crs
        else MapProjection(lon_0=domain.lon_0, lat_0=domain.lat_0)
    )
    tolerance = domain.simplify_tolerance or default_tolerance(domain.diameter)
    coast = Coastline.from_file(domain.coastline, projection, tolerance=tolerance)
    walls = coast.walls()
    state = ice_from_field(
        domain.ice_file,
        domain.diameter,
        area=coast.sea_polygon(coast.bounds()),
        projection=projection,
        coastline=coast,
        walls=walls,
        concentration_name=domain.concentration_name,
        thickness_name=domain.thickness_name,
        threshold=domain.concentration_threshold,
        lattice=domain.lattice,
        ice_density=parameters.ice.ice_density,
    )
    start = forcing.start
    wind = forcing.wind_file.field(projection, origin=start)
    current = tilt = None
    if forcing.current_file is not None:
        current = forcing.current_file.field(projection, origin=start)
        tilt = forcing.current_file.surface_tilt(projection, origin=start)
    model = Model(
        state,
        parameters,
        walls=walls,
        open_boundaries=coast.open_boundaries(),
        wind=wind,
        current=current,
        tilt=tilt,
        coriolis="latitude" if forcing.coriolis == "latitude" else 0.0,
        search=search,
        skin=skin,
        projection=projection,
    )
    return Scenario(
        name="bohai-example",
        model=model,
        stop_time=days * DAY,
        output_interval=output_interval,
        dt=dt,
        metadata={"scenario": "bohai-example", "start": start},
    )

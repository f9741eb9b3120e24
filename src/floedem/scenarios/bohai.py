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

import numpy as np
from pydantic import Field, model_validator
from shapely.geometry import Polygon

from floedem.errors import InputError
from floedem.forcing.settings import DEFAULT_LAND_FILL, CurrentFileSettings, WindFileSettings
from floedem.model import Model
from floedem.parameters import ModelParameters, Settings
from floedem.scenarios.common import Scenario, ScenarioSpec
from floedem.setup.geography import Coastline, default_tolerance
from floedem.setup.initial_ice import (
    ICE_EDGE_CONCENTRATION,
    ICE_UNIT_KEYS,
    ThicknessSource,
    ice_in_polygon,
    read_ice_field,
)
from floedem.setup.projection import MapProjection
from floedem.state import ParticleState
from floedem.units import DAY

DATA = files("floedem.scenarios") / "data" / "bohai"
"""The example's shipped input files."""

EXAMPLE_START = "2026-01-10T00:00:00"
"""Model time 0 of the example: the first record of its files."""


def example_file(name: str) -> str:
    """Path of one of the example's shipped files."""
    return str(DATA / name)


class BohaiDomain(Settings):
    """Coastline, initial ice and map projection."""

    coastline: str | list[str | dict[str, str | bool]] = Field(
        default_factory=lambda: example_file("coast.geojson"),
        description="Coastline file(s) (GeoJSON, shapefile, GeoPackage, ... read with pyogrio; "
        "lon/lat or a CRS the file states): land polygons, and lines with property boundary = "
        "'open' for the open sea. A list for several; 'file.gpkg:layer' or "
        "{file = ..., layer = ..., open = true} for a layer.",
    )
    clip: tuple[float, float, float, float] | None = Field(
        None,
        description="Cut the coastline to this lon/lat box (lon_min, lat_min, lon_max, "
        "lat_max) (deg), e.g. a sea out of a global GSHHG or Natural Earth layer.",
    )
    clip_sides: Literal["open", "none"] = Field(
        "open",
        description="With clip: 'open' (the box's sides at sea are open boundaries) or 'none'.",
    )
    ice_file: str | None = Field(
        default_factory=lambda: example_file("ice.nc"),
        description="NetCDF ice concentration and thickness (siconc/sithick or CF names); "
        "unset: uniform ice in ice_polygon.",
    )
    ice_polygon: list[tuple[float, float]] | None = Field(
        None,
        description="Instead of ice_file: the ice edge as (lon, lat) corners (deg), with "
        "uniform ice_concentration and ice_thickness inside.",
    )
    ice_concentration: float = Field(
        0.8, gt=0, le=1, description="Concentration N (-) of the ice in ice_polygon."
    )
    ice_thickness: float = Field(
        0.2, gt=0, description="Thickness h (m) of the ice in ice_polygon."
    )
    concentration_name: str | None = Field(
        None, description="Concentration variable; unset: detected."
    )
    thickness_name: str | None = Field(
        None,
        description="Thickness variable (or a ratio such as 'hi/aice', a thickness); unset: "
        "detected.",
    )
    ice_thickness_kind: Literal["thickness", "volume_per_area"] | None = Field(
        None,
        description="What the thickness variable holds: the floes' 'thickness' (SIMIP sithick) "
        "or ice 'volume_per_area' of the cell (CICE hi, SIMIP sivol; divided by the "
        "concentration); unset: from the name or cell_methods (ambiguous names are refused).",
    )
    ice_concentration_of: Literal["sea", "disk"] = Field(
        "sea",
        description="What ice_file's concentration c is a fraction of: 'sea' (as CICE aice; "
        "the particles get N = c / packing fraction, capped at 1, and the chart's ice volume "
        "per sea area) or 'disk' (N = c, each particle's own floe coverage).",
    )
    thickness: float | None = Field(
        None,
        gt=0,
        description="Thickness (m) for an ice_file of concentration only (satellite charts); "
        "unset: the file's (or thickness_file's) thickness variable.",
    )
    thickness_law: Literal["uniform", "concentration"] = Field(
        "uniform",
        description="With thickness: 'uniform' (h = thickness) or 'concentration' "
        "(h = thickness * N, thinner towards the ice edge).",
    )
    thickness_file: str | None = Field(
        None,
        description="A NetCDF file with the thickness (thickness_name, ice_thickness_kind "
        "apply) when ice_file has concentration only; unset: ice_file.",
    )
    ice_time: str | None = Field(
        None,
        description="Use the ice_file record nearest this date (ISO 8601); unset: nearest "
        "forcing.start.",
    )
    ice_time_index: int | None = Field(
        None,
        description="Instead of ice_time: the index of the ice_file record (0 the first), for "
        "files whose times are not dates.",
    )
    ice_units: dict[str, str] | None = Field(
        None,
        description="Units of ice_file variables that have no units attribute, e.g. "
        "{thickness = 'cm'}; keys concentration ('1' or '%'), thickness, x, y.",
    )
    diameter: float = Field(3000.0, gt=0, description="Particle diameter D (m).")
    land_fill: int = Field(
        DEFAULT_LAND_FILL,
        ge=0,
        le=64,
        description="Grid cells the ice field is extended into missing (NaN, land) nodes.",
    )
    concentration_threshold: float = Field(
        ICE_EDGE_CONCENTRATION,
        ge=0,
        lt=1,
        description="No particle where the concentration is below this (-).",
    )
    lattice: Literal["square", "hexagonal"] = Field("square", description="Particle lattice.")
    repair_coastline: bool = Field(
        False,
        description="Repair invalid (e.g. self-intersecting) coastline polygons with "
        "shapely.make_valid instead of refusing them.",
    )
    simplify_tolerance: float | None = Field(
        None, gt=0, description="Coastline simplification (m); unset: a quarter of D."
    )
    region: tuple[float, float, float, float] | None = Field(
        None,
        description="Model sea as a lon/lat box (lon_min, lat_min, lon_max, lat_max) (deg); "
        "unset: the coastline file's lon/lat bounding box.",
    )
    lon_0: float = Field(120.9, ge=-180, le=360, description="Projection centre, longitude (deg).")
    lat_0: float = Field(39.85, gt=-90, lt=90, description="Projection centre, latitude (deg).")
    crs: str | None = Field(
        None, description="A projected CRS instead (EPSG code, PROJ string); unset: lon_0/lat_0."
    )

    @model_validator(mode="after")
    def _one_ice_source(self) -> BohaiDomain:
        if (self.ice_file is None) == (self.ice_polygon is None):
            raise ValueError(
                "give the initial ice either as ice_file or as ice_polygon (set the other to "
                "'none')"
            )
        if self.thickness is not None and self.thickness_file is not None:
            raise ValueError("give thickness or thickness_file, not both")
        if self.ice_time is not None and self.ice_time_index is not None:
            raise ValueError("give ice_time or ice_time_index, not both")
        if self.ice_polygon is not None and len(self.ice_polygon) < 3:
            raise ValueError(f"ice_polygon: {len(self.ice_polygon)} corners; needs at least 3")
        unknown = sorted(set(self.ice_units or {}) - set(ICE_UNIT_KEYS))
        if unknown:
            raise ValueError(
                f"ice_units: unknown key(s) {', '.join(unknown)}; allowed: "
                f"{', '.join(ICE_UNIT_KEYS)}"
            )
        return self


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
        try:
            np.datetime64(self.start)
        except ValueError:
            raise ValueError(
                f"start = {self.start!r}: not an ISO 8601 date and time (e.g. {EXAMPLE_START!r})"
            ) from None
        return self


BOX_EDGE_POINTS = 64
"""Points per edge of a lon/lat box drawn in the plane (its edges are curves there)."""


def lonlat_bounds(coast: Coastline, projection: MapProjection) -> tuple[float, ...]:
    """The lon/lat bounding box (lon_min, lat_min, lon_max, lat_max) of a coastline (deg)."""
    points = [np.asarray(g.coords) for g in coast.open_lines + coast.lines]
    for polygon in coast.land.geoms:
        points.append(np.asarray(polygon.exterior.coords))
    xy = np.vstack(points)
    lon, lat = projection.to_lonlat(xy[:, 0], xy[:, 1])
    return float(lon.min()), float(lat.min()), float(lon.max()), float(lat.max())


def lonlat_box(projection: MapProjection, bounds: tuple[float, ...]) -> Polygon:
    """A lon/lat box (lon_min, lat_min, lon_max, lat_max) as a polygon in the plane (m)."""
    lon_min, lat_min, lon_max, lat_max = bounds
    if not (lon_min < lon_max and lat_min < lat_max):
        raise InputError(
            f"domain.region = {tuple(bounds)}: needs lon_min < lon_max and lat_min < lat_max"
        )
    t = np.linspace(0.0, 1.0, BOX_EDGE_POINTS, endpoint=False)
    lon = np.concatenate(
        [lon_min + t * (lon_max - lon_min), np.full_like(t, lon_max),
         lon_max - t * (lon_max - lon_min), np.full_like(t, lon_min)]
    )  # fmt: skip
    lat = np.concatenate(
        [np.full_like(t, lat_min), lat_min + t * (lat_max - lat_min),
         np.full_like(t, lat_max), lat_max - t * (lat_max - lat_min)]
    )  # fmt: skip
    x, y = projection.to_plane(lon, lat)
    return Polygon(np.column_stack([x, y]))


def _initial_ice(
    domain: BohaiDomain,
    parameters: ModelParameters,
    projection: MapProjection,
    coast: Coastline,
    walls,
    sea,
    start: str,
) -> tuple[ParticleState, dict[str, str]]:
    """The initial ice: a polygon of the domain's ice (lon, lat) or the ice of a gridded file
    (its record nearest ``domain.ice_time``, else ``start``), within the sea; and what was
    read, for the metadata."""
    if domain.ice_polygon is not None:
        lon, lat = np.asarray(domain.ice_polygon, dtype=float).T
        x, y = projection.to_plane(lon, lat)
        state = ice_in_polygon(
            Polygon(np.column_stack([x, y])).intersection(sea),
            domain.diameter,
            domain.ice_concentration,
            domain.ice_thickness,
            coastline=coast,
            walls=walls,
            lattice=domain.lattice,
            ice_density=parameters.ice.ice_density,
        )
        return state, {"ice_source": "domain.ice_polygon"}
    thickness = ThicknessSource(
        value=domain.thickness,
        law=domain.thickness_law,
        file=domain.thickness_file,
        name=domain.thickness_name,
        kind=domain.ice_thickness_kind,
    )
    reading = read_ice_field(
        domain.ice_file,
        domain.diameter,
        area=sea,
        projection=projection,
        coastline=coast,
        walls=walls,
        concentration_name=domain.concentration_name,
        thickness=thickness,
        threshold=domain.concentration_threshold,
        time=None if domain.ice_time_index is not None else (domain.ice_time or start),
        time_index=domain.ice_time_index,
        lattice=domain.lattice,
        ice_density=parameters.ice.ice_density,
        land_fill=domain.land_fill,
        units=domain.ice_units,
        concentration_of=domain.ice_concentration_of,
    )
    return reading.state, reading.metadata()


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
    coast = Coastline.from_file(
        domain.coastline,
        projection,
        tolerance=tolerance,
        repair=domain.repair_coastline,
        clip=domain.clip,
        clip_sides=domain.clip_sides,
    )
    walls = coast.walls()
    region = lonlat_box(projection, domain.region or lonlat_bounds(coast, projection))
    sea = coast.sea_polygon(region)
    start = forcing.start
    state, ice_metadata = _initial_ice(domain, parameters, projection, coast, walls, sea, start)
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
        metadata={"scenario": "bohai-example", "start": start, **ice_metadata},
        sea=sea,
    )


SPEC = ScenarioSpec(
    name="bohai-example",
    description="A Liaodong Bay-like sea: coastline, ice, wind, tide and SSH from shipped files",
    builder=bohai,
    domain=BohaiDomain,
    forcing=BohaiForcing,
    days=3.0,
    interval_hours=3.0,
    from_paper=False,
)

"""A January in a Liaodong Bay-like sea: ice that forms, drifts, ridges and thickens.

Units: m, s, K. The bohai-example's sea (coastline, open boundary, map projection) with
thermodynamics (:mod:`floedem.thermodynamics`) on from the start: hourly ERA5-style air
temperature, dew point, pressure, radiation and snowfall, and the 10 m wind of the same file;
a CMEMS-style daily mixed layer (at its freezing point in the bay, warmer towards the open sea);
the ocean at rest otherwise; a thin first cover at the head of the bay. Open water between the
particles freezes into new particles on a grid of the particle diameter. The air drag is
C_a = 0.0015 (free drift at about 2% of the wind), not Table 1's 0.015.

The shipped files are synthetic (written by ``tools/make_bohai_winter.py``): a January
climatology of the bay with four cold-air outbreaks. For a real winter, point
``forcing.wind_file.files`` and ``thermodynamics.atmosphere_files`` at ERA5 files and
``thermodynamics.ocean_files`` at CMEMS files (docs/real-seas.md).
"""

from __future__ import annotations

from importlib.resources import files

from pydantic import Field

from floedem.forcing.settings import CurrentFileSettings, WindFileSettings
from floedem.parameters import DragParameters, ModelParameters
from floedem.scenarios.bohai import BohaiDomain, BohaiForcing, bohai
from floedem.scenarios.common import Scenario, ScenarioSpec

DATA = files("floedem.scenarios") / "data" / "bohai_winter"
"""The scenario's shipped input files."""
WINTER_START = "2026-01-01T00:00:00"
"""Model time 0: the first hour of the files."""
WINTER_DAYS = 30.0


def winter_file(name: str) -> str:
    """Path of one of the scenario's shipped files."""
    return str(DATA / name)


class WinterDomain(BohaiDomain):
    """The bohai-example's sea with a thin first cover at the head of the bay."""

    ice_file: str | None = Field(
        default_factory=lambda: winter_file("ice_2026-01-01.nc"),
        description="NetCDF ice concentration and thickness (siconc/sithick or CF names); "
        "unset: uniform ice in ice_polygon.",
    )


class WinterForcing(BohaiForcing):
    """The 10 m wind of the ERA5-style file; the ocean at rest (no current, no tilt)."""

    start: str = Field(WINTER_START, description="Date and time of model time 0 (ISO 8601).")
    wind_file: WindFileSettings = Field(
        default_factory=lambda: WindFileSettings(files=winter_file("era5_2026-01.nc")),
        description="10 m wind files.",
    )
    current_file: CurrentFileSettings | None = Field(
        None, description="Surface current (and SSH) files; unset: ocean at rest, no tilt."
    )


def bohai_winter(**kwargs) -> Scenario:
    """The winter case (or a user's winter, given their files); arguments as
    :func:`floedem.scenarios.bohai.bohai`."""
    kwargs.setdefault("domain", WinterDomain())
    kwargs.setdefault("forcing", WinterForcing())
    kwargs.setdefault("days", WINTER_DAYS)
    case = bohai(**kwargs)
    case.name = "bohai-winter"
    case.metadata["scenario"] = "bohai-winter"
    return case


WINTER_AIR_DRAG = 0.0015
"""C_a of the winter case: free ice drifts at about 2% of the wind, as observed in the Bohai;
Table 1's 0.015 gives 6% (docs/model.md, the C_a question)."""


def winter_parameters(preset: str | None) -> ModelParameters:
    """The paper's parameters with C_a = 0.0015."""
    return ModelParameters(drag=DragParameters(air_drag_coefficient=WINTER_AIR_DRAG))


def winter_thermodynamics(preset: str | None) -> dict:
    """The ``[thermodynamics]`` defaults: on, from the shipped files, with freeze-up."""
    return {
        "enabled": True,
        "atmosphere_files": winter_file("era5_2026-01.nc"),
        "ocean_files": winter_file("cmems_sst_2026-01.nc"),
        "freeze_up_spacing": 3000.0,
        "dew_point": 255.0,
        "longwave": 200.0,
    }


def winter_refreezing(preset: str | None) -> dict:
    """The ``[refreezing]`` defaults: bonds form and thicken where the files' air freezes the
    water between particles and at the coast (docs/model.md, Sec. 13)."""
    return {"enabled": True}


SPEC = ScenarioSpec(
    name="bohai-winter",
    description="A January in a Liaodong Bay-like sea: ice forms, drifts, ridges and thickens "
    "(thermodynamics from ERA5/CMEMS-style files)",
    builder=bohai_winter,
    domain=WinterDomain,
    forcing=WinterForcing,
    days=WINTER_DAYS,
    interval_hours=6.0,
    from_paper=False,
    parameters=winter_parameters,
    thermodynamics=winter_thermodynamics,
    refreezing=winter_refreezing,
)

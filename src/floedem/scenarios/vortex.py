"""Case 2 of the paper (Sec. 3.2, after Flato 1993): ice in a vortex wind field. Units: m, s.

A 500 km x 500 km box with solid walls; its upper half is covered by ice (h = 0.2 m, N = 0.8,
D = 5 km); the wind is Flato's vortex about (250 km, 200 km), Eq. (11); the ocean is at rest;
f = 0; all other values from Table 1.
"""

from __future__ import annotations

import math

from pydantic import Field

from floedem.boundaries import Walls
from floedem.errors import InputError
from floedem.forcing.fields import UniformField, VortexField
from floedem.parameters import ModelParameters
from floedem.scenarios.common import (
    CommonForcing,
    IceCover,
    Scenario,
    ScenarioSpec,
    build_model,
    split_settings,
)
from floedem.units import DAY

PAPER_TIME_STEP = 6.0
"""The paper's time step for the vortex case (s)."""


class VortexDomain(IceCover):
    """The box and its ice cover (the upper part of the box)."""

    diameter: float = Field(5.0e3, gt=0, description="Initial particle diameter D (m), Sec. 3.2.")
    box_size: float = Field(500.0e3, gt=0, description="Side of the square box (m).")
    ice_fraction: float = Field(
        0.5, gt=0, le=1, description="Fraction of the box, from the top, covered by ice (-)."
    )


class VortexForcing(CommonForcing):
    """Flato's vortex wind, Eq. (11), over an ocean at rest."""

    x_centre: float = Field(250.0e3, description="Vortex centre, x (m).")
    y_centre: float = Field(200.0e3, description="Vortex centre, y (m).")
    angular_rate: float = Field(0.5e-3, ge=0, description="omega (1/s), Eq. (11).")
    circulation: float = Field(8.0e5, ge=0, description="lambda (m^2/s), Eq. (11).")
    current_speed: float = Field(0.0, description="Uniform current along +x (m/s).")


def vortex(
    days: float = 5.0,
    output_interval: float = 0.25 * DAY,
    dt: float | str | None = None,
    search: str = "cells",
    skin: float | None = None,
    parameters: ModelParameters | None = None,
    domain: VortexDomain | None = None,
    forcing: VortexForcing | None = None,
    **settings,
) -> Scenario:
    """The paper's vortex case; ``dt="paper"`` uses the paper's 6 s.

    ``settings`` are fields of :class:`VortexDomain` or :class:`VortexForcing`.
    """
    if days <= 0 or not math.isfinite(days):
        raise InputError(f"days: {days!r}; must be > 0")
    domain_kw, forcing_kw = split_settings(settings, VortexDomain, VortexForcing)
    domain = domain or VortexDomain(**domain_kw)
    forcing = forcing or VortexForcing(**forcing_kw)
    parameters = parameters or ModelParameters()
    size = domain.box_size
    model = build_model(
        domain,
        forcing,
        parameters,
        (0.0, size, (1.0 - domain.ice_fraction) * size, size),
        walls=Walls.box(0.0, 0.0, size, size),
        wind=VortexField(
            x_centre=forcing.x_centre,
            y_centre=forcing.y_centre,
            angular_rate=forcing.angular_rate,
            circulation=forcing.circulation,
        ),
        current=UniformField(forcing.current_speed, 0.0),
        search=search,
        skin=skin,
    )
    return Scenario(
        name="vortex",
        model=model,
        stop_time=days * DAY,
        output_interval=output_interval,
        dt=PAPER_TIME_STEP if dt == "paper" else dt,
        metadata={"scenario": "vortex"},
    )


SPEC = ScenarioSpec(
    name="vortex",
    description="Ice in Flato's vortex wind field, 500 km box (paper Sec. 3.2)",
    builder=vortex,
    domain=VortexDomain,
    forcing=VortexForcing,
    days=5.0,
    interval_hours=6.0,
)

"""An ice jam: a straight channel closed by a boom, loose ice driven against it. Units: m, s.

The channel runs along +x with banks at y = +-B/2 and a boom across it at x = 0; the loose ice
starts upstream of the boom (x < 0) and the current (and wind, if any) push it downstream.
Once it has packed against the boom and stopped, jam theory (docs/model.md, Sec. 11) predicts
its thickness: without bank friction h(x)^2 = h_0^2 + tau_s s / (K_p gamma_e), s the distance
downstream from the upstream edge of the jam; with bank friction the thickness approaches
h_eq = sqrt(tau_s B / (2 k_0 mu K_p gamma_e)).
"""

from __future__ import annotations

import math

from pydantic import Field

from floedem.boundaries import OpenBoundary, Walls
from floedem.errors import InputError
from floedem.forcing.fields import UniformField
from floedem.parameters import ContactParameters, DragParameters, ModelParameters
from floedem.scenarios.common import (
    CommonForcing,
    IceCover,
    Scenario,
    ScenarioSpec,
    build_model,
    split_settings,
)
from floedem.units import DAY

UPSTREAM_MARGIN = 0.2
"""Banks extend this fraction of the loose-ice length further upstream than the ice."""


class JamDomain(IceCover):
    """A straight channel closed by a boom at x = 0, and the loose ice upstream of it."""

    diameter: float = Field(1.0e3, gt=0, description="Initial particle diameter D (m).")
    concentration: float = Field(0.9, gt=0, le=1, description="Initial concentration N (-).")
    thickness: float = Field(0.5, gt=0, description="Initial thickness h (m).")
    width: float = Field(4.0e3, gt=0, description="Channel width B (m).")
    loose_length: float = Field(57.0e3, gt=0, description="Length of the loose ice (m).")


def jam_parameters(bank_friction: float | None, wind_speed: float) -> ModelParameters:
    """Table 1 parameters with C_a = 0.0015, and the given Coulomb coefficient at the walls.

    Without wind the current alone drives the ice and there is no air drag at all (still air
    would brake the approaching ice a little and change how hard it arrives at the boom).
    """
    return ModelParameters(
        contact=ContactParameters(wall_friction_coefficient=bank_friction),
        drag=DragParameters(air_drag_coefficient=0.0015 if wind_speed else 0.0),
    )


class JamForcing(CommonForcing):
    """Uniform current (and wind) towards the boom."""

    current_speed: float = Field(0.3, description="Current along +x (m/s).")
    wind_speed: float = Field(0.0, description="Wind along +x (m/s).")


def jam(
    days: float = 3.0,
    output_interval: float = 0.1 * DAY,
    dt: float | None = None,
    search: str = "cells",
    skin: float | None = None,
    parameters: ModelParameters | None = None,
    domain: JamDomain | None = None,
    forcing: JamForcing | None = None,
    bank_friction: float | None = 0.0,
    **settings,
) -> Scenario:
    """Loose ice driven by a uniform current (and wind) against a boom across a straight channel.

    ``settings`` are fields of :class:`JamDomain` or :class:`JamForcing`. Without
    ``parameters``, :func:`jam_parameters` gives them, with ``bank_friction`` the Coulomb
    coefficient at the banks and boom (0: frictionless, the wide-channel theory; None: as
    between particles).
    """
    if not (math.isfinite(days) and days > 0):
        raise InputError(f"jam: days = {days!r}; must be > 0")
    domain_kw, forcing_kw = split_settings(settings, JamDomain, JamForcing)
    domain = domain or JamDomain(**domain_kw)
    forcing = forcing or JamForcing(**forcing_kw)
    if domain.width < domain.diameter:
        raise InputError(
            f"jam: width ({domain.width} m) must be at least one diameter ({domain.diameter} m)"
        )
    if parameters is None:
        parameters = jam_parameters(bank_friction, forcing.wind_speed)
    half = 0.5 * domain.width
    start = -(1.0 + UPSTREAM_MARGIN) * domain.loose_length
    walls = Walls().add_polyline([(start, half), (0.0, half), (0.0, -half), (start, -half)])
    model = build_model(
        domain,
        forcing,
        parameters,
        (-domain.loose_length, 0.0, -half, half),
        walls=walls,
        wind=UniformField(forcing.wind_speed, 0.0),
        current=UniformField(forcing.current_speed, 0.0),
        open_boundaries=[OpenBoundary((start, -half), (start, half), (-1.0, 0.0))],
        search=search,
        skin=skin,
    )
    return Scenario(
        name="jam",
        model=model,
        stop_time=days * DAY,
        output_interval=output_interval,
        dt=dt,
        metadata={
            "scenario": "jam",
            "width_m": domain.width,
            "loose_length_m": domain.loose_length,
            "bank_friction": parameters.contact.wall_friction_coefficient
            if parameters.contact.wall_friction_coefficient is not None
            else parameters.contact.friction_coefficient,
        },
    )


def _check_wind(forcing: JamForcing, parameters: ModelParameters) -> list[str]:
    if forcing.wind_speed != 0.0 and parameters.drag.air_drag_coefficient == 0.0:
        return [
            f"forcing.wind_speed = {forcing.wind_speed}: the jam case has no air drag by "
            "default (drag.air_drag_coefficient = 0.0); set it too, e.g. 0.0015"
        ]
    return []


SPEC = ScenarioSpec(
    name="jam",
    description="Loose ice driven against a boom in a straight channel (jam theory check)",
    builder=jam,
    domain=JamDomain,
    forcing=JamForcing,
    days=3.0,
    interval_hours=2.4,
    from_paper=False,
    parameters=lambda preset: jam_parameters(0.0, JamForcing().wind_speed),
    check=_check_wind,
)

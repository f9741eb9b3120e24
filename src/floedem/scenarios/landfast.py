"""Landfast ice in a bay: a bonded cover frozen to the coast, an offshore wind that ramps up
until the cover breaks out. Units: m, s.

The bay runs along +x from its head (a coast at x = 0) to its mouth at x = L, between coasts at
y = 0 and y = B; past the mouth the sea is open (the ice leaves through an open boundary 2 L
beyond it). The cover is a square lattice of particles of diameter D, thickness h (optionally
varied by +-``thickness_spread``), every neighbour pair bonded with the bond law of ``[bonds]``
at the thinner particle's h, and the particles next to the coast bonded to it (``anchored``:
the head only, or the whole coast). The wind blows out of the bay, rising linearly from 0 to
``wind_max`` over ``ramp_days``.

Break-out estimate for the head-anchored cover (docs/model.md, Sec. 13.5): each row of n = L/D
particles hangs on its head bond; at rest (no water drag) the wind on a row, n rho_a C_a
(pi D^2/4) U^2, reaches the head bond's tensile strength sigma_t(w) w t_b at

    U* = sqrt(sigma_t(w) w t_b / (n rho_a C_a pi D^2 / 4)),

and every bond further out carries less. With the whole coast anchored, the side bonds share
the load in shear and the cover holds to a higher wind.
"""

from __future__ import annotations

import math
from typing import Literal

import numpy as np
from pydantic import Field

from floedem.boundaries import OpenBoundary, Walls
from floedem.errors import InputError
from floedem.forcing.fields import FunctionField, UniformField
from floedem.parameters import DragParameters, ModelParameters, bond_flexural_strength
from floedem.physics.bonds import scaled_strength
from floedem.scenarios.common import (
    CommonForcing,
    IceCover,
    Scenario,
    ScenarioSpec,
    build_model,
    split_settings,
)
from floedem.units import DAY

WIND_REFRESH = 600.0
"""The ramping wind is sampled every 10 minutes (s)."""
HEAD_WALL = 0
"""Index of the head's segment among the bay's walls (the ones ice freezes to when only the
head is anchored)."""


class LandfastDomain(IceCover):
    """A straight bay, its head at x = 0, and a bonded cover filling it."""

    diameter: float = Field(500.0, gt=0, description="Particle diameter D (m).")
    concentration: float = Field(1.0, gt=0, le=1, description="Concentration N (-).")
    thickness: float = Field(0.3, gt=0, description="Mean thickness h (m).")
    lattice: Literal["square", "hexagonal"] = Field(
        "square", description="Particle lattice: 'square' (rows along the bay) or 'hexagonal'."
    )
    length: float = Field(20.0e3, gt=0, description="Bay length L, head to mouth (m).")
    width: float = Field(20.0e3, gt=0, description="Bay width B (m).")
    thickness_spread: float = Field(
        0.3,
        ge=0,
        lt=1,
        description="Each particle's h is h (1 + s u), u uniform in [-1, 1] (seeded): "
        "uneven ice whose bonds break unevenly.",
    )
    anchored: Literal["head", "coast"] = Field(
        "coast", description="Where the cover is frozen to land: the bay's head, or its coast."
    )


class LandfastForcing(CommonForcing):
    """An offshore wind ramping up, still water."""

    wind_max: float = Field(30.0, ge=0, description="Wind speed at the end of the ramp (m/s).")
    ramp_days: float = Field(2.5, gt=0, description="Days over which the wind rises from 0.")


def landfast_parameters() -> ModelParameters:
    """Table 1 parameters with the observed C_a = 0.0015 (Table 1's 0.015 is for the paper's
    channel, docs/model.md), bonds at their defaults."""
    return ModelParameters(drag=DragParameters(air_drag_coefficient=0.0015))


def breakout_wind(domain: LandfastDomain, parameters: ModelParameters) -> float:
    """U* (m/s) at which the head bonds of a head-anchored, even cover break (module doc)."""
    b = parameters.bonds
    width = b.width_fraction * domain.diameter
    sigma_t = b.tensile_strength_ratio * float(
        scaled_strength(
            bond_flexural_strength(b), width, b.strength_reference_length,
            b.strength_scale_exponent,
        )
    )  # fmt: skip
    n = math.floor(domain.length / domain.diameter + 1e-9)
    area = math.pi / 4.0 * domain.diameter**2
    drag = parameters.ice.air_density * parameters.drag.air_drag_coefficient
    return math.sqrt(sigma_t * width * domain.thickness / (n * drag * area))


def landfast(
    days: float = 3.0,
    output_interval: float = 0.05 * DAY,
    dt: float | None = None,
    search: str = "cells",
    skin: float | None = None,
    parameters: ModelParameters | None = None,
    domain: LandfastDomain | None = None,
    forcing: LandfastForcing | None = None,
    **settings,
) -> Scenario:
    """A bonded cover in a bay and an offshore wind ramping up (module docstring).

    ``settings`` are fields of :class:`LandfastDomain` or :class:`LandfastForcing`. The bonds
    are made at the start by the ``[refreezing]`` section (its defaults for this case bond the
    cover and its coast; see ``SPEC``).
    """
    if not (math.isfinite(days) and days > 0):
        raise InputError(f"landfast: days = {days!r}; must be > 0")
    domain_kw, forcing_kw = split_settings(settings, LandfastDomain, LandfastForcing)
    domain = domain or LandfastDomain(**domain_kw)
    forcing = forcing or LandfastForcing(**forcing_kw)
    if parameters is None:
        parameters = landfast_parameters()
    d, length, width = domain.diameter, domain.length, domain.width
    if length < 2 * d or width < 2 * d:
        raise InputError(
            f"landfast: the bay ({length} m by {width} m) must be at least two diameters "
            f"({d} m) each way"
        )
    walls = Walls().add_polyline([(0.0, 0.0), (0.0, width)])  # the head: segment HEAD_WALL
    walls = walls.add_polyline([(0.0, width), (length, width)])
    walls = walls.add_polyline([(0.0, 0.0), (length, 0.0)])
    u_max, ramp = forcing.wind_max, forcing.ramp_days * DAY

    def wind(x, y, t):
        speed = u_max * min(1.0, max(t, 0.0) / ramp)
        return np.full(np.shape(x), speed), np.zeros(np.shape(x))

    model = build_model(
        domain,
        forcing,
        parameters,
        (0.0, length, 0.0, width),
        walls=walls,
        wind=FunctionField(wind, refresh_interval=WIND_REFRESH),
        current=UniformField(0.0, 0.0),
        open_boundaries=[OpenBoundary((3 * length, -width), (3 * length, 2 * width), (1.0, 0.0))],
        search=search,
        skin=skin,
    )
    if domain.anchored == "head":
        model.bondable_walls = np.array([HEAD_WALL])
    if domain.thickness_spread:
        s = model.state
        rng = np.random.default_rng(domain.seed)
        s.thickness[:] = domain.thickness * (
            1.0 + domain.thickness_spread * rng.uniform(-1.0, 1.0, s.size)
        )
        s.mass[:] = (
            parameters.ice.ice_density
            * s.thickness
            * s.concentration
            * (math.pi / 4.0 * s.diameter**2)
        )
    return Scenario(
        name="landfast",
        model=model,
        stop_time=days * DAY,
        output_interval=output_interval,
        dt=dt,
        metadata={
            "scenario": "landfast",
            "bay_length_m": length,
            "bay_width_m": width,
            "anchored": domain.anchored,
            "breakout_wind_head_m_s": breakout_wind(domain, parameters),
        },
    )


def _refreezing_defaults(preset: str | None) -> dict:
    return {"enabled": True, "initial": True, "form": False, "grow": False, "floe_ids": True}


SPEC = ScenarioSpec(
    name="landfast",
    description="A bonded landfast cover in a bay broken out by a ramping offshore wind",
    builder=landfast,
    domain=LandfastDomain,
    forcing=LandfastForcing,
    days=3.0,
    interval_hours=1.2,
    from_paper=False,
    parameters=lambda preset: landfast_parameters(),
    refreezing=_refreezing_defaults,
)

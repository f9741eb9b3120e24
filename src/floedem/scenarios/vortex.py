"""Case 2 of the paper (Sec. 3.2, after Flato 1993): ice in a vortex wind field. Units: m, s.

A 500 km x 500 km box with solid walls; its upper half is covered by ice (h = 0.2 m, N = 0.8,
D = 5 km); the wind is Flato's vortex about (250 km, 200 km), Eq. (11); the ocean is at rest;
f = 0; all other values from Table 1.
"""

from __future__ import annotations

import math

from floedem.boundaries import Walls
from floedem.errors import InputError
from floedem.model import Model
from floedem.parameters import ModelParameters
from floedem.physics.forcing import UniformField, VortexField
from floedem.scenarios.common import DAY, Scenario, lattice_positions
from floedem.state import ParticleState

PAPER_TIME_STEP = 6.0
"""The paper's time step for the vortex case (s)."""

DOMAIN_SIZE = 500.0e3


def vortex(
    days: float = 5.0,
    diameter: float = 5.0e3,
    concentration: float = 0.8,
    thickness: float = 0.2,
    lattice: str = "square",
    jitter: float = 0.0,
    seed: int = 0,
    output_interval: float = 0.25 * DAY,
    dt: float | str | None = None,
    search: str = "cells",
) -> Scenario:
    """The paper's vortex case; ``dt="paper"`` uses the paper's 6 s."""
    if days <= 0 or not math.isfinite(days):
        raise InputError(f"days: {days!r}; must be > 0")
    parameters = ModelParameters()
    size = DOMAIN_SIZE
    positions = lattice_positions(0.0, size, 0.5 * size, size, diameter, lattice, jitter, seed)
    state = ParticleState.from_floes(
        positions, diameter, concentration, thickness, parameters.ice.ice_density
    )
    model = Model(
        state,
        parameters,
        walls=Walls.box(0.0, 0.0, size, size),
        wind=VortexField(
            x_centre=250.0e3, y_centre=200.0e3, angular_rate=0.5e-3, circulation=8.0e5
        ),
        current=UniformField(0.0, 0.0),
        search=search,
    )
    return Scenario(
        name="vortex",
        model=model,
        stop_time=days * DAY,
        output_interval=output_interval,
        dt=PAPER_TIME_STEP if dt == "paper" else dt,
        metadata={"scenario": "vortex"},
    )

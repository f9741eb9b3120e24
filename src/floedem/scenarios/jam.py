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

from floedem.boundaries import OpenBoundary, Walls
from floedem.errors import InputError
from floedem.model import Model
from floedem.parameters import ContactParameters, DragParameters, ModelParameters
from floedem.physics.forcing import UniformField
from floedem.scenarios.common import DAY, Scenario, lattice_positions
from floedem.state import ParticleState

UPSTREAM_MARGIN = 0.2
"""Banks extend this fraction of the loose-ice length further upstream than the ice."""


def jam(
    width: float = 4.0e3,
    loose_length: float = 57.0e3,
    diameter: float = 1.0e3,
    thickness: float = 0.5,
    concentration: float = 0.9,
    current: float = 0.3,
    wind: float = 0.0,
    bank_friction: float | None = 0.0,
    days: float = 3.0,
    output_interval: float = 0.1 * DAY,
    lattice: str = "square",
    jitter: float = 0.0,
    seed: int = 0,
    dt: float | None = None,
    search: str = "cells",
) -> Scenario:
    """Loose ice driven by a uniform current (and wind) against a boom across a straight channel.

    ``bank_friction`` is the Coulomb coefficient at the banks and boom (0: frictionless, the
    wide-channel theory; None: the same as between particles, 0.5).
    """
    for name, value in (("width", width), ("loose_length", loose_length), ("days", days)):
        if not (math.isfinite(value) and value > 0):
            raise InputError(f"jam: {name} = {value!r}; must be > 0")
    if width < diameter:
        raise InputError(f"jam: width ({width} m) must be at least one diameter ({diameter} m)")
    parameters = ModelParameters(
        contact=ContactParameters(wall_friction_coefficient=bank_friction),
        drag=DragParameters(air_drag_coefficient=0.0015 if wind else 0.0),
    )
    half = 0.5 * width
    start = -(1.0 + UPSTREAM_MARGIN) * loose_length
    walls = Walls().add_polyline([(start, half), (0.0, half), (0.0, -half), (start, -half)])
    positions = lattice_positions(-loose_length, 0.0, -half, half, diameter, lattice, jitter, seed)
    state = ParticleState.from_floes(
        positions, diameter, concentration, thickness, parameters.ice.ice_density
    )
    model = Model(
        state,
        parameters,
        walls=walls,
        open_boundaries=[OpenBoundary((start, -half), (start, half), (-1.0, 0.0))],
        wind=UniformField(wind, 0.0),
        current=UniformField(current, 0.0),
        search=search,
    )
    return Scenario(
        name="jam",
        model=model,
        stop_time=days * DAY,
        output_interval=output_interval,
        dt=dt,
        metadata={
            "scenario": "jam",
            "width_m": width,
            "loose_length_m": loose_length,
            "bank_friction": "as particles" if bank_friction is None else bank_friction,
        },
    )

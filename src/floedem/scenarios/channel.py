"""Case 1 of the paper (Sec. 3.1, Table 1): ice flowing down a narrowing channel to a boom.

Units: m, s. The layout figure (Fig. 3a) is missing from the paper; floedem reads it as follows
(see docs/model.md). The channel runs along +x. An upstream section of width B_l = 30 km and
length L = 190 km holds the initial ice; its upstream end (x = 0) is open. A bell mouth narrows
linearly to B_r = 15 km; a straight narrow section follows and ends at a boom across the channel.
Wind and current blow along +x.

The lengths of the bell mouth and of the narrow section are not in the paper. They are set so
that the free-drifting ice front, starting at the end of the upstream section, leaves the bell
mouth after 2.1 d and reaches the boom after 4.5 d, as the paper reports, for each preset's
free-drift speed (``validation/calibrate_channel.py``); they are recorded in ``CHANNEL_PRESETS``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from floedem.boundaries import OpenBoundary, Walls
from floedem.errors import InputError
from floedem.model import Model
from floedem.parameters import DragParameters, ModelParameters
from floedem.physics.forcing import UniformField
from floedem.scenarios.common import DAY, Scenario, lattice_positions
from floedem.state import ParticleState

PAPER_TIME_STEP = 1.83
"""The paper's time step for the channel case (s), Table 1."""

FRONT_LEAVES_BELL_MOUTH = 2.1 * DAY
FRONT_REACHES_BOOM = 4.5 * DAY
STEADY_STATE_TIME = 11.9 * DAY


@dataclass(frozen=True)
class ChannelGeometry:
    """Channel layout (m)."""

    upstream_width: float = 30.0e3
    """B_l, Table 1."""
    downstream_width: float = 15.0e3
    """B_r, Table 1."""
    ice_length: float = 190.0e3
    """L, the length of the upstream section and of the initial ice, Table 1."""
    bell_mouth_length: float = 145.2e3
    """Not in the paper: calibrated per preset (module docstring)."""
    narrow_length: float = 166.0e3
    """Not in the paper: calibrated per preset (module docstring)."""

    def __post_init__(self) -> None:
        for name in (
            "upstream_width",
            "downstream_width",
            "ice_length",
            "bell_mouth_length",
            "narrow_length",
        ):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise InputError(f"channel geometry: {name} = {value!r}; must be > 0 m")
        if self.downstream_width > self.upstream_width:
            raise InputError(
                f"channel geometry: downstream_width ({self.downstream_width} m) must not exceed "
                f"upstream_width ({self.upstream_width} m)"
            )

    @property
    def bell_mouth_end(self) -> float:
        """x of the end of the bell mouth (m)."""
        return self.ice_length + self.bell_mouth_length

    @property
    def boom_position(self) -> float:
        """x of the boom (m)."""
        return self.bell_mouth_end + self.narrow_length

    def walls(self) -> Walls:
        """Both banks (upstream section, bell mouth, narrow section) and the boom."""
        wu = 0.5 * self.upstream_width
        wd = 0.5 * self.downstream_width
        x1, x2, x3 = self.ice_length, self.bell_mouth_end, self.boom_position
        walls = Walls()
        walls.add_polyline(
            [(0.0, wu), (x1, wu), (x2, wd), (x3, wd), (x3, -wd), (x2, -wd), (x1, -wu), (0.0, -wu)]
        )
        return walls

    def open_end(self) -> OpenBoundary:
        """The open upstream end of the channel, x = 0."""
        wu = 0.5 * self.upstream_width
        return OpenBoundary(start=(0.0, -wu), end=(0.0, wu), outward=(-1.0, 0.0))


def free_drift_speed(parameters: ModelParameters, wind: float, current: float) -> float:
    """Steady speed of unconstrained ice in aligned wind and current, f = 0 (m/s), Eq. (1).

    Solves rho_a C_a (V_a - u)^2 = rho_w C_w (u - V_w)^2 for V_w < u < V_a.
    """
    air = parameters.ice.air_density * parameters.drag.air_drag_coefficient
    water = parameters.ice.water_density * parameters.drag.water_drag_coefficient
    ratio = math.sqrt(air / water)
    return (ratio * wind + current) / (1.0 + ratio)


# Lengths (m): the distance the free-drifting front covers from rest in 2.1 d (bell mouth) and
# from 2.1 d to 4.5 d (narrow section), computed by validation/calibrate_channel.py.
CHANNEL_PRESETS: dict[str, dict] = {
    "table1": {
        "description": "Table 1 as printed (C_a = 0.015)",
        "air_drag_coefficient": 0.015,
        "bell_mouth_length": 145.2e3,
        "narrow_length": 166.0e3,
    },
    "ca-0.0015": {
        "description": "Table 1 with C_a = 0.0015 (free drift about 2% of the wind)",
        "air_drag_coefficient": 0.0015,
        "bell_mouth_length": 72.2e3,
        "narrow_length": 82.6e3,
    },
}

WIND_SPEED = 10.0
"""V_a (m/s), Table 1."""
CURRENT_SPEED = 0.2
"""V_w (m/s), Table 1."""


def channel(
    preset: str = "table1",
    days: float = STEADY_STATE_TIME / DAY,
    diameter: float = 1.0e3,
    concentration: float = 0.8,
    thickness: float = 0.2,
    lattice: str = "square",
    jitter: float = 0.0,
    seed: int = 0,
    output_interval: float = 0.1 * DAY,
    dt: float | str | None = None,
    search: str = "cells",
) -> Scenario:
    """The paper's channel case (Sec. 3.1); ``dt="paper"`` uses the paper's 1.83 s."""
    if preset not in CHANNEL_PRESETS:
        raise InputError(f"channel preset: {preset!r}; allowed {sorted(CHANNEL_PRESETS)}")
    spec = CHANNEL_PRESETS[preset]
    geometry = replace(
        ChannelGeometry(),
        bell_mouth_length=spec["bell_mouth_length"],
        narrow_length=spec["narrow_length"],
    )
    parameters = ModelParameters(
        drag=DragParameters(air_drag_coefficient=spec["air_drag_coefficient"])
    )
    half = 0.5 * geometry.upstream_width
    positions = lattice_positions(
        0.0, geometry.ice_length, -half, half, diameter, lattice, jitter, seed
    )
    state = ParticleState.from_floes(
        positions, diameter, concentration, thickness, parameters.ice.ice_density
    )
    model = Model(
        state,
        parameters,
        walls=geometry.walls(),
        open_boundaries=[geometry.open_end()],
        wind=UniformField(WIND_SPEED, 0.0),
        current=UniformField(CURRENT_SPEED, 0.0),
        search=search,
    )
    if dt == "paper":
        dt = PAPER_TIME_STEP
    if days <= 0 or not math.isfinite(days):
        raise InputError(f"days: {days!r}; must be > 0")
    return Scenario(
        name="channel",
        model=model,
        stop_time=days * DAY,
        output_interval=output_interval,
        dt=dt,
        metadata={
            "scenario": "channel",
            "preset": preset,
            "preset_description": spec["description"],
            "bell_mouth_length_m": geometry.bell_mouth_length,
            "narrow_length_m": geometry.narrow_length,
            "boom_x_m": geometry.boom_position,
            "free_drift_speed_m_s": free_drift_speed(parameters, WIND_SPEED, CURRENT_SPEED),
        },
    )

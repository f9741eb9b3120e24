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
from dataclasses import dataclass

from pydantic import Field

from floedem.boundaries import OpenBoundary, Walls
from floedem.errors import InputError
from floedem.forcing.fields import UniformField
from floedem.parameters import DragParameters, ModelParameters
from floedem.scenarios.common import (
    CommonForcing,
    IceCover,
    Scenario,
    ScenarioSpec,
    build_model,
    split_settings,
)
from floedem.units import DAY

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


class ChannelDomain(IceCover):
    """Channel geometry (m) and initial ice; lengths left unset come from the preset."""

    upstream_width: float = Field(30.0e3, gt=0, description="B_l, Table 1 (m).")
    downstream_width: float = Field(15.0e3, gt=0, description="B_r, Table 1 (m).")
    ice_length: float = Field(
        190.0e3, gt=0, description="L: upstream section and initial ice length, Table 1 (m)."
    )
    bell_mouth_length: float | None = Field(
        None, gt=0, description="Bell-mouth length (m); not in the paper, calibrated per preset."
    )
    narrow_length: float | None = Field(
        None,
        gt=0,
        description="Narrow-section length (m); not in the paper, calibrated per preset.",
    )


class ChannelForcing(CommonForcing):
    """Uniform wind and current along the channel (+x), Table 1."""

    wind_speed: float = Field(WIND_SPEED, description="V_a (m/s), Table 1.")
    current_speed: float = Field(CURRENT_SPEED, description="V_w (m/s), Table 1.")


def preset_parameters(preset: str) -> ModelParameters:
    """Physical parameters of a channel preset (Table 1, with the preset's C_a)."""
    _check_preset(preset)
    coefficient = CHANNEL_PRESETS[preset]["air_drag_coefficient"]
    return ModelParameters(drag=DragParameters(air_drag_coefficient=coefficient))


def _check_preset(preset: str) -> None:
    if preset not in CHANNEL_PRESETS:
        raise InputError(f"channel preset: {preset!r}; allowed {sorted(CHANNEL_PRESETS)}")


def channel(
    preset: str = "table1",
    days: float = STEADY_STATE_TIME / DAY,
    output_interval: float = 0.1 * DAY,
    dt: float | str | None = None,
    search: str = "cells",
    skin: float | None = None,
    parameters: ModelParameters | None = None,
    domain: ChannelDomain | None = None,
    forcing: ChannelForcing | None = None,
    **settings,
) -> Scenario:
    """The paper's channel case (Sec. 3.1); ``dt="paper"`` uses the paper's 1.83 s.

    ``settings`` are fields of :class:`ChannelDomain` or :class:`ChannelForcing` (diameter,
    lattice, wind_speed, ...); ``parameters`` default to the preset's.
    """
    _check_preset(preset)
    spec = CHANNEL_PRESETS[preset]
    domain_kw, forcing_kw = split_settings(settings, ChannelDomain, ChannelForcing)
    domain = domain or ChannelDomain(**domain_kw)
    forcing = forcing or ChannelForcing(**forcing_kw)
    parameters = parameters or preset_parameters(preset)
    geometry = ChannelGeometry(
        upstream_width=domain.upstream_width,
        downstream_width=domain.downstream_width,
        ice_length=domain.ice_length,
        bell_mouth_length=domain.bell_mouth_length or spec["bell_mouth_length"],
        narrow_length=domain.narrow_length or spec["narrow_length"],
    )
    half = 0.5 * geometry.upstream_width
    model = build_model(
        domain,
        forcing,
        parameters,
        (0.0, geometry.ice_length, -half, half),
        walls=geometry.walls(),
        wind=UniformField(forcing.wind_speed, 0.0),
        current=UniformField(forcing.current_speed, 0.0),
        open_boundaries=[geometry.open_end()],
        search=search,
        skin=skin,
    )
    if dt == "paper":
        dt = PAPER_TIME_STEP
    if days <= 0 or not math.isfinite(days):
        raise InputError(f"days: {days!r}; must be > 0")
    description = spec["description"]
    changes = [
        f"{label} = {used:g}"
        for label, used, preset_value in (
            ("C_a", parameters.drag.air_drag_coefficient, spec["air_drag_coefficient"]),
            ("bell mouth", geometry.bell_mouth_length, spec["bell_mouth_length"]),
            ("narrow section", geometry.narrow_length, spec["narrow_length"]),
        )
        if used != preset_value
    ]
    if changes:
        description += "; changed: " + ", ".join(changes)
    return Scenario(
        name="channel",
        model=model,
        stop_time=days * DAY,
        output_interval=output_interval,
        dt=dt,
        metadata={
            "scenario": "channel",
            "preset": preset,
            "preset_description": description,
            "bell_mouth_length_m": geometry.bell_mouth_length,
            "narrow_length_m": geometry.narrow_length,
            "boom_x_m": geometry.boom_position,
            "free_drift_speed_m_s": free_drift_speed(
                parameters, forcing.wind_speed, forcing.current_speed
            ),
        },
    )


def _preset_domain(preset: str | None) -> dict:
    spec = CHANNEL_PRESETS[preset or "table1"]
    return {"bell_mouth_length": spec["bell_mouth_length"], "narrow_length": spec["narrow_length"]}


SPEC = ScenarioSpec(
    name="channel",
    description="Ice down a narrowing channel against a boom (paper Sec. 3.1, Table 1)",
    builder=channel,
    domain=ChannelDomain,
    forcing=ChannelForcing,
    days=11.9,
    interval_hours=2.4,
    presets=tuple(CHANNEL_PRESETS),
    parameters=lambda preset: preset_parameters(preset or "table1"),
    domain_defaults=_preset_domain,
)

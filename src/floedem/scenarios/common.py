"""Building blocks shared by scenarios: settings, particle lattices, the Scenario record.

Units: m, s, degrees. Each scenario has a *domain* settings object (geometry and initial ice) and
a *forcing* settings object (wind, current, Coriolis, tilt), both validated on construction;
they are the ``[domain]`` and ``[forcing]`` sections of a configuration file.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
from pydantic import Field, model_validator

from floedem.boundaries import Walls
from floedem.errors import InputError
from floedem.forcing.fields import SurfaceTilt, coriolis_parameter
from floedem.model import Model
from floedem.parameters import ModelParameters, Settings
from floedem.safety import PAIR_OVERLAP_TOLERANCE
from floedem.setup.initial_ice import lattice_positions
from floedem.state import ParticleState

"""Seconds per day."""


@dataclass
class Scenario:
    """A ready model plus how long to run it and what to record about it."""

    name: str
    model: Model
    stop_time: float
    output_interval: float
    dt: float | None = None
    metadata: dict = field(default_factory=dict)
    sea: object = None
    """The sea (a shapely polygon, plane m) where open water may freeze into new particles;
    None: the region the walls close around the ice."""


def _table1(preset: str | None) -> ModelParameters:
    return ModelParameters()


def _no_domain_defaults(preset: str | None) -> dict:
    return {}


def _no_checks(forcing: Settings, parameters: ModelParameters) -> list[str]:
    return []


def _no_thermodynamics(preset: str | None) -> dict:
    return {}


@dataclass(frozen=True)
class ScenarioSpec:
    """What the configuration and the command line know of a scenario, declared in its file.

    ``builder(days=..., output_interval=..., dt=..., search=..., skin=..., parameters=...,
    domain=..., forcing=..., [preset=...])`` returns the :class:`Scenario`; ``domain`` and
    ``forcing`` are its ``[domain]`` and ``[forcing]`` settings models. ``presets`` names the
    presets, the first the default (none: the scenario has none); ``parameters(preset)`` and
    ``domain_defaults(preset)`` give their physical parameters and domain values.
    ``from_paper``: whether the paper gives a time step for it (``time_step = "paper"``).
    ``check(forcing, parameters)`` returns problems of a combination, one line each.
    ``thermodynamics(preset)`` and ``refreezing(preset)`` give the ``[thermodynamics]`` and
    ``[refreezing]`` values that differ from their defaults (off).
    """

    name: str
    description: str
    builder: Callable[..., Scenario]
    domain: type[Settings]
    forcing: type[Settings]
    days: float
    interval_hours: float
    presets: tuple[str, ...] = ()
    from_paper: bool = True
    parameters: Callable[[str | None], ModelParameters] = _table1
    domain_defaults: Callable[[str | None], dict] = _no_domain_defaults
    check: Callable[[Settings, ModelParameters], list[str]] = _no_checks
    thermodynamics: Callable[[str | None], dict] = _no_thermodynamics
    refreezing: Callable[[str | None], dict] = _no_thermodynamics

    def preset_or_default(self, preset: str | None) -> str | None:
        """The preset to use, or raise InputError naming the allowed ones."""
        if not self.presets:
            if preset is not None:
                raise InputError(f"run.preset: {preset!r} — the {self.name} case has no presets")
            return None
        preset = preset or self.presets[0]
        if preset not in self.presets:
            raise InputError(f"run.preset: {preset!r} — allowed: {', '.join(self.presets)}")
        return preset


class WallSpec(Settings):
    """An extra wall: an open polyline, or a closed polygon (last point equal to the first)."""

    kind: Literal["polyline", "polygon"] = Field(description="'polyline' or 'polygon'.")
    points: list[tuple[float, float]] = Field(min_length=2, description="(x, y) corners (m).")

    @model_validator(mode="after")
    def _closed_polygon(self) -> WallSpec:
        if self.kind == "polygon":
            if tuple(self.points[0]) != tuple(self.points[-1]):
                raise ValueError(
                    f"polygon does not close: first point {tuple(self.points[0])} differs from "
                    f"last point {tuple(self.points[-1])}; repeat the first point at the end"
                )
            if len(self.points) < 4:
                raise ValueError(
                    f"a polygon needs at least 3 corners plus the closing point, got "
                    f"{len(self.points)} points"
                )
        if not np.isfinite(np.asarray(self.points, dtype=float)).all():
            raise ValueError("points must be finite numbers")
        return self


class IceCover(Settings):
    """The initial ice: particles on a lattice with uniform D, N and h."""

    diameter: float = Field(1000.0, gt=0, description="Initial particle diameter D (m).")
    concentration: float = Field(
        0.8, gt=0, le=1, description="Initial concentration N (-), at most N_max."
    )
    thickness: float = Field(0.2, gt=0, description="Initial thickness h (m).")
    lattice: Literal["square", "hexagonal"] = Field(
        "square", description="Particle lattice: 'square' (the paper's) or 'hexagonal'."
    )
    jitter: float = Field(
        0.0,
        ge=0,
        description="Random displacement of each particle in x and in y, at most this (m). The "
        "lattice spacing is one diameter D, so two neighbours may start up to 2 jitter closer "
        "than touching (hexagonal lattice: up to 2.7 jitter): above "
        f"{PAIR_OVERLAP_TOLERANCE:g} D/4 = D/{4 / PAIR_OVERLAP_TOLERANCE:g} "
        f"({PAIR_OVERLAP_TOLERANCE * 1000.0 / 4:g} m for D = 1000 m) a pair may overlap by "
        f"more than the start-up check allows ({100 * PAIR_OVERLAP_TOLERANCE:g}% of the smaller "
        "radius, floedem.safety.PAIR_OVERLAP_TOLERANCE), and the run is refused unless "
        "--clear-overlaps pushes the ice clear. It must be below D/4.",
    )
    seed: int = Field(0, description="Seed of the random jitter.")
    extra_walls: list[WallSpec] = Field(
        default_factory=list, description="Extra walls (islands, structures) added to the case."
    )

    @model_validator(mode="after")
    def _jitter_small(self) -> IceCover:
        if self.jitter >= 0.25 * self.diameter:
            raise ValueError(
                f"jitter = {self.jitter} m must be below a quarter of the diameter "
                f"({0.25 * self.diameter} m)"
            )
        return self

    def add_extra_walls(self, walls: Walls) -> Walls:
        """Add the extra walls to ``walls``."""
        for spec in self.extra_walls:
            if spec.kind == "polygon":
                walls.add_polygon(spec.points)
            else:
                walls.add_polyline(spec.points)
        return walls


class CommonForcing(Settings):
    """Coriolis and sea-surface tilt, shared by every scenario."""

    coriolis_parameter: float = Field(
        0.0, description="Coriolis parameter f (1/s); 0 in both of the paper's cases."
    )
    latitude: float | None = Field(
        None, ge=-90, le=90, description="Latitude (degrees); if set, f = 2 Omega sin(latitude)."
    )
    tilt: Literal["none", "gradient", "geostrophic"] = Field(
        "none", description="Sea-surface tilt: 'none', 'gradient' or 'geostrophic'."
    )
    tilt_gradient: tuple[float, float] = Field(
        (0.0, 0.0), description="Surface slope (d xi/dx, d xi/dy) (-) for tilt = 'gradient'."
    )

    @model_validator(mode="after")
    def _consistent(self) -> CommonForcing:
        if self.latitude is not None and self.coriolis_parameter != 0.0:
            raise ValueError(
                "give either latitude or coriolis_parameter, not both (latitude sets f)"
            )
        if self.tilt != "gradient" and tuple(self.tilt_gradient) != (0.0, 0.0):
            raise ValueError(
                f"tilt_gradient = {tuple(self.tilt_gradient)} is used only with "
                f"tilt = 'gradient' (tilt = {self.tilt!r})"
            )
        if self.tilt == "geostrophic" and self.coriolis() == 0.0:
            raise ValueError(
                "tilt = 'geostrophic' needs a Coriolis parameter: set latitude or "
                "coriolis_parameter (with f = 0 there is no geostrophic tilt)"
            )
        return self

    def coriolis(self) -> float:
        """The Coriolis parameter f (1/s) these settings give."""
        if self.latitude is not None:
            return float(coriolis_parameter(self.latitude))
        return self.coriolis_parameter

    def surface_tilt(self) -> SurfaceTilt:
        """The tilt term these settings give."""
        return SurfaceTilt(self.tilt, tuple(self.tilt_gradient))


def split_settings(kwargs: dict, *models: type[Settings]) -> list[dict]:
    """Route keyword arguments to the settings models whose field they name."""
    parts: list[dict] = [{} for _ in models]
    for key, value in kwargs.items():
        for part, model in zip(parts, models, strict=True):
            if key in model.model_fields:
                part[key] = value
                break
        else:
            allowed = sorted(k for m in models for k in m.model_fields)
            raise InputError(f"unknown setting {key!r}; allowed: {', '.join(allowed)}")
    return parts


def build_model(
    domain: IceCover,
    forcing: CommonForcing,
    parameters,
    ice_area: tuple[float, float, float, float],
    walls: Walls,
    wind,
    current,
    open_boundaries=(),
    search: str = "cells",
    skin: float | None = None,
) -> Model:
    """A Model of the domain's ice cover on ``ice_area`` (x_min, x_max, y_min, y_max, m).

    The extra walls of the domain are added to ``walls``; Coriolis and tilt come from
    ``forcing``; ``wind`` and ``current`` are velocity fields.
    """
    positions = lattice_positions(
        *ice_area, domain.diameter, domain.lattice, domain.jitter, domain.seed
    )
    state = ParticleState.from_floes(
        positions,
        domain.diameter,
        domain.concentration,
        domain.thickness,
        parameters.ice.ice_density,
    )
    return Model(
        state,
        parameters,
        walls=domain.add_extra_walls(walls),
        open_boundaries=list(open_boundaries),
        wind=wind,
        current=current,
        tilt=forcing.surface_tilt(),
        coriolis=forcing.coriolis(),
        search=search,
        skin=skin,
    )

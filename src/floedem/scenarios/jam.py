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
from floedem.model import Model
from floedem.parameters import ContactParameters, DragParameters, ModelParameters
from floedem.physics.forcing import UniformField
from floedem.scenarios.common import (
    DAY,
    CommonForcing,
    IceCover,
    Scenario,
    build_model,
    split_settings,
)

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


def jam_thickness(distance, edge_thickness: float, surface_stress: float, parameters=None):
    """Wide-channel jam thickness h = sqrt(h_0^2 + tau_s s / (K_p gamma_e)) (m).

    ``distance`` s is measured downstream from the upstream edge of the jam (m), and
    ``surface_stress`` tau_s is the drag on the ice per unit channel area (Pa).
    """
    import numpy as np

    factor = _strength_factor(parameters)
    return np.sqrt(edge_thickness**2 + surface_stress * np.asarray(distance) / factor)


def equilibrium_thickness(
    surface_stress: float, width: float, lateral_ratio: float, friction: float, parameters=None
) -> float:
    """Jam thickness far downstream with bank friction, sqrt(tau_s B / (2 k_0 mu K_p gamma_e))."""
    return math.sqrt(
        surface_stress * width / (2.0 * lateral_ratio * friction * _strength_factor(parameters))
    )


def _strength_factor(parameters) -> float:
    from floedem.parameters import buoyant_weight_factor, passive_pressure_coefficient

    p = parameters or ModelParameters()
    return passive_pressure_coefficient(p.plasticity.friction_angle) * buoyant_weight_factor(p.ice)


def measure_jam(model: Model, width: float, bin_length: float | None = None) -> dict:
    """Thickness profile, surface stress and lateral stress ratio of a jam against the boom at x=0.

    Returns a dict: ``edge`` (x of the upstream edge of the jam, m), ``x`` (bin centres, m),
    ``thickness`` (mean particle thickness per bin, m), ``volume_per_area`` (ice volume per
    channel area per bin, m), ``surface_stress`` (drag on the jammed ice per channel area, Pa),
    ``lateral_ratio`` (k_0 = sigma_yy / sigma_xx from the contact stresses in the middle half
    of the jam) and ``stress`` (that tensor, N/m).
    """
    import numpy as np

    from floedem.diagnostics import contact_stress, drag_force

    s = model.state
    a = s.active & (s.concentration >= model.parameters.ice.max_concentration * (1 - 1e-12))
    if not a.any():
        raise ValueError("measure_jam: no particle has reached N_max; there is no jam yet")
    x = s.position[:, 0]
    edge = float(x[a].min())
    bin_length = bin_length or 2.0 * float(s.diameter[s.active].max())
    edges = np.arange(edge - 0.5 * float(s.diameter[a].max()), 0.0 + 1e-9, bin_length)
    edges = np.append(edges[edges < 0.0], 0.0)
    in_jam = s.active & (x >= edges[0])
    count, _ = np.histogram(x[in_jam], edges)
    h_sum, _ = np.histogram(x[in_jam], edges, weights=s.thickness[in_jam])
    volume = s.thickness * s.concentration * 0.25 * math.pi * s.diameter**2
    v_sum, _ = np.histogram(x[in_jam], edges, weights=volume[in_jam])
    area = width * (edges[-1] - edges[0])
    drag = drag_force(model)[in_jam, 0].sum()
    middle = in_jam & (x > edge + 0.25 * (0.0 - edge)) & (x < edge + 0.75 * (0.0 - edge))
    stress = contact_stress(model, middle, width * 0.5 * (0.0 - edge))
    with np.errstate(invalid="ignore"):
        thickness = h_sum / count
    return {
        "edge": edge,
        "x": 0.5 * (edges[1:] + edges[:-1]),
        "count": count,
        "thickness": thickness,
        "volume_per_area": v_sum / (width * np.diff(edges)),
        "surface_stress": float(drag / area),
        "stress": stress,
        "lateral_ratio": float(stress[1, 1] / stress[0, 0]),
    }

"""Jam theory: the thickness of ice jammed against a boom, and its measurement in a model.

Units: m, Pa. Without bank friction (a wide channel) the stress in the jam grows with the drag
collected upstream, tau_s s, and the ice thickens until its Mohr-Coulomb strength carries it:
h(s)^2 = h_0^2 + tau_s s / (K_p gamma_e), s downstream from the upstream edge. With bank
friction mu and lateral stress ratio k_0 it approaches h_eq = sqrt(tau_s B / (2 k_0 mu K_p
gamma_e)) (docs/model.md, Sec. 11; the scenario is :mod:`floedem.scenarios.jam`).
"""

from __future__ import annotations

import math

import numpy as np

from floedem.analysis.diagnostics import contact_stress, drag_force
from floedem.model import Model
from floedem.parameters import ModelParameters, plastic_stress_factor


def jam_thickness(distance, edge_thickness: float, surface_stress: float, parameters=None):
    """Wide-channel jam thickness h = sqrt(h_0^2 + tau_s s / (K_p gamma_e)) (m).

    ``distance`` s is measured downstream from the upstream edge of the jam (m), and
    ``surface_stress`` tau_s is the drag on the ice per unit channel area (Pa).
    """
    factor = plastic_stress_factor(parameters or ModelParameters())
    return np.sqrt(edge_thickness**2 + surface_stress * np.asarray(distance) / factor)


def equilibrium_thickness(
    surface_stress: float, width: float, lateral_ratio: float, friction: float, parameters=None
) -> float:
    """Jam thickness far downstream with bank friction, sqrt(tau_s B / (2 k_0 mu K_p gamma_e))."""
    return math.sqrt(
        surface_stress
        * width
        / (2.0 * lateral_ratio * friction * plastic_stress_factor(parameters or ModelParameters()))
    )


def measure_jam(model: Model, width: float, bin_length: float | None = None) -> dict:
    """Thickness profile, surface stress and lateral stress ratio of a jam against the boom at x=0.

    Returns a dict: ``edge`` (x of the upstream edge of the jam, m), ``x`` (bin centres, m),
    ``thickness`` (mean particle thickness per bin, m), ``volume_per_area`` (ice volume per
    channel area per bin, m), ``surface_stress`` (drag on the jammed ice per channel area, Pa),
    ``lateral_ratio`` (k_0 = sigma_yy / sigma_xx from the contact stresses in the middle half
    of the jam) and ``stress`` (that tensor, N/m).
    """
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

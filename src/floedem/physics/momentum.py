"""Momentum equation of one particle, Eq. (1): drag, Coriolis, tilt and contact forces.

Units: SI (kg, m, s, N). The fields (wind, current, tilt) are evaluated in
:mod:`floedem.forcing`; these kernels turn them into a new velocity.
"""

from __future__ import annotations

import math

from floedem._jit import kernel


@kernel
def drag_area(on_floes: bool, diameter: float, concentration: float) -> float:
    """Area the air and water stresses act on (m^2), Eq. (1): the particle's disk, or the
    part of it covered by floes (N times that) with ``on_floes``."""
    area = 0.25 * math.pi * diameter * diameter
    if on_floes:
        area *= concentration
    return area


@kernel
def drag_rate(density_times_coefficient: float, area: float, du: float, dv: float) -> float:
    """Linearised drag rate A rho C |V_rel| (kg/s) of the stress rho C |V_rel| V_rel, Eq. (1)."""
    return density_times_coefficient * area * math.sqrt(du * du + dv * dv)


@kernel
def momentum_update(m, vx, vy, fx, fy, drag_a, drag_w, wind_u, wind_v, cur_u, cur_v, f, dt):
    """New velocity from Eq. (1): explicit force F, implicit linearised drag, centred Coriolis.

    Solves m (v' - v)/dt = F + c_a (V_a - v') + c_w (V_w - v') - m f k x (v' + v)/2.
    """
    a = m + dt * (drag_a + drag_w)
    b = 0.5 * m * f * dt
    rx = m * vx + dt * (fx + drag_a * wind_u + drag_w * cur_u) + b * vy
    ry = m * vy + dt * (fy + drag_a * wind_v + drag_w * cur_v) - b * vx
    det = a * a + b * b
    return (a * rx + b * ry) / det, (a * ry - b * rx) / det

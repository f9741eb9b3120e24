"""Contact law between two particles, or a particle and a wall, Eqs. (2)-(9).

Units: N, m, kg, s. Every function here is a compiled scalar kernel for one contact; the loops
over particles that call them live in :mod:`floedem.integrate`.

Pair values follow the reading in ``docs/model.md``: thickness and concentration are the means of
the two particles, the contact length D~ is their mean diameter, and the mass in Eqs. (6) and
(10) enters through the reduced mass m* = m_i m_j / (m_i + m_j). A wall is a particle of infinite
mass with the touching particle's h, N and D.
"""

from __future__ import annotations

import math

from floedem._jit import kernel

MAX_INTEGER_EXPONENT = 64
"""Exponents j up to this, if integral, are raised by repeated squaring."""


@kernel
def reduced_mass(mass_i: float, mass_j: float) -> float:
    """Reduced mass m* = m_i m_j / (m_i + m_j) of a pair, the mass in Eqs. (6) and (10)."""
    return mass_i * mass_j / (mass_i + mass_j)


@kernel
def concentration_factor(concentration: float, max_concentration: float, exponent: float) -> float:
    """Concentration factor (N/N_max)^j of Eqs. (5) and (9).

    An integral j (the paper's 15) is raised by repeated squaring, several times faster than
    the general power, which matters in the innermost loop.
    """
    if concentration == max_concentration:  # fully packed floes, common in ridged ice
        return 1.0
    x = concentration / max_concentration
    n = int(exponent)
    if n == exponent and 0 <= n <= MAX_INTEGER_EXPONENT:
        result = 1.0
        while n:
            if n & 1:
                result *= x
            x *= x
            n >>= 1
        return result
    return x**exponent


@kernel
def normal_stiffness(elastic_modulus: float, thickness: float, factor: float) -> float:
    """Normal stiffness K_n = E h (N/N_max)^j (N/m), Eq. (5); ``factor`` is (N/N_max)^j."""
    return elastic_modulus * thickness * factor


@kernel
def normal_damping(damping_ratio: float, mass: float, stiffness: float) -> float:
    """Normal damping C_n = 2 zeta_n sqrt(m* K_n) (kg/s), Eq. (6) with m* = M/2."""
    return 2.0 * damping_ratio * math.sqrt(mass * stiffness)


@kernel
def plastic_stress(stress_factor: float, thickness: float, factor: float) -> float:
    """Plastic stress sigma_p = K_p gamma_e h (N/N_max)^j (Pa), Eq. (9).

    ``stress_factor`` is K_p gamma_e = tan^2(pi/4 + phi/2) (1 - rho_i/rho_w) rho_i g / 2 and
    ``factor`` is (N/N_max)^j.
    """
    return stress_factor * thickness * factor


@kernel
def plastic_force(thickness: float, concentration: float, length: float, stress: float) -> float:
    """Plastic limit of the normal force F_p = h N D~ sigma_p (N), Eq. (3)."""
    return thickness * concentration * length * stress


@kernel
def normal_force(
    stiffness: float,
    damping: float,
    overlap: float,
    overlap_rate: float,
    limit: float,
    capped: bool,
    no_tension: bool,
) -> float:
    """Normal force F_n = min(K_n x_n + C_n dx_n/dt, F_p), Eqs. (2) and (4), repulsive > 0."""
    force = stiffness * overlap + damping * overlap_rate
    if capped and force > limit:
        force = limit
    if no_tension and force < 0.0:
        force = 0.0
    return force


@kernel
def tangential_force(
    stiffness: float,
    damping: float,
    displacement: float,
    sliding_velocity: float,
    normal: float,
    friction: float,
) -> tuple[float, float]:
    """Tangential force F_t = -(K_s x_s + C_s v_s), capped at mu F_n, Eq. (8).

    Returns the force along the contact tangent and the updated spring displacement: while the
    contact slides, the stored spring is rescaled so that it holds exactly the Coulomb force
    (Cundall-Strack).
    """
    force = -(stiffness * displacement + damping * sliding_velocity)
    cap = friction * normal
    if abs(force) > cap:
        force = math.copysign(cap, force)
        if stiffness > 0.0:
            displacement = -(force + damping * sliding_velocity) / stiffness
    return force, displacement


OPEN_SIDED_CONTACTS = 2
"""A particle with at most this many contacts has no neighbour beside it along its contacts."""


@kernel
def facet_length(width: float, diameter: float, contacts: int) -> float:
    """Facet of a particle among its n contacts (m), Sec. 2.3 (ours).

    With n <= 2 nothing stands beside it, and it carries the load of its whole undeformed
    width W. With more, it shares the load with the neighbours it touches: the side
    D tan(pi/n) of the regular n-gon about its current disk, at most W.
    """
    if contacts <= OPEN_SIDED_CONTACTS:
        return width
    return min(width, diameter * math.tan(math.pi / contacts))


@kernel
def contact_length(
    mode: int,
    diameter_i: float,
    diameter_j: float,
    width_i: float,
    width_j: float,
    facet_i: float,
    facet_j: float,
) -> float:
    """Contact length D~ of Eq. (3) for a pair (m): the smaller facet (mode 2), the smaller
    undeformed width W (mode 1), or the mean diameter (mode 0, the paper's suggestion). The
    cell edge (mode 3) needs the neighbours: :func:`floedem.integrate.pair_cell_edge`."""
    if mode == 2:
        return min(facet_i, facet_j)
    if mode == 1:
        return min(width_i, width_j)
    return 0.5 * (diameter_i + diameter_j)


@kernel
def wall_contact_length(mode: int, diameter: float, width: float, facet: float) -> float:
    """Contact length D~ of Eq. (3) against a wall (m): the particle's facet (mode 2), its
    undeformed width (mode 1) or its current diameter (mode 0, the paper-literal reading)."""
    if mode == 2:
        return facet
    if mode == 1:
        return width
    return diameter


@kernel
def clipped_edge(
    low: float,
    high: float,
    offset: float,
    nx: float,
    ny: float,
    ex: float,
    ey: float,
    power_gap: float,
) -> tuple[float, float]:
    """Clip a cell edge [low, high] (m along the tangent) by a third body, Sec. 2.3 (ours).

    The edge lies on the line q = offset n + t k x n (q relative to the reference particle's
    centre); the reference's power cell keeps the points with 2 q.e <= power_gap, where for a
    third disk e is its centre relative to the reference and power_gap = |e|^2 - r_k^2 + r^2
    (its radical line), and for a wall e is the way to the wall's nearest point w and
    power_gap = 2 w.e (the wall line).
    """
    g = ny * ex - nx * ey  # -(t . e) with t = (-ny, nx); sign folded below
    b = power_gap - 2.0 * offset * (nx * ex + ny * ey)
    # the line's points satisfy 2 t (t_hat . e) <= b with t_hat . e = -g
    if g < 0.0:
        high = min(high, -0.5 * b / g)
    elif g > 0.0:
        low = max(low, -0.5 * b / g)
    elif b < 0.0:
        high = low
    return low, high


@kernel
def side_strength(thickness: float, concentration: float, factor: float) -> float:
    """One side's plastic limit per unit contact length and per K_p gamma_e, h^2 N (N/N_max)^j,
    Eqs. (3) and (9) with that side's own h and N (m^2)."""
    return thickness * thickness * concentration * factor


@kernel
def overlap_share(by_strength: bool, strength_i: float, strength_j: float) -> float:
    """Share of a pair's plastic overlap taken by side i as a radius reduction (-), Sec. 2.3.

    By strength (ours): in inverse proportion to each side's own plastic limit, so the weaker
    side ridges more and equal sides take half each; otherwise half each (paper-literal).
    """
    if by_strength and strength_i + strength_j > 0.0:
        return strength_j / (strength_i + strength_j)
    return 0.5


@kernel
def plastic_overlap(overlap: float, limit: float, stiffness: float) -> float:
    """Plastic part of the overlap delta_p = delta - F_p / K_n (m), zero if negative, Sec. 2.3."""
    excess = overlap - limit / stiffness
    return excess if excess > 0.0 else 0.0

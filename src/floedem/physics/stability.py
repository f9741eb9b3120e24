"""The stiffest contact that can occur before the next neighbour rebuild, Eqs. (5) and (10).

Units: 1/s^2 for stiffness rates K_n/m*, m, kg.

The automatic time step is T_bc/20 of the stiffest *candidate* contact (docs/model.md, Sec. 5):
every pair in the neighbour rows (partners within the Verlet skin, so every particle contact
that can form before the rows are rebuilt) and every particle-wall entry of the wall rows. A
contact's rate is K_n/m* with K_n = E h (N/N_max)^j of the pair's mean h and mean N, and
m* = m_i m_j/(m_i + m_j); against a wall h and N are the particle's own and m* = m_i (walls have
infinite mass). With plasticity on, compaction may raise N to N_max within a batch, so the
factor (N/N_max)^j is taken as 1; with it off, N never changes and the current mean N is used.

If no candidate contact exists at all, the bound is that of each active particle against an
equal twin of itself (m* = m_i/2 at its own h and N, twice its rate against a wall): the
stiffest of these keeps dt finite until a rebuild finds a real candidate.

Ridging raises h during a batch; each particle also gets a *threshold thickness*: as long as
every particle stays at or below its own, no candidate contact can exceed a given limit rate
(each pair's mean h may grow by the smallest headroom of the contacts of either particle).
"""

from __future__ import annotations

import math

import numba

from floedem._jit import kernel, parallel_kernel
from floedem.physics.contact import concentration_factor, reduced_mass

NO_PARTNER = -1
"""Partner index reported for a particle-wall contact."""


@kernel
def stiffness_per_thickness(concentration: float, c) -> float:
    """K_n / h = E (N/N_max)^j (Pa) of Eq. (5); the factor is 1 when plasticity can raise N."""
    if c.plastic:
        return c.elastic_modulus
    return c.elastic_modulus * concentration_factor(
        concentration, c.max_concentration, c.stiffness_exponent
    )


@kernel
def pair_rate(h_i: float, h_j: float, n_i: float, n_j: float, m_i: float, m_j: float, c):
    """K_n / m* (1/s^2) of a contact of particles i and j at their mean h and N, Eq. (10)."""
    k_per_h = stiffness_per_thickness(0.5 * (n_i + n_j), c)
    h = 0.5 * (h_i + h_j)
    return k_per_h * h / reduced_mass(m_i, m_j)


@kernel
def wall_rate(h: float, n: float, m: float, c) -> float:
    """K_n / m* (1/s^2) of a particle against a wall (m* = m), Eq. (10)."""
    return stiffness_per_thickness(n, c) * h / m


@kernel
def thickness_room(limit_per_modulus: float, m_star: float, h: float) -> float:
    """How much a ridging contact's h may grow (m) before K_n/m* = E h/m* exceeds the limit.

    ``limit_per_modulus`` is the limit over E (with plasticity K_n/h = E), Eqs. (5), (10).
    """
    return limit_per_modulus * m_star - h


@parallel_kernel
def candidate_rates(
    mass,
    thickness,
    concentration,
    active,
    partners,
    counts,
    wall_counts,
    c,
    limit,
    rates,
    thresholds,
):
    """Per particle, the largest K_n/m* of its candidate contacts (0: none) and its threshold.

    ``thresholds[i]`` becomes the thickness particle i may reach such that, while every particle
    stays at or below its own, no candidate contact exceeds ``limit`` (1/s^2): a pair's room is
    the same for both sides, so its mean h grows by at most that room (inf: no limit, no
    candidate, inactive, or plasticity off, when h never changes). Arrays are separate
    arguments for numba's parallel loop.
    """
    limit_per_modulus = limit / c.elastic_modulus
    for i in numba.prange(len(mass)):
        best = 0.0
        room = math.inf
        if active[i] and mass[i] > 0.0:
            h_i = thickness[i]
            n_i = concentration[i]
            m_i = mass[i]
            for a in range(counts[i]):
                j = partners[i, a]
                if not (active[j] and mass[j] > 0.0):  # gone, or crushed into another
                    continue
                k_per_h = stiffness_per_thickness(0.5 * (n_i + concentration[j]), c)
                m_star = reduced_mass(m_i, mass[j])
                h = 0.5 * (h_i + thickness[j])
                best = max(best, k_per_h * h / m_star)
                if c.plastic:
                    room = min(room, thickness_room(limit_per_modulus, m_star, h))
            if wall_counts[i] > 0:
                k_per_h = stiffness_per_thickness(n_i, c)
                best = max(best, k_per_h * h_i / m_i)
                if c.plastic:
                    room = min(room, thickness_room(limit_per_modulus, m_i, h_i))
        rates[i] = best
        thresholds[i] = thickness[i] + room


@kernel
def stiffest_partner(mass, thickness, concentration, active, partners, counts, wall_counts, i, c):
    """The partner of particle i in its stiffest candidate contact, NO_PARTNER for a wall."""
    best = -1.0
    found = NO_PARTNER
    for a in range(counts[i]):
        j = partners[i, a]
        if active[j] and mass[j] > 0.0:
            r = pair_rate(
                thickness[i],
                thickness[j],
                concentration[i],
                concentration[j],
                mass[i],
                mass[j],
                c,
            )
            if r > best:
                best = r
                found = j
    if wall_counts[i] > 0 and wall_rate(thickness[i], concentration[i], mass[i], c) > best:
        found = NO_PARTNER
    return found


@kernel
def twin_index(mass, thickness, concentration, active, c):
    """The particle with the stiffest pair against an equal twin (m* = m/2), or -1 if none.

    Active particles are used, or all of positive mass if none is active.
    """
    any_active = False
    for i in range(len(mass)):
        if active[i]:
            any_active = True
            break
    best = -1.0
    found = -1
    for i in range(len(mass)):
        if (active[i] or not any_active) and mass[i] > 0.0:
            h = thickness[i]
            n = concentration[i]
            r = pair_rate(h, h, n, n, mass[i], mass[i], c)
            if r > best:
                best = r
                found = i
    return found


@kernel
def stiffest_candidate(
    mass,
    thickness,
    concentration,
    active,
    partners,
    counts,
    wall_counts,
    c,
    limit,
    rates,
    thresholds,
):
    """Largest K_n/m* (1/s^2) over the candidate contacts, Eq. (10), with its particles (i, j).

    j is NO_PARTNER for a wall and i itself for the fallback bound (no candidate contact: the
    particle against an equal twin). Fills ``rates`` and ``thresholds`` for ``limit`` (see
    :func:`candidate_rates`). Returns (0, -1, -1) only if no particle has mass.
    """
    candidate_rates(
        mass,
        thickness,
        concentration,
        active,
        partners,
        counts,
        wall_counts,
        c,
        limit,
        rates,
        thresholds,
    )
    best = 0.0
    i_best = -1
    for i in range(len(rates)):
        if rates[i] > best:
            best = rates[i]
            i_best = i
    if i_best >= 0:
        j = stiffest_partner(
            mass, thickness, concentration, active, partners, counts, wall_counts, i_best, c
        )
        return best, i_best, j
    i_twin = twin_index(mass, thickness, concentration, active, c)
    if i_twin < 0:
        return 0.0, -1, -1
    h = thickness[i_twin]
    n = concentration[i_twin]
    m = mass[i_twin]
    return pair_rate(h, h, n, n, m, m, c), i_twin, i_twin


@kernel
def rates_exceed(
    mass,
    thickness,
    concentration,
    active,
    partners,
    counts,
    wall_counts,
    c,
    limit,
    rates,
    thresholds,
):
    """True if a candidate contact is stiffer than ``limit``; refreshes ``thresholds``.

    Called after a neighbour rebuild inside a batch (new rows may hold a stiffer pair).
    """
    candidate_rates(
        mass,
        thickness,
        concentration,
        active,
        partners,
        counts,
        wall_counts,
        c,
        limit,
        rates,
        thresholds,
    )
    for i in range(len(rates)):
        if rates[i] > limit:
            return True
    return False


@kernel
def thickened_past(thickness, thresholds) -> bool:
    """True if some particle is thicker than its threshold (ridging may have made a contact
    stiffer than the batch's limit). Counts without an early exit, so that the loop runs as
    vector instructions: half the time of a loop that stops at the first hit."""
    count = 0
    for i in range(len(thickness)):
        count += thickness[i] > thresholds[i]
    return count > 0

"""One contact: a pair of particles or a particle and a wall, Eqs. (2)-(9). Units: SI.

The kinematics (overlap, normal, approach and sliding speed), the pair values (reduced mass,
mean h and N, contact length) and the contact's response, each written once and used by the
time step (:mod:`floedem.integrate`) and by the diagnostics
(:mod:`floedem.analysis.diagnostics`), so that what is analysed is what was stepped. The
scalar laws themselves are in :mod:`floedem.physics.contact`.

Geometry: n is the unit vector from particle i to its partner (or to the wall's nearest point),
t = k x n; a force on i is -f_n n + f_t t.
"""

from __future__ import annotations

import math

import numpy as np

from floedem._jit import inline_kernel
from floedem.neighbours import point_segment_distance
from floedem.parameters import LENGTH_CELL
from floedem.physics.contact import (
    clipped_edge,
    concentration_factor,
    contact_length,
    normal_damping,
    normal_force,
    normal_stiffness,
    plastic_force,
    plastic_overlap,
    plastic_stress,
    reduced_mass,
    side_strength,
    tangential_force,
    wall_contact_length,
)

NO_CONTACT = (False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
"""What :func:`pair_contact` and :func:`wall_contact` return for bodies that do not touch."""


@inline_kernel
def contact_response(
    c, overlap, overlap_rate, sliding_velocity, m_eff, h, n_c, length, spring, dt, friction
):
    """Normal force, tangential force, new spring and plastic overlap of one contact.

    ``overlap_rate`` is d(delta)/dt (> 0 approaching), ``sliding_velocity`` the tangential speed
    of the contact point of i relative to the other body, h, n_c, length the pair's thickness,
    concentration and contact length, and ``friction`` the Coulomb coefficient. Eqs. (2)-(9).
    """
    factor = concentration_factor(n_c, c.max_concentration, c.stiffness_exponent)
    k_n = normal_stiffness(c.elastic_modulus, h, factor)
    c_n = normal_damping(c.damping_ratio, m_eff, k_n)
    limit = 0.0
    if c.plastic:
        sigma = plastic_stress(c.plastic_stress_factor, h, factor)
        limit = plastic_force(h, n_c, length, sigma)
    f_n = normal_force(k_n, c_n, overlap, overlap_rate, limit, c.plastic, c.no_tension)
    spring = spring + sliding_velocity * dt
    f_t, spring = tangential_force(
        c.tangential_stiffness_ratio * k_n,
        c.tangential_damping_ratio * c_n,
        spring,
        sliding_velocity,
        f_n,
        friction,
    )
    yielded = 0.0
    if c.plastic and f_n >= limit:
        yielded = plastic_overlap(overlap, limit, k_n)
    return f_n, f_t, spring, yielded


@inline_kernel
def own_strength(c, thickness, concentration):
    """One side's own plastic limit per unit length and per K_p gamma_e (m^2), Eqs. (3), (9)."""
    factor = concentration_factor(concentration, c.max_concentration, c.stiffness_exponent)
    return side_strength(thickness, concentration, factor)


@inline_kernel
def _segment_covers(x, y, segments, vertices, v):
    """True if (x, y) projects strictly inside a segment ending at vertex v (that segment,
    not the vertex, is the contact), so that a wall is never felt twice."""
    for k in range(2, vertices.shape[1]):
        s = int(vertices[v, k])
        if s < 0:
            break
        _, t = point_segment_distance(
            x, y, segments[s, 0], segments[s, 1], segments[s, 2], segments[s, 3]
        )
        if 0.0 < t < 1.0:
            return True
    return False


@inline_kernel
def wall_point(x, y, feature, segments, vertices):
    """Closest point (px, py) of wall feature ``feature`` (a segment, or a vertex numbered after
    the segments) to (x, y), and whether the particle can feel it there (see _segment_covers)."""
    n_seg = len(segments)
    if feature < n_seg:
        f = feature
        _, t = point_segment_distance(
            x, y, segments[f, 0], segments[f, 1], segments[f, 2], segments[f, 3]
        )
        if t <= 0.0 or t >= 1.0:
            return 0.0, 0.0, False
        px = segments[f, 0] + t * (segments[f, 2] - segments[f, 0])
        py = segments[f, 1] + t * (segments[f, 3] - segments[f, 1])
        return px, py, True
    v = feature - n_seg
    if _segment_covers(x, y, segments, vertices, v):
        return 0.0, 0.0, False
    return vertices[v, 0], vertices[v, 1], True


@inline_kernel
def _clip_by_neighbours(
    low,
    high,
    ref,
    offset,
    nx,
    ny,
    owner,
    skip,
    position,
    diameter,
    active,
    partners,
    counts,
    features,
    wall_counts,
    segments,
    vertices,
    skip_feature,
):
    """Clip an edge of particle ``ref``'s power cell by the partners and walls in ``owner``'s
    rows (not ``skip`` nor wall feature ``skip_feature``); see :func:`clipped_edge`."""
    xr = position[ref, 0]
    yr = position[ref, 1]
    rr2 = 0.25 * diameter[ref] ** 2
    for a in range(counts[owner]):
        k = partners[owner, a]
        if k == ref or k == skip or not active[k]:
            continue
        ex = position[k, 0] - xr
        ey = position[k, 1] - yr
        gap = ex * ex + ey * ey - 0.25 * diameter[k] ** 2 + rr2
        low, high = clipped_edge(low, high, offset, nx, ny, ex, ey, gap)
    xo = position[owner, 0]
    yo = position[owner, 1]
    for a in range(wall_counts[owner]):
        if features[owner, a] == skip_feature:
            continue
        px, py, felt = wall_point(xo, yo, features[owner, a], segments, vertices)
        ex = px - xo
        ey = py - yo
        if not felt or (ex == 0.0 and ey == 0.0):
            continue
        gap = 2.0 * ((px - xr) * ex + (py - yr) * ey)
        low, high = clipped_edge(low, high, offset, nx, ny, ex, ey, gap)
    return low, high


@inline_kernel
def pair_cell_edge(
    i,
    j,
    position,
    diameter,
    active,
    width,
    partners,
    counts,
    features,
    wall_counts,
    segments,
    vertices,
):
    """Contact length of a touching pair from their power cells (m), Eq. (3) (ours).

    The edge the radical (power) cells of i and j share, clipped by every other partner and
    wall in either's rows and by the smaller undeformed width W centred on the line of centres,
    and never shorter than the chord of the disks' overlap. Computed from the lower index, so
    i's and j's loops get the same bits.
    """
    a = np.int64(i)  # a prange index is unsigned: mixed with a signed one numba makes a float
    b = np.int64(j)
    lo = min(a, b)
    hi = max(a, b)
    dx = position[hi, 0] - position[lo, 0]
    dy = position[hi, 1] - position[lo, 1]
    dist = math.sqrt(dx * dx + dy * dy)
    nx = dx / dist
    ny = dy / dist
    r_lo2 = 0.25 * diameter[lo] ** 2
    offset = 0.5 * (dist + (r_lo2 - 0.25 * diameter[hi] ** 2) / dist)
    half = 0.5 * min(width[lo], width[hi])
    low, high = -half, half
    for owner in (lo, hi):
        low, high = _clip_by_neighbours(
            low,
            high,
            lo,
            offset,
            nx,
            ny,
            owner,
            hi,
            position,
            diameter,
            active,
            partners,
            counts,
            features,
            wall_counts,
            segments,
            vertices,
            -1,
        )
    chord = 2.0 * math.sqrt(max(r_lo2 - offset * offset, 0.0))
    return max(high - low, chord, 0.0)


@inline_kernel
def wall_cell_edge(
    i,
    feature,
    dist,
    nx,
    ny,
    position,
    diameter,
    active,
    width,
    partners,
    counts,
    features,
    wall_counts,
    segments,
    vertices,
):
    """Contact length of particle i against a wall from its power cell (m), Eq. (3) (ours).

    The part of the wall's line, at distance ``dist`` along n, inside i's cell: clipped by i's
    partners and its other walls and by its undeformed width W, never shorter than the chord
    the wall cuts from the disk.
    """
    half = 0.5 * width[i]
    low, high = _clip_by_neighbours(
        -half,
        half,
        i,
        dist,
        nx,
        ny,
        i,
        -1,
        position,
        diameter,
        active,
        partners,
        counts,
        features,
        wall_counts,
        segments,
        vertices,
        feature,
    )
    chord = 2.0 * math.sqrt(max(0.25 * diameter[i] ** 2 - dist * dist, 0.0))
    return max(high - low, chord, 0.0)


@inline_kernel
def pair_kinematics(i, j, position, velocity, spin, diameter):
    """Whether particles i and j touch, their overlap delta (m), the normal n from i to j, the
    approach speed d(delta)/dt (> 0 closing) and the sliding speed of the contact point of i
    relative to j along t = k x n (m/s), Sec. 2.2."""
    dx = position[j, 0] - position[i, 0]
    dy = position[j, 1] - position[i, 1]
    ri = 0.5 * diameter[i]
    rj = 0.5 * diameter[j]
    reach = ri + rj
    d2 = dx * dx + dy * dy
    if d2 >= reach * reach or d2 == 0.0:  # most partners do not touch: no sqrt
        return False, 0.0, 0.0, 0.0, 0.0, 0.0
    dist = math.sqrt(d2)
    overlap = reach - dist
    if overlap <= 0.0:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0
    nx = dx / dist
    ny = dy / dist
    dvx = velocity[i, 0] - velocity[j, 0]
    dvy = velocity[i, 1] - velocity[j, 1]
    rate = dvx * nx + dvy * ny
    slide = -dvx * ny + dvy * nx + (spin[i] * ri + spin[j] * rj)
    return True, overlap, nx, ny, rate, slide


@inline_kernel
def wall_kinematics(i, feature, position, velocity, spin, diameter, segments, vertices):
    """As :func:`pair_kinematics` for particle i and a wall feature (a body at rest), with the
    distance from the centre to the wall's nearest point (m) after the overlap."""
    xi = position[i, 0]
    yi = position[i, 1]
    px, py, felt = wall_point(xi, yi, feature, segments, vertices)
    if not felt:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    dx = px - xi
    dy = py - yi
    dist = math.sqrt(dx * dx + dy * dy)
    ri = 0.5 * diameter[i]
    overlap = ri - dist
    if overlap <= 0.0 or dist == 0.0:
        return False, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    nx = dx / dist
    ny = dy / dist
    rate = velocity[i, 0] * nx + velocity[i, 1] * ny
    slide = -velocity[i, 0] * ny + velocity[i, 1] * nx + spin[i] * ri
    return True, overlap, dist, nx, ny, rate, slide


@inline_kernel
def pair_contact(
    c,
    i,
    a,
    position,
    velocity,
    spin,
    mass,
    diameter,
    concentration,
    thickness,
    active,
    width,
    partners,
    counts,
    springs,
    features,
    wall_counts,
    segments,
    vertices,
    facet,
    dt,
):
    """Particle i and the a-th partner j of its row, Eqs. (2)-(9).

    Returns (touching, nx, ny, f_n, f_t, spring, yielded): the normal from i to j, the normal
    (repulsive > 0) and tangential force on i, the tangential spring after this step and the
    plastic overlap; :data:`NO_CONTACT` when they do not touch. Pair values: reduced mass, mean
    h and N, and the contact length of the reading (``c.length_mode``).
    """
    j = partners[i, a]
    if not active[j]:
        return NO_CONTACT
    touching, overlap, nx, ny, rate, slide = pair_kinematics(
        i, j, position, velocity, spin, diameter
    )
    if not touching:
        return NO_CONTACT
    if c.length_mode == LENGTH_CELL:
        length = pair_cell_edge(
            i,
            j,
            position,
            diameter,
            active,
            width,
            partners,
            counts,
            features,
            wall_counts,
            segments,
            vertices,
        )
    else:
        length = contact_length(
            c.length_mode, diameter[i], diameter[j], width[i], width[j], facet[i], facet[j]
        )
    f_n, f_t, spring, yielded = contact_response(
        c,
        overlap,
        rate,
        slide,
        reduced_mass(mass[i], mass[j]),
        0.5 * (thickness[i] + thickness[j]),
        0.5 * (concentration[i] + concentration[j]),
        length,
        springs[i, a],
        dt,
        c.friction_coefficient,
    )
    return True, nx, ny, f_n, f_t, spring, yielded


@inline_kernel
def wall_contact(
    c,
    i,
    a,
    position,
    velocity,
    spin,
    mass,
    diameter,
    concentration,
    thickness,
    active,
    width,
    partners,
    counts,
    features,
    wall_counts,
    wall_springs,
    segments,
    vertices,
    facet,
    dt,
):
    """Particle i and the a-th wall feature of its wall row, Eqs. (2)-(9) with the wall a body
    of infinite mass and the particle's own h, N and contact length.

    Returns what :func:`pair_contact` does, n pointing from i to the wall.
    """
    touching, overlap, dist, nx, ny, rate, slide = wall_kinematics(
        i, features[i, a], position, velocity, spin, diameter, segments, vertices
    )
    if not touching:
        return NO_CONTACT
    if c.length_mode == LENGTH_CELL:
        length = wall_cell_edge(
            i,
            features[i, a],
            dist,
            nx,
            ny,
            position,
            diameter,
            active,
            width,
            partners,
            counts,
            features,
            wall_counts,
            segments,
            vertices,
        )
    else:
        length = wall_contact_length(c.length_mode, diameter[i], width[i], facet[i])
    f_n, f_t, spring, yielded = contact_response(
        c,
        overlap,
        rate,
        slide,
        mass[i],
        thickness[i],
        concentration[i],
        length,
        wall_springs[i, a],
        dt,
        c.wall_friction_coefficient,
    )
    return True, nx, ny, f_n, f_t, spring, yielded

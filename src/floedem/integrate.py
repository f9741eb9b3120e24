"""The time step: contact forces, momentum update, plastic deformation. Units: SI.

One step of length dt advances the state from t to t + dt in this order:

1. Rebuild the neighbour rows if any particle moved more than skin/2 since the last build
   (tangential springs are carried over).
2. Contact forces and torques on every particle from its partners and nearby walls, Eqs. (2)-(9),
   at the positions and velocities of time t; tangential springs advance by v_s dt; each particle
   records the largest plastic radius reduction its contacts demand (Sec. 2.3).
3. Momentum, Eq. (1): new velocities with the contact and tilt forces explicit, the quadratic
   air and water drag implicit in the new velocity (linearised about the old one) and the Coriolis
   term centred in time (Crank-Nicolson, which conserves speed exactly); new spin from the torque;
   new positions from the new velocities (semi-implicit Euler).
4. Plastic deformation: each particle shrinks by the largest demand of step 2; its concentration,
   then its thickness, rises so that its mass is unchanged; its spin rises so that its angular
   momentum is unchanged. Then every particle that step 2 found crushed (yielding against a
   partner far larger than itself) merges into that partner, mass and momentum kept.
5. Open boundaries: particles whose centre has crossed one leave the model.

All particle loops are gathers (each particle sums over its own row), so they run in parallel
without atomics and give the same bits whatever the number of threads.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from floedem._jit import kernel, parallel_kernel
from floedem.neighbours import point_segment_distance, rebuild_lists
from floedem.parameters import LENGTH_CELL, LENGTH_FACET
from floedem.physics.contact import (
    clipped_edge,
    concentration_factor,
    contact_length,
    facet_length,
    normal_damping,
    normal_force,
    normal_stiffness,
    overlap_share,
    plastic_force,
    plastic_overlap,
    plastic_stress,
    reduced_mass,
    side_strength,
    tangential_force,
    wall_contact_length,
)
from floedem.physics.forcing import (
    FIELD_GRIDDED,
    STATUS_OK,
    TILT_SSH,
    drag_rate,
    field_velocity,
    gridded_pair,
    tilt_acceleration,
)
from floedem.physics.plasticity import deformed_floes, shrunk_diameter
from floedem.physics.stability import rates_exceed, thickened_past


@kernel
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


@kernel
def own_strength(c, thickness, concentration):
    """One side's own plastic limit per unit length and per K_p gamma_e (m^2), Eqs. (3), (9)."""
    factor = concentration_factor(concentration, c.max_concentration, c.stiffness_exponent)
    return side_strength(thickness, concentration, factor)


@kernel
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


@kernel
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


@kernel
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


@kernel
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


@kernel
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


@parallel_kernel
def particle_facets(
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
    facet,
):
    """Facet length of every particle among its current contacts (pairs and walls), m; see
    :func:`floedem.physics.contact.facet_length`. Overwrites ``facet``."""
    for i in numba.prange(len(diameter)):
        if not active[i]:
            facet[i] = width[i]
            continue
        xi = position[i, 0]
        yi = position[i, 1]
        ri = 0.5 * diameter[i]
        n = 0
        for a in range(counts[i]):
            j = partners[i, a]
            if not active[j]:
                continue
            dx = position[j, 0] - xi
            dy = position[j, 1] - yi
            reach = ri + 0.5 * diameter[j]
            if dx * dx + dy * dy < reach * reach:
                n += 1
        for a in range(wall_counts[i]):
            px, py, felt = wall_point(xi, yi, features[i, a], segments, vertices)
            if felt and (px - xi) ** 2 + (py - yi) ** 2 < ri * ri:
                n += 1
        facet[i] = facet_length(width[i], diameter[i], n)


@parallel_kernel
def accumulate_contact_forces(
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
    wall_springs,
    segments,
    vertices,
    c,
    dt,
    force,
    torque,
    shrink,
    crush,
    facet,
):
    """Contact force, torque and plastic radius demand on every particle (overwrites outputs).

    ``crush[i]`` is the partner particle i is to be crushed into (-1: none), see
    :func:`merge_crushed`; returns how many particles are to be. Arrays are separate arguments,
    not tuples: numba's parallel loops lose writes to arrays unpacked from a tuple argument.
    """
    crushed = 0
    for i in numba.prange(len(mass)):
        fx = 0.0
        fy = 0.0
        tq = 0.0
        demand = 0.0
        target = -1
        if active[i]:
            xi = position[i, 0]
            yi = position[i, 1]
            ri = 0.5 * diameter[i]
            for a in range(counts[i]):
                j = partners[i, a]
                if not active[j]:
                    if springs[i, a] != 0.0:  # a contact that ended; skip the write otherwise
                        springs[i, a] = 0.0
                    continue
                dx = position[j, 0] - xi
                dy = position[j, 1] - yi
                rj = 0.5 * diameter[j]
                reach = ri + rj
                d2 = dx * dx + dy * dy
                if d2 >= reach * reach or d2 == 0.0:  # most partners do not touch: no sqrt
                    if springs[i, a] != 0.0:  # a contact that ended; skip the write otherwise
                        springs[i, a] = 0.0
                    continue
                dist = math.sqrt(d2)
                overlap = reach - dist
                if overlap <= 0.0:
                    if springs[i, a] != 0.0:  # a contact that ended; skip the write otherwise
                        springs[i, a] = 0.0
                    continue
                nx = dx / dist
                ny = dy / dist
                dvx = velocity[i, 0] - velocity[j, 0]
                dvy = velocity[i, 1] - velocity[j, 1]
                rate = dvx * nx + dvy * ny
                slide = -dvx * ny + dvy * nx + (spin[i] * ri + spin[j] * rj)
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
                        c.length_mode,
                        diameter[i],
                        diameter[j],
                        width[i],
                        width[j],
                        facet[i],
                        facet[j],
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
                springs[i, a] = spring
                fx += -f_n * nx - f_t * ny
                fy += -f_n * ny + f_t * nx
                tq += ri * f_t
                if yielded > 0.0:
                    share = overlap_share(
                        c.split_by_strength,
                        own_strength(c, thickness[i], concentration[i]),
                        own_strength(c, thickness[j], concentration[j]),
                    )
                    demand = max(demand, share * yielded)
                    if diameter[i] < c.merge_ratio * diameter[j] and (
                        target < 0 or diameter[j] > diameter[target]
                    ):  # crushed between a far larger partner and whatever holds it
                        target = j
            for a in range(wall_counts[i]):
                px, py, felt = wall_point(xi, yi, features[i, a], segments, vertices)
                if not felt:
                    wall_springs[i, a] = 0.0
                    continue
                dx = px - xi
                dy = py - yi
                dist = math.sqrt(dx * dx + dy * dy)
                overlap = ri - dist
                if overlap <= 0.0 or dist == 0.0:
                    wall_springs[i, a] = 0.0
                    continue
                nx = dx / dist
                ny = dy / dist
                dvx = velocity[i, 0]
                dvy = velocity[i, 1]
                rate = dvx * nx + dvy * ny
                slide = -dvx * ny + dvy * nx + spin[i] * ri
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
                wall_springs[i, a] = spring
                fx += -f_n * nx - f_t * ny
                fy += -f_n * ny + f_t * nx
                tq += ri * f_t
                demand = max(demand, yielded)
        force[i, 0] = fx
        force[i, 1] = fy
        torque[i] = tq
        shrink[i] = demand
        crush[i] = target
        if target >= 0:
            crushed += 1
    return crushed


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


@kernel
def has_left(x, y, boundaries):
    """True if the point has crossed to the outer side of an open boundary."""
    for k in range(len(boundaries)):
        x0, y0, x1, y1, nx, ny = boundaries[k]
        if (x - x0) * nx + (y - y0) * ny > 0.0:
            tx = x1 - x0
            ty = y1 - y0
            t = ((x - x0) * tx + (y - y0) * ty) / (tx * tx + ty * ty)
            if 0.0 <= t <= 1.0:
                return True
    return False


PROBLEM_WIND = 1
PROBLEM_CURRENT = 2
PROBLEM_TILT = 3
PROBLEM_CODE_BASE = 10
"""A forcing problem's code is PROBLEM_CODE_BASE * field + status (forcing.STATUS_*)."""


@kernel
def record_forcing_problem(problems, i, wind_status, cur_status, tilt_status, t, x, y):
    """Write the first forcing problem of particle i: (code, time, x, y) in ``problems[i]``."""
    if problems[i, 0] != 0.0:
        return
    if wind_status != STATUS_OK:
        code = PROBLEM_CODE_BASE * PROBLEM_WIND + wind_status
    elif cur_status != STATUS_OK:
        code = PROBLEM_CODE_BASE * PROBLEM_CURRENT + cur_status
    else:
        code = PROBLEM_CODE_BASE * PROBLEM_TILT + tilt_status
    problems[i, 0] = code
    problems[i, 1] = t
    problems[i, 2] = x
    problems[i, 3] = y


@parallel_kernel
def advance_particles(
    position,
    velocity,
    spin,
    mass,
    diameter,
    concentration,
    thickness,
    active,
    width,
    wind_kind,
    wind_p,
    wind_s,
    wind_g,
    wind_l,
    cur_kind,
    cur_p,
    cur_s,
    cur_g,
    cur_l,
    tilt_kind,
    tilt_p,
    tilt_g,
    tilt_l,
    coriolis,
    problems,
    c,
    force,
    torque,
    shrink,
    open_boundaries,
    reference,
    skin,
    dt,
    time,
):
    """Steps 3-5 for every particle; returns how many moved more than skin/2 since the build.

    Fields are evaluated at the positions and the time ``time`` of the start of the step; a
    particle whose forcing is outside its grid, its records or NaN gets zero there and its first
    such event is written to ``problems`` (see :func:`record_forcing_problem`).
    """
    limit = (0.5 * skin) ** 2
    moved = 0
    for i in numba.prange(len(mass)):
        if not active[i]:
            continue
        x = position[i, 0]
        y = position[i, 1]
        vx = velocity[i, 0]
        vy = velocity[i, 1]
        m = mass[i]
        area = 0.25 * math.pi * diameter[i] * diameter[i]
        if c.drag_on_floes:
            area *= concentration[i]
        # gridded fields apart, so that the analytic path stays small and inlined
        wind_status = STATUS_OK
        cur_status = STATUS_OK
        tilt_status = STATUS_OK
        if wind_kind == FIELD_GRIDDED:
            wu, wv, wind_status = gridded_pair(wind_p, wind_g, wind_l, x, y, time)
        else:
            wu, wv = field_velocity(wind_kind, wind_p, wind_s, i, x, y)
        if cur_kind == FIELD_GRIDDED:
            cu, cv, cur_status = gridded_pair(cur_p, cur_g, cur_l, x, y, time)
        else:
            cu, cv = field_velocity(cur_kind, cur_p, cur_s, i, x, y)
        if tilt_kind == TILT_SSH:
            gx, gy, tilt_status = gridded_pair(tilt_p, tilt_g, tilt_l, x, y, time)
        else:
            gx, gy = tilt_acceleration(tilt_kind, tilt_p, coriolis[i], cu, cv)
        if wind_status != STATUS_OK or cur_status != STATUS_OK or tilt_status != STATUS_OK:
            record_forcing_problem(problems, i, wind_status, cur_status, tilt_status, time, x, y)
        vx, vy = momentum_update(
            m,
            vx,
            vy,
            force[i, 0] + m * gx,
            force[i, 1] + m * gy,
            drag_rate(c.air_drag, area, wu - vx, wv - vy),
            drag_rate(c.water_drag, area, cu - vx, cv - vy),
            wu,
            wv,
            cu,
            cv,
            coriolis[i],
            dt,
        )
        velocity[i, 0] = vx
        velocity[i, 1] = vy
        if c.rotation:
            spin[i] += dt * torque[i] / (0.125 * m * diameter[i] * diameter[i])
        x += dt * vx
        y += dt * vy
        position[i, 0] = x
        position[i, 1] = y
        if shrink[i] > 0.0:
            d_new = shrunk_diameter(diameter[i], shrink[i])
            n_new, h_new = deformed_floes(
                m, d_new, concentration[i], thickness[i], c.max_concentration, c.ice_density
            )
            # the spin keeps the angular momentum m D^2 omega / 8 as the particle shrinks
            spin[i] *= (diameter[i] / d_new) ** 2
            diameter[i] = d_new
            concentration[i] = n_new
            thickness[i] = h_new
        if has_left(x, y, open_boundaries):
            active[i] = False
        dx = x - reference[i, 0]
        dy = y - reference[i, 1]
        if dx * dx + dy * dy > limit:
            moved += 1
    return moved


@kernel
def merge_crushed(velocity, spin, mass, diameter, concentration, thickness, active, crush, c):
    """Step 4b: crush each marked particle into its partner (Sec. 2.3).

    The partner keeps its diameter and position and takes the crushed particle's mass, its
    linear momentum and its spin angular momentum; its concentration, then its thickness, rise
    so that m = rho_i h N pi D^2/4 holds. The crushed particle leaves the model with mass 0, so
    the total mass is unchanged. Serial: a particle that is itself crushed this step keeps what
    is crushed into it for a later step. ``c.merge_ratio`` and the marks come from
    :func:`accumulate_contact_forces`.
    """
    for i in range(len(mass)):
        j = crush[i]
        if j < 0:
            continue
        crush[i] = -1
        if not (active[i] and active[j]) or crush[j] >= 0:
            continue
        m_i = mass[i]
        m_j = mass[j]
        total = m_i + m_j
        velocity[j, 0] = (m_i * velocity[i, 0] + m_j * velocity[j, 0]) / total
        velocity[j, 1] = (m_i * velocity[i, 1] + m_j * velocity[j, 1]) / total
        spin_momentum = m_i * diameter[i] ** 2 * spin[i] + m_j * diameter[j] ** 2 * spin[j]
        spin[j] = spin_momentum / (total * diameter[j] ** 2)
        n_new, h_new = deformed_floes(
            total, diameter[j], concentration[j], thickness[j], c.max_concentration, c.ice_density
        )
        mass[j] = total
        concentration[j] = n_new
        thickness[j] = h_new
        mass[i] = 0.0
        velocity[i, 0] = 0.0
        velocity[i, 1] = 0.0
        spin[i] = 0.0
        active[i] = False


@kernel
def contact_facets(state, lists, segments, vertices, c, facet):
    """Fill ``facet`` by :func:`particle_facets` on the model's tuples when the contact length
    is read from facets; otherwise no contact length uses it and it is left as it is."""
    if c.length_mode == LENGTH_FACET:
        partners, counts, _, features, wall_counts, _ = lists
        particle_facets(
            state[0],
            state[4],
            state[7],
            state[8],
            partners,
            counts,
            features,
            wall_counts,
            segments,
            vertices,
            facet,
        )


@kernel
def contact_forces(state, lists, segments, vertices, c, dt, work):
    """Step 2 for every particle: :func:`accumulate_contact_forces` on the model's tuples;
    returns how many particles are marked to be crushed."""
    force, torque, shrink, crush, facet = work
    contact_facets(state, lists, segments, vertices, c, facet)
    return accumulate_contact_forces(
        *state, *lists, segments, vertices, c, dt, force, torque, shrink, crush, facet
    )


REBUILD_OK = 0
REBUILD_OVERFLOW = 1
STEP_STALE_DT = 2
"""run_steps stopped early: a candidate contact may be stiffer than the batch's limit."""


@kernel
def run_steps(
    nsteps,
    dt,
    state,
    forcing,
    c,
    lists,
    scratch,
    reference,
    method,
    skin,
    segments,
    vertices,
    open_boundaries,
    work,
    time,
    stiffness_limit,
    rates,
    thresholds,
):
    """Advance ``nsteps`` steps of ``dt`` in compiled code from time ``time`` (s).

    Returns (steps done, status, rebuilds, longest partner row, longest wall row); status is
    REBUILD_OVERFLOW when a row outgrew its capacity, after which the caller grows the rows and
    calls again for the remaining steps. With a finite ``stiffness_limit`` (K_n/m*, 1/s^2) the
    batch stops early with STEP_STALE_DT when a candidate contact may exceed it: after a
    rebuild whose rows hold a stiffer pair (before that step's forces), or after a step in which
    a particle thickened past its threshold in ``thresholds`` (see
    :mod:`floedem.physics.stability`; ``rates`` is scratch); the caller then picks a new dt.
    """
    force, torque, shrink, crush, _ = work
    position, diameter, active = state[0], state[4], state[7]
    rebuilds = 0
    moved = 0
    checking = stiffness_limit < math.inf
    count = nsteps
    status = REBUILD_OK
    for step in range(nsteps):
        if moved > 0:
            done, longest, longest_wall = rebuild_lists(
                method,
                position,
                diameter,
                active,
                skin,
                segments,
                vertices,
                lists,
                scratch,
                reference,
            )
            if not done:
                return step, REBUILD_OVERFLOW, rebuilds, longest, longest_wall
            rebuilds += 1
            if checking and rates_exceed(
                state[3],
                state[6],
                state[5],
                active,
                lists[0],
                lists[1],
                lists[4],
                c,
                stiffness_limit,
                rates,
                thresholds,
            ):
                return step, STEP_STALE_DT, rebuilds, 0, 0
        crushing = contact_forces(state, lists, segments, vertices, c, dt, work)
        moved = advance_particles(
            *state,
            *forcing,
            c,
            force,
            torque,
            shrink,
            open_boundaries,
            reference,
            skin,
            dt,
            time + step * dt,
        )
        if crushing > 0:
            merge_crushed(*state[1:8], crush, c)
        if checking and c.plastic and thickened_past(state[6], thresholds):
            count = step + 1
            status = STEP_STALE_DT
            break
    if moved > 0:
        done, longest, longest_wall = rebuild_lists(
            method, position, diameter, active, skin, segments, vertices, lists, scratch, reference
        )
        if not done:
            return count, REBUILD_OVERFLOW, rebuilds, longest, longest_wall
        rebuilds += 1
    return count, status, rebuilds, 0, 0


def work_arrays(n: int) -> tuple[np.ndarray, ...]:
    """Scratch arrays for force (n, 2), torque (n,), plastic demand (n,), the partner each
    particle is to be crushed into (n,), -1 for none, and each particle's facet length (n,)."""
    return (
        np.zeros((n, 2)),
        np.zeros(n),
        np.zeros(n),
        np.full(n, -1, dtype=np.int64),
        np.zeros(n),
    )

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

Step 2 computes each touching pair once, from its lower index, into a buffer numbered by the
rows (``neighbours.index_pairs``), then each particle gathers its pairs and walls in its row's
order; where few particles touch, each particle computes its whole row instead (both sides of
every pair), which gives the same bits in one pass. Every loop writes only what belongs to its
own particle or pair, so it runs in parallel without atomics and gives the same bits whatever
the number of threads.
"""

from __future__ import annotations

import enum
import math

import numba
import numpy as np

from floedem._jit import inline_kernel, kernel, parallel_kernel
from floedem.bonds import bond_pass
from floedem.forcing.fields import (
    FIELD_GRIDDED,
    GRID_SHARED,
    STATUS_OK,
    TILT_SSH,
    field_velocity,
    grid_position,
    gridded_pair,
    gridded_pair_at,
    record_forcing_problem,
    tilt_acceleration,
)
from floedem.neighbours import PAIR_VALUE_NAMES, index_pairs, rebuild_lists
from floedem.parameters import LENGTH_FACET
from floedem.physics.contact import (
    facet_length,
    overlap_share,
)
from floedem.physics.momentum import drag_area, drag_rate, momentum_update
from floedem.physics.pairs import (
    own_strength,
    pair_contact,
    pair_kinematics,
    wall_contact,
    wall_kinematics,
)
from floedem.physics.plasticity import deformed_floes, shrunk_diameter
from floedem.physics.stability import rates_exceed, thickened_past

PAIR_FX, PAIR_FY, PAIR_FT, PAIR_YIELDED, PAIR_SPRING = (
    PAIR_VALUE_NAMES.index(name)
    for name in ("force_x", "force_y", "tangential_force", "plastic_overlap", "spring")
)


@parallel_kernel
def particle_facets(
    position,
    velocity,
    spin,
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
    :func:`floedem.physics.contact.facet_length`. A contact is one the step's own
    :func:`~floedem.physics.pairs.pair_kinematics` / ``wall_kinematics`` finds touching.
    Overwrites ``facet``."""
    for i in numba.prange(len(diameter)):
        if not active[i]:
            facet[i] = width[i]
            continue
        n = 0
        for a in range(counts[i]):
            j = partners[i, a]
            if active[j] and pair_kinematics(i, j, position, velocity, spin, diameter)[0]:
                n += 1
        for a in range(wall_counts[i]):
            f = features[i, a]
            if wall_kinematics(i, f, position, velocity, spin, diameter, segments, vertices)[0]:
                n += 1
        facet[i] = facet_length(width[i], diameter[i], n)


@inline_kernel
def partner_side(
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
    """The contact of particle i with the a-th partner of its row from i's side: whether they
    touch, the force on i (x, y), the tangential force, the plastic overlap and the new spring;
    sets i's spring for that partner (0 once a contact ended; no write when it was 0)."""
    touching, nx, ny, f_n, f_t, spring, yielded = pair_contact(
        c, i, a, position, velocity, spin, mass, diameter, concentration, thickness, active,
        width, partners, counts, springs, features, wall_counts, segments, vertices, facet, dt,
    )  # fmt: skip
    if not touching:
        if springs[i, a] != 0.0:  # a contact that ended; skip the write otherwise
            springs[i, a] = 0.0
        return False, 0.0, 0.0, 0.0, 0.0, 0.0
    springs[i, a] = spring
    return True, -f_n * nx - f_t * ny, -f_n * ny + f_t * nx, f_t, yielded, spring


@inline_kernel
def yield_demand(c, i, j, yielded, diameter, concentration, thickness, demand, target):
    """Particle i's plastic radius demand and crush target after a contact with partner j
    that yielded by ``yielded`` (m): i's share of the overlap (Sec. 2.3) if larger than the
    demand so far, and j as the target if i is to be crushed into it."""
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
    return demand, target


@inline_kernel
def forces_from_partners(
    c,
    i,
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
    facet,
    dt,
):
    """Force (x, y), torque, plastic radius demand on particle i from its partners, and the
    partner it is to be crushed into (-1: none); advances its tangential springs."""
    fx = fy = tq = demand = 0.0
    target = -1
    ri = 0.5 * diameter[i]
    for a in range(counts[i]):
        touching, gx, gy, f_t, yielded, _ = partner_side(
            c, i, a, position, velocity, spin, mass, diameter, concentration, thickness, active,
            width, partners, counts, springs, features, wall_counts, segments, vertices, facet, dt,
        )  # fmt: skip
        if not touching:
            continue
        fx += gx
        fy += gy
        tq += ri * f_t
        if yielded > 0.0:
            demand, target = yield_demand(
                c, i, np.int64(partners[i, a]), yielded, diameter, concentration, thickness,
                demand, target,
            )  # fmt: skip
    return fx, fy, tq, demand, target


@inline_kernel
def forces_from_walls(
    c,
    i,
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
    facet,
    dt,
    fx,
    fy,
    tq,
    demand,
):
    """Add to the force (x, y), torque and plastic radius demand on particle i those from the
    walls in its wall row (the particle takes all of a wall contact's plastic overlap); advances
    its wall springs. The sums continue those of its partners, in the same order as ever."""
    ri = 0.5 * diameter[i]
    for a in range(wall_counts[i]):
        touching, nx, ny, f_n, f_t, spring, yielded = wall_contact(
            c, i, a, position, velocity, spin, mass, diameter, concentration, thickness, active,
            width, partners, counts, features, wall_counts, wall_springs, segments, vertices,
            facet, dt,
        )  # fmt: skip
        wall_springs[i, a] = spring  # 0 when not touching
        if not touching:
            continue
        fx += -f_n * nx - f_t * ny
        fy += -f_n * ny + f_t * nx
        tq += ri * f_t
        demand = max(demand, yielded)
    return fx, fy, tq, demand


@parallel_kernel
def pair_forces(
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
    c,
    dt,
    facet,
    pair_ids,
    values,
):
    """Every pair of the rows once, from its lower index i, Eqs. (2)-(9): the force on i (x, y),
    the tangential force, the plastic overlap and the new tangential spring into ``values``
    (laid out as ``neighbours.PAIR_VALUE_NAMES``), all zero for a pair that does not touch;
    advances the spring in i's row. The partner's side is the same contact seen from j
    (``pair_contact`` gives j the same bits with n reversed), gathered by
    :func:`forces_from_pairs`. Every pair is written, touching or not, so that the gather
    reads without a branch on which touch (one the processor cannot predict)."""
    for i in numba.prange(len(mass)):
        me = np.int64(i)
        live = active[i]
        for a in range(counts[i]):
            if np.int64(partners[i, a]) <= me:
                continue
            p = pair_ids[i, a]
            gx, gy, f_t, yielded, spring = 0.0, 0.0, 0.0, 0.0, 0.0
            if live:  # an inactive particle's own springs are left as they are
                _, gx, gy, f_t, yielded, spring = partner_side(
                    c, i, a, position, velocity, spin, mass, diameter, concentration, thickness,
                    active, width, partners, counts, springs, features, wall_counts, segments,
                    vertices, facet, dt,
                )  # fmt: skip
            values[p, PAIR_FX] = gx
            values[p, PAIR_FY] = gy
            values[p, PAIR_FT] = f_t
            values[p, PAIR_YIELDED] = yielded
            values[p, PAIR_SPRING] = spring


@inline_kernel
def forces_from_pairs(
    c,
    i,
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
    facet,
    dt,
    pair_ids,
    values,
):
    """Force (x, y), torque, plastic radius demand on particle i from the pairs of its row as
    :func:`pair_forces` stored them, in the row's order (so the sums are those of
    :func:`forces_from_partners`), and the partner it is to be crushed into (-1: none); i's
    copy of the spring of a pair whose lower index is the partner follows that pair's.

    A pair that does not touch adds its stored zeros: x + 0 is x for every sum here (none is
    ever -0, as each starts at +0), so the sums keep the bits of touching pairs alone."""
    fx = fy = tq = demand = 0.0
    target = -1
    ri = 0.5 * diameter[i]
    me = np.int64(i)
    for a in range(counts[i]):
        j = np.int64(partners[i, a])
        p = pair_ids[i, a]
        if p < 0:  # the partner's row lacks i: the contact from this side alone
            _, gx, gy, f_t, yielded, _ = partner_side(
                c, i, a, position, velocity, spin, mass, diameter, concentration, thickness,
                active, width, partners, counts, springs, features, wall_counts, segments,
                vertices, facet, dt,
            )  # fmt: skip
        else:
            lower = j < me  # stored for j: i's side is the opposite force, and j's spring
            if lower:
                springs[i, a] = values[p, PAIR_SPRING]
            side = -1.0 if lower else 1.0
            gx = side * values[p, PAIR_FX]
            gy = side * values[p, PAIR_FY]
            f_t = values[p, PAIR_FT]
            yielded = values[p, PAIR_YIELDED]
        fx += gx
        fy += gy
        tq += ri * f_t
        if yielded > 0.0:
            demand, target = yield_demand(
                c, i, j, yielded, diameter, concentration, thickness, demand, target
            )
    return fx, fy, tq, demand, target


@parallel_kernel
def gather_contact_forces(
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
    pair_ids,
    values,
    by_pairs,
):
    """Each particle's sums over the pairs of its row and its walls
    (:func:`forces_from_walls`) into force, torque, shrink and crush; returns how many
    particles are to be crushed. The pairs as :func:`pair_forces` stored them
    (:func:`forces_from_pairs`) or, without ``by_pairs``, each computed here
    (:func:`forces_from_partners`)."""
    crushed = 0
    for i in numba.prange(len(mass)):
        fx = fy = tq = demand = 0.0
        target = -1
        if active[i]:
            if by_pairs:
                fx, fy, tq, demand, target = forces_from_pairs(
                    c, i, position, velocity, spin, mass, diameter, concentration, thickness,
                    active, width, partners, counts, springs, features, wall_counts,
                    wall_springs, segments, vertices, facet, dt, pair_ids, values,
                )  # fmt: skip
            else:
                fx, fy, tq, demand, target = forces_from_partners(
                    c, i, position, velocity, spin, mass, diameter, concentration, thickness,
                    active, width, partners, counts, springs, features, wall_counts,
                    wall_springs, segments, vertices, facet, dt,
                )  # fmt: skip
            fx, fy, tq, demand = forces_from_walls(
                c, i, position, velocity, spin, mass, diameter, concentration, thickness, active,
                width, partners, counts, springs, features, wall_counts, wall_springs, segments,
                vertices, facet, dt, fx, fy, tq, demand,
            )  # fmt: skip
        force[i, 0] = fx
        force[i, 1] = fy
        torque[i] = tq
        shrink[i] = demand
        crush[i] = target
        if target >= 0:
            crushed += 1
    return crushed


@kernel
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
    pair_ids,
    values,
):
    """Contact force, torque and plastic radius demand on every particle (overwrites outputs):
    each pair computed once (:func:`pair_forces`), then gathered by each particle in its row's
    order with its walls (:func:`gather_contact_forces`), so the bits do not depend on the
    thread count. ``pair_ids`` numbers the rows' pairs (``neighbours.index_pairs``),
    and ``values`` holds them.

    ``crush[i]`` is the partner particle i is to be crushed into (-1: none), see
    :func:`merge_crushed`; returns how many particles are to be. Arrays are separate arguments,
    not tuples: numba's parallel loops lose writes to arrays unpacked from a tuple argument.
    """
    pair_forces(
        position, velocity, spin, mass, diameter, concentration, thickness, active, width,
        partners, counts, springs, features, wall_counts, segments, vertices, c, dt, facet,
        pair_ids, values,
    )  # fmt: skip
    return gather_contact_forces(
        position, velocity, spin, mass, diameter, concentration, thickness, active, width,
        partners, counts, springs, features, wall_counts, wall_springs, segments, vertices, c,
        dt, force, torque, shrink, crush, facet, pair_ids, values, True,
    )  # fmt: skip


@kernel
def accumulate_contact_forces_by_rows(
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
    """As :func:`accumulate_contact_forces` in one pass, each pair computed from both of its
    sides (each particle over its whole row, :func:`forces_from_partners`): the same bits at
    twice the work per touching pair, but one pass over the rows instead of one and a half,
    which is faster where few particles touch (``Model.pair_pass_from``;
    benchmarks/RESULTS.md). No pair buffer is read."""
    no_ids = np.zeros((0, 0), dtype=partners.dtype)
    no_values = np.zeros((0, 0))
    return gather_contact_forces(
        position, velocity, spin, mass, diameter, concentration, thickness, active, width,
        partners, counts, springs, features, wall_counts, wall_springs, segments, vertices, c,
        dt, force, torque, shrink, crush, facet, no_ids, no_values, False,
    )  # fmt: skip


@inline_kernel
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


@inline_kernel
def forcing_at(
    i, x, y, time, wind_kind, wind_p, wind_s, wind_g, wind_l, cur_kind, cur_p, cur_s, cur_g,
    cur_l, tilt_kind, tilt_p, tilt_g, tilt_l, coriolis, problems,
):  # fmt: skip
    """Wind (wu, wv), current (cu, cv) (m/s) and tilt acceleration (gx, gy) (m/s^2) at particle
    i, at (x, y) and ``time``; a forcing outside its grid or records, or NaN, is zero and its
    first such event is written to ``problems`` (see :func:`record_forcing_problem`)."""
    # gridded fields apart, so that the analytic path stays small and inlined
    wind_status = STATUS_OK
    cur_status = STATUS_OK
    tilt_status = STATUS_OK
    if wind_kind == FIELD_GRIDDED:
        wu, wv, wind_status = gridded_pair(wind_p, wind_g, wind_l, x, y, time)
    else:
        wu, wv = field_velocity(wind_kind, wind_p, wind_s, i, x, y)
    cur_where = (0.0, 0.0, False, 0, 0, 0.0, 0.0)  # the particle on the current's grid
    if cur_kind == FIELD_GRIDDED:
        cur_where = grid_position(cur_p, cur_l, cur_g.shape[2], cur_g.shape[1], x, y)
        cu, cv, cur_status = gridded_pair_at(cur_p, cur_g, cur_l, cur_where, time)
    else:
        cu, cv = field_velocity(cur_kind, cur_p, cur_s, i, x, y)
    if tilt_kind == TILT_SSH and cur_kind == FIELD_GRIDDED and tilt_p[GRID_SHARED] != 0.0:
        gx, gy, tilt_status = gridded_pair_at(tilt_p, tilt_g, tilt_l, cur_where, time)
    elif tilt_kind == TILT_SSH:
        gx, gy, tilt_status = gridded_pair(tilt_p, tilt_g, tilt_l, x, y, time)
    else:
        gx, gy = tilt_acceleration(tilt_kind, tilt_p, coriolis[i], cu, cv)
    if wind_status != STATUS_OK or cur_status != STATUS_OK or tilt_status != STATUS_OK:
        record_forcing_problem(problems, i, wind_status, cur_status, tilt_status, time, x, y)
    return wu, wv, cu, cv, gx, gy


@inline_kernel
def deform(i, radius_reduction, mass, diameter, concentration, thickness, spin, c):
    """Step 4 for particle i: shrink by ``radius_reduction``, concentration then thickness up
    so that the mass is unchanged, spin up so that the angular momentum is, Sec. 2.3."""
    d_new = shrunk_diameter(diameter[i], radius_reduction)
    n_new, h_new = deformed_floes(
        mass[i], d_new, concentration[i], thickness[i], c.max_concentration, c.ice_density
    )
    # the spin keeps the angular momentum m D^2 omega / 8 as the particle shrinks
    spin[i] *= (diameter[i] / d_new) ** 2
    diameter[i] = d_new
    concentration[i] = n_new
    thickness[i] = h_new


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

    Fields are evaluated at the positions and the time ``time`` of the start of the step
    (:func:`forcing_at`).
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
        area = drag_area(c.drag_on_floes, diameter[i], concentration[i])
        wu, wv, cu, cv, gx, gy = forcing_at(
            i, x, y, time, wind_kind, wind_p, wind_s, wind_g, wind_l, cur_kind, cur_p, cur_s,
            cur_g, cur_l, tilt_kind, tilt_p, tilt_g, tilt_l, coriolis, problems,
        )  # fmt: skip
        drag_a = drag_rate(c.air_drag, area, wu - vx, wv - vy)
        drag_w = drag_rate(c.water_drag, area, cu - vx, cv - vy)
        fx = force[i, 0] + m * gx
        fy = force[i, 1] + m * gy
        vx, vy = momentum_update(m, vx, vy, fx, fy, drag_a, drag_w, wu, wv, cu, cv, coriolis[i], dt)
        velocity[i, 0] = vx
        velocity[i, 1] = vy
        if c.rotation:
            spin[i] += dt * torque[i] / (0.125 * m * diameter[i] * diameter[i])
        x += dt * vx
        y += dt * vy
        position[i, 0] = x
        position[i, 1] = y
        if shrink[i] > 0.0:
            deform(i, shrink[i], mass, diameter, concentration, thickness, spin, c)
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
            state[1],
            state[2],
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
def contact_forces(state, lists, pairs, segments, vertices, c, dt, work, by_pairs):
    """Step 2 for every particle on the model's tuples: each pair once
    (:func:`accumulate_contact_forces`; ``pairs``: the rows' pair numbers and the pair buffer)
    or, with ``by_pairs`` False, each pair from both sides
    (:func:`accumulate_contact_forces_by_rows`, faster where few particles touch); the same
    bits either way. Returns how many particles are marked to be crushed."""
    force, torque, shrink, crush, facet = work
    contact_facets(state, lists, segments, vertices, c, facet)
    if by_pairs:
        return accumulate_contact_forces(
            *state, *lists, segments, vertices, c, dt, force, torque, shrink, crush, facet,
            pairs[0], pairs[1],
        )  # fmt: skip
    return accumulate_contact_forces_by_rows(
        *state, *lists, segments, vertices, c, dt, force, torque, shrink, crush, facet
    )


@parallel_kernel
def touching_pairs(position, velocity, spin, diameter, active, partners, counts):
    """Number of touching pairs of particles in the rows (each pair once)."""
    total = 0
    for i in numba.prange(len(diameter)):
        me = np.int64(i)
        if not active[i]:
            continue
        for a in range(counts[i]):
            j = np.int64(partners[i, a])
            if j > me and active[j]:
                total += pair_kinematics(i, j, position, velocity, spin, diameter)[0]
    return total


class StepStatus(enum.IntEnum):
    """How :func:`run_steps` ended."""

    OK = 0
    ROW_OVERFLOW = 1  # a neighbour row outgrew its capacity: grow the rows and call again
    STALE_DT = 2  # a candidate contact may be stiffer than the batch's limit: choose dt again
    PAIR_OVERFLOW = 3  # the rebuilt rows hold more pairs than the buffer: index, call again


REBUILD_OK = int(StepStatus.OK)
REBUILD_OVERFLOW = int(StepStatus.ROW_OVERFLOW)
STEP_STALE_DT = int(StepStatus.STALE_DT)
PAIR_OVERFLOW = int(StepStatus.PAIR_OVERFLOW)


@kernel
def run_steps(
    nsteps,
    dt,
    state,
    forcing,
    c,
    lists,
    scratch,
    pairs,
    by_pairs,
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
    bonds,
):
    """Advance ``nsteps`` steps of ``dt`` in compiled code from time ``time`` (s).

    Returns (steps done, status, rebuilds, longest partner row, longest wall row); status is
    REBUILD_OVERFLOW when a row outgrew its capacity, after which the caller grows the rows and
    calls again for the remaining steps; PAIR_OVERFLOW when the rebuilt rows hold more pairs
    than ``pairs`` has room for (``ContactLists.index`` grows it). With ``by_pairs`` each pair
    is computed once (:func:`contact_forces`): ``pairs`` must then number the rows' pairs on
    entry (``ContactLists.index``), and each rebuild numbers them anew. With a finite
    ``stiffness_limit`` (K_n/m*, 1/s^2) the batch stops early with STEP_STALE_DT when a
    candidate contact may exceed it: after a rebuild whose rows hold a stiffer pair (before
    that step's forces), or after a step in which a particle thickened past its threshold in
    ``thresholds`` (see :mod:`floedem.physics.stability`; ``rates`` is scratch); the caller
    then picks a new dt. ``bonds`` is the bond table's tuple (``BondTable.arrays``; empty
    without bonds): each step adds the bonds' forces after the contacts' (:func:`bond_pass`).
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
                method, position, diameter, active, skin, segments, vertices, lists, scratch,
                reference,
            )  # fmt: skip
            if not done:
                return step, REBUILD_OVERFLOW, rebuilds, longest, longest_wall
            rebuilds += 1
            if by_pairs and index_pairs(lists[0], lists[1], pairs[0], pairs[2]) > len(pairs[1]):
                return step, PAIR_OVERFLOW, rebuilds, 0, 0
            mass, thickness, concentration = state[3], state[6], state[5]
            if checking and rates_exceed(
                mass, thickness, concentration, active, lists[0], lists[1], lists[4], c,
                stiffness_limit, rates, thresholds,
            ):  # fmt: skip
                return step, STEP_STALE_DT, rebuilds, 0, 0
        crushing = contact_forces(state, lists, pairs, segments, vertices, c, dt, work, by_pairs)
        bond_pass(state, bonds, segments, c, dt, work)
        moved = advance_particles(
            *state, *forcing, c, force, torque, shrink, open_boundaries, reference, skin, dt,
            time + step * dt,
        )  # fmt: skip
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
        if by_pairs and index_pairs(lists[0], lists[1], pairs[0], pairs[2]) > len(pairs[1]):
            return count, PAIR_OVERFLOW, rebuilds, 0, 0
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

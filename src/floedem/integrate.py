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
   momentum is unchanged.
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
from floedem.physics.contact import (
    concentration_factor,
    normal_damping,
    normal_force,
    normal_stiffness,
    plastic_force,
    plastic_overlap,
    plastic_stress,
    reduced_mass,
    tangential_force,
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
):
    """Contact force, torque and plastic radius demand on every particle (overwrites outputs).

    Arrays are separate arguments, not tuples: numba's parallel loops lose writes to arrays
    unpacked from a tuple argument.
    """
    n_seg = len(segments)
    for i in numba.prange(len(mass)):
        fx = 0.0
        fy = 0.0
        tq = 0.0
        demand = 0.0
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
                f_n, f_t, spring, yielded = contact_response(
                    c,
                    overlap,
                    rate,
                    slide,
                    reduced_mass(mass[i], mass[j]),
                    0.5 * (thickness[i] + thickness[j]),
                    0.5 * (concentration[i] + concentration[j]),
                    0.5 * (diameter[i] + diameter[j]),
                    springs[i, a],
                    dt,
                    c.friction_coefficient,
                )
                springs[i, a] = spring
                fx += -f_n * nx - f_t * ny
                fy += -f_n * ny + f_t * nx
                tq += ri * f_t
                demand = max(demand, 0.5 * yielded)
            for a in range(wall_counts[i]):
                f = features[i, a]
                if f < n_seg:
                    _, t = point_segment_distance(
                        xi, yi, segments[f, 0], segments[f, 1], segments[f, 2], segments[f, 3]
                    )
                    if t <= 0.0 or t >= 1.0:
                        wall_springs[i, a] = 0.0
                        continue
                    px = segments[f, 0] + t * (segments[f, 2] - segments[f, 0])
                    py = segments[f, 1] + t * (segments[f, 3] - segments[f, 1])
                else:
                    v = f - n_seg
                    if _segment_covers(xi, yi, segments, vertices, v):
                        wall_springs[i, a] = 0.0
                        continue
                    px = vertices[v, 0]
                    py = vertices[v, 1]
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
                f_n, f_t, spring, yielded = contact_response(
                    c,
                    overlap,
                    rate,
                    slide,
                    mass[i],
                    thickness[i],
                    concentration[i],
                    diameter[i],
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
def contact_forces(state, lists, segments, vertices, c, dt, work):
    """Step 2 for every particle: :func:`accumulate_contact_forces` on the model's tuples."""
    force, torque, shrink = work
    accumulate_contact_forces(*state, *lists, segments, vertices, c, dt, force, torque, shrink)


REBUILD_OK = 0
REBUILD_OVERFLOW = 1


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
):
    """Advance ``nsteps`` steps of ``dt`` in compiled code from time ``time`` (s).

    Returns (steps done, status, rebuilds, longest partner row, longest wall row); status is
    REBUILD_OVERFLOW when a row outgrew its capacity, after which the caller grows the rows and
    calls again for the remaining steps.
    """
    force, torque, shrink = work
    position, diameter, active = state[0], state[4], state[7]
    rebuilds = 0
    moved = 0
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
        contact_forces(state, lists, segments, vertices, c, dt, work)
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
    if moved > 0:
        done, longest, longest_wall = rebuild_lists(
            method, position, diameter, active, skin, segments, vertices, lists, scratch, reference
        )
        if not done:
            return nsteps, REBUILD_OVERFLOW, rebuilds, longest, longest_wall
        rebuilds += 1
    return nsteps, REBUILD_OK, rebuilds, 0, 0


def work_arrays(n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Scratch arrays for force (n, 2), torque (n,) and plastic demand (n,)."""
    return np.zeros((n, 2)), np.zeros(n), np.zeros(n)

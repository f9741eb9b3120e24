"""Diagnostics of a model's state: contact forces, stress tensors, drag stress. Units: SI.

These are for analysis, not for the time step: they run in compiled code but recompute what
they need from the state and the tangential springs without changing either.
"""

from __future__ import annotations

import math

import numpy as np

from floedem._jit import kernel
from floedem.integrate import contact_facets, contact_response, pair_cell_edge
from floedem.model import Model
from floedem.parameters import LENGTH_CELL
from floedem.physics.contact import contact_length, reduced_mass


@kernel
def _pair_forces(
    position,
    velocity,
    spin,
    mass,
    diameter,
    concentration,
    thickness,
    active,
    width,
    facet,
    lists,
    segments,
    vertices,
    c,
):
    partners, counts, springs, features, wall_counts = (
        lists[0],
        lists[1],
        lists[2],
        lists[3],
        lists[4],
    )
    n = len(mass)
    total = 0
    for i in range(n):
        total += counts[i]
    out_i = np.empty(total, dtype=np.int64)
    out_j = np.empty(total, dtype=np.int64)
    out_f = np.empty((total, 2))
    k = 0
    for i in range(n):
        if not active[i]:
            continue
        ri = 0.5 * diameter[i]
        for a in range(counts[i]):
            j = partners[i, a]
            if j <= i or not active[j]:
                continue
            dx = position[j, 0] - position[i, 0]
            dy = position[j, 1] - position[i, 1]
            dist = math.sqrt(dx * dx + dy * dy)
            rj = 0.5 * diameter[j]
            overlap = ri + rj - dist
            if overlap <= 0.0 or dist == 0.0:
                continue
            nx = dx / dist
            ny = dy / dist
            dvx = velocity[i, 0] - velocity[j, 0]
            dvy = velocity[i, 1] - velocity[j, 1]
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
            f_n, f_t, _, _ = contact_response(
                c,
                overlap,
                dvx * nx + dvy * ny,
                -dvx * ny + dvy * nx + (spin[i] * ri + spin[j] * rj),
                reduced_mass(mass[i], mass[j]),
                0.5 * (thickness[i] + thickness[j]),
                0.5 * (concentration[i] + concentration[j]),
                length,
                springs[i, a],
                0.0,
                c.friction_coefficient,
            )
            out_i[k] = i
            out_j[k] = j
            out_f[k, 0] = -f_n * nx - f_t * ny
            out_f[k, 1] = -f_n * ny + f_t * nx
            k += 1
    return out_i[:k], out_j[:k], out_f[:k]


def _facets(model: Model) -> np.ndarray:
    """Each particle's facet length (m) where the contact length is read from facets."""
    facet = np.zeros(model.state.size)
    contact_facets(
        model.state_arrays(),
        model.contacts.lists,
        model.segments,
        model.vertices,
        model.constants,
        facet,
    )
    return facet


def pair_forces(model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Touching pairs (i < j) and the contact force on i from j (N), shape (k, 2)."""
    return _pair_forces(
        *model.state_arrays(),
        _facets(model),
        model.contacts.lists,
        model.segments,
        model.vertices,
        model.constants,
    )


def contact_stress(model: Model, inside: np.ndarray, area: float) -> np.ndarray:
    """Mean contact stress tensor (N/m, force per unit width) over a region, Love-Weber form.

    sigma_ab = -(1/area) sum_c f_a l_b over contacts whose two particles are both ``inside``
    (a boolean mask), with f the force on i from j and l = x_j - x_i the branch vector;
    compression is positive. In 2D it is a force per unit length (N/m), the vertically
    integrated stress of the ice cover.
    """
    i, j, f = pair_forces(model)
    keep = inside[i] & inside[j]
    branch = model.state.position[j[keep]] - model.state.position[i[keep]]
    return -np.einsum("ka,kb->ab", f[keep], branch) / area


def drag_force(model: Model, time: float = 0.0) -> np.ndarray:
    """Air plus water drag on each particle at its current velocity (N), shape (n, 2), Eq. (1)."""
    s = model.state
    c = model.constants
    wind = model.wind.sample(*s.position.T, time)
    current = model.current.sample(*s.position.T, time)
    area = 0.25 * math.pi * s.diameter**2
    if c.drag_on_floes:
        area = area * s.concentration
    rel_a = wind - s.velocity
    rel_w = current - s.velocity
    out = (c.air_drag * np.hypot(*rel_a.T) * area)[:, None] * rel_a
    out += (c.water_drag * np.hypot(*rel_w.T) * area)[:, None] * rel_w
    out[~s.active] = 0.0
    return out

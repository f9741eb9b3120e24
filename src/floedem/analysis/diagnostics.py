"""Diagnostics of a model's state: contact forces, stress tensors, drag stress. Units: SI.

These are for analysis, not for the time step: they run in compiled code but recompute what
they need from the state and the tangential springs without changing either.
"""

from __future__ import annotations

import numpy as np

from floedem._jit import kernel
from floedem.integrate import contact_facets
from floedem.model import Model
from floedem.physics.momentum import drag_area, drag_rate
from floedem.physics.pairs import pair_contact, wall_contact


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
    total = 0
    for i in range(len(mass)):
        total += counts[i]
    out_i = np.empty(total, dtype=np.int64)
    out_j = np.empty(total, dtype=np.int64)
    out_f = np.empty((total, 2))
    k = 0
    for i in range(len(mass)):
        if not active[i]:
            continue
        for a in range(counts[i]):
            if partners[i, a] <= i:
                continue
            touching, nx, ny, f_n, f_t, _, _ = pair_contact(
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
                0.0,
            )
            if not touching:
                continue
            out_i[k] = i
            out_j[k] = partners[i, a]
            out_f[k, 0] = -f_n * nx - f_t * ny
            out_f[k, 1] = -f_n * ny + f_t * nx
            k += 1
    return out_i[:k], out_j[:k], out_f[:k]


@kernel
def _wall_forces(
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
    partners, counts, features, wall_counts, wall_springs = (
        lists[0],
        lists[1],
        lists[3],
        lists[4],
        lists[5],
    )
    total = 0
    for i in range(len(mass)):
        total += wall_counts[i]
    out_i = np.empty(total, dtype=np.int64)
    out_w = np.empty(total, dtype=np.int64)
    out_f = np.empty((total, 2))
    k = 0
    for i in range(len(mass)):
        if not active[i]:
            continue
        for a in range(wall_counts[i]):
            touching, nx, ny, f_n, f_t, _, _ = wall_contact(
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
                0.0,
            )
            if not touching:
                continue
            out_i[k] = i
            out_w[k] = features[i, a]
            out_f[k, 0] = -f_n * nx - f_t * ny
            out_f[k, 1] = -f_n * ny + f_t * nx
            k += 1
    return out_i[:k], out_w[:k], out_f[:k]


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


def _contact_arguments(model: Model) -> tuple:
    return (
        *model.state_arrays(),
        _facets(model),
        model.contacts.lists,
        model.segments,
        model.vertices,
        model.constants,
    )


def pair_forces(model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Touching pairs (i < j) and the contact force on i from j (N), shape (k, 2); the same
    kernel as the time step's (:func:`floedem.physics.pairs.pair_contact`)."""
    return _pair_forces(*_contact_arguments(model))


def wall_forces(model: Model) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Particles touching a wall, the wall feature (a segment, or a vertex numbered after the
    segments) and the force on the particle (N), shape (k, 2); the step's kernel
    (:func:`floedem.physics.pairs.wall_contact`)."""
    return _wall_forces(*_contact_arguments(model))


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


@kernel
def _drag_forces(
    on_floes, air_drag, water_drag, diameter, concentration, active, velocity, wind, current
):
    out = np.zeros((len(diameter), 2))
    for i in range(len(diameter)):
        if not active[i]:
            continue
        area = drag_area(on_floes, diameter[i], concentration[i])
        au = wind[i, 0] - velocity[i, 0]
        av = wind[i, 1] - velocity[i, 1]
        wu = current[i, 0] - velocity[i, 0]
        wv = current[i, 1] - velocity[i, 1]
        rate_a = drag_rate(air_drag, area, au, av)
        rate_w = drag_rate(water_drag, area, wu, wv)
        out[i, 0] = rate_a * au + rate_w * wu
        out[i, 1] = rate_a * av + rate_w * wv
    return out


def drag_force(model: Model, time: float = 0.0) -> np.ndarray:
    """Air plus water drag on each particle at its current velocity (N), shape (n, 2), Eq. (1);
    the step's kernels (:mod:`floedem.physics.momentum`)."""
    s = model.state
    c = model.constants
    return _drag_forces(
        c.drag_on_floes,
        c.air_drag,
        c.water_drag,
        s.diameter,
        s.concentration,
        s.active,
        s.velocity,
        np.ascontiguousarray(model.forcing.velocity("wind", s.position, time), dtype=float),
        np.ascontiguousarray(model.forcing.velocity("current", s.position, time), dtype=float),
    )

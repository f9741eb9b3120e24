"""The diagnostics and the time step share one pair and one wall kernel: their forces agree."""

from __future__ import annotations

import numpy as np
import pytest

from floedem import Model, ParticleState, UniformField, Walls
from floedem.analysis.diagnostics import drag_force, pair_forces, wall_forces
from floedem.parameters import PlasticityParameters

from ..conftest import parameters


def _pressed_pack(rng, contact_length: str | None = None) -> Model:
    """A jittered pack of unequal, spinning, moving disks squeezed into a box: pairs and walls,
    yielding contacts, and tangential springs loaded (the same on both sides of a pair)."""
    xy = np.stack(np.meshgrid(np.arange(8.0), np.arange(5.0)), -1).reshape(-1, 2) * 990.0
    xy += rng.uniform(-2.0, 2.0, xy.shape) + 500.0
    n = len(xy)
    state = ParticleState.from_floes(xy, rng.uniform(985.0, 1005.0, n), 1.0, 0.4)
    state.velocity[:] = rng.normal(0.0, 0.05, (n, 2))
    state.angular_velocity[:] = rng.normal(0.0, 1e-4, n)
    p = parameters(plastic=True, water_drag=0.0045, air_drag=0.0015)
    if contact_length:
        p = p.model_copy(update={"plasticity": PlasticityParameters(contact_length=contact_length)})
    walls = Walls().add_polygon([(5, 5), (7925, 5), (7925, 4955), (5, 4955), (5, 5)])
    model = Model(state, p, walls=walls, wind=UniformField(10.0, 3.0))
    partners, counts, springs, _, wall_counts, wall_springs = model.contacts.lists
    for i in range(n):
        for a in range(counts[i]):
            j = partners[i, a]
            if j > i:
                b = list(partners[j, : counts[j]]).index(i)
                springs[i, a] = springs[j, b] = rng.normal(0.0, 0.01)
        wall_springs[i, : wall_counts[i]] = rng.normal(0.0, 0.01, wall_counts[i])
    return model


@pytest.mark.parametrize("contact_length", [None, "mean-diameter", "facet", "cell"])
def test_pair_and_wall_forces_sum_to_the_steps_contact_forces(rng, contact_length) -> None:
    model = _pressed_pack(rng, contact_length)
    force, _, demand = model.contact_forces()
    i, j, f = pair_forces(model)
    k, _, g = wall_forces(model)
    assert len(i) > 40 and len(k) > 10 and np.count_nonzero(demand) > 5  # all kinds present
    summed = np.zeros_like(force)
    np.add.at(summed, i, f)
    np.add.at(summed, j, -f)
    np.add.at(summed, k, g)
    scale = np.abs(force).max()
    np.testing.assert_allclose(summed, force, rtol=0, atol=1e-12 * scale)
    assert model.contact_count() == len(i)


def test_drag_force_is_the_quadratic_law(rng) -> None:
    """rho C A |V - v| (V - v) for air and water, with A the disk (Eq. 1), computed here."""
    model = _pressed_pack(rng)
    s = model.state
    got = drag_force(model)
    area = np.pi * s.diameter**2 / 4
    rel_a = np.array([10.0, 3.0]) - s.velocity
    rel_w = -s.velocity
    expected = (1.3 * 0.0015 * area * np.hypot(*rel_a.T))[:, None] * rel_a
    expected += (1017.0 * 0.0045 * area * np.hypot(*rel_w.T))[:, None] * rel_w
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_drag_force_is_what_moves_a_free_particle() -> None:
    """One short step of a lone particle: m dv/dt equals the diagnosed drag to O(dt)."""
    state = ParticleState.from_floes([[0.0, 0.0]], 1000.0, 0.9, 0.5)
    state.velocity[:] = [[0.2, -0.1]]
    p = parameters(air_drag=0.0015, water_drag=0.0045)
    model = Model(state, p, wind=UniformField(12.0, 5.0), current=UniformField(0.1, 0.3))
    before = model.state.velocity.copy()
    drag = drag_force(model)
    dt = 1e-3
    model.step(1, dt, 0.0)
    accel = (model.state.velocity - before) / dt * model.state.mass[:, None]
    np.testing.assert_allclose(accel, drag, rtol=1e-4)


def test_facets_count_the_contacts_the_step_touches(rng) -> None:
    """The facet of each particle is that of the n contacts the step's own pair and wall
    kernels find touching (diagnostics' pair_forces and wall_forces), Sec. 2.3."""
    from floedem.integrate import particle_facets
    from floedem.physics.contact import facet_length

    model = _pressed_pack(rng, "facet")
    s = model.state
    partners, counts, _, features, wall_counts, _ = model.contacts.lists
    facet = np.full(s.size, np.nan)
    particle_facets(
        s.position,
        s.velocity,
        s.angular_velocity,
        s.diameter,
        s.active,
        s.width,
        partners,
        counts,
        features,
        wall_counts,
        model.segments,
        model.vertices,
        facet,
    )
    i, j, _ = pair_forces(model)
    k, _, _ = wall_forces(model)
    touching = np.bincount(np.concatenate([i, j, k]), minlength=s.size)
    assert touching.max() > 2 and touching.min() <= 2  # open-sided and surrounded particles
    expected = [facet_length(s.width[p], s.diameter[p], int(touching[p])) for p in range(s.size)]
    np.testing.assert_array_equal(facet, expected)

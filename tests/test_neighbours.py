"""Cell list against the direct O(N^2) search (the test oracle)."""

from __future__ import annotations

import numpy as np

from floedem import Model, ParticleState, UniformField, Walls


def random_pack(rng: np.random.Generator, n: int = 600) -> ParticleState:
    """Polydisperse, overlapping disks in a box; some already shrunk (N raised, mass kept)."""
    box = 15e3
    pos = rng.uniform(500.0, box - 500.0, (n, 2))
    diameter = rng.uniform(300.0, 1000.0, n)
    state = ParticleState.from_floes(pos, diameter, 0.8, 0.2)
    shrunk = rng.random(n) < 0.3
    state.diameter[shrunk] *= 0.9
    state.concentration[shrunk] = 0.8 / 0.81
    state.velocity[:] = rng.normal(0.0, 0.3, (n, 2))
    return state


def rows(model: Model) -> list[list[int]]:
    c = model.contacts
    return [list(c.partners[i, : c.counts[i]]) for i in range(model.state.size)]


def test_same_partners_and_forces(rng: np.random.Generator) -> None:
    state = random_pack(rng)
    walls = Walls.box(0.0, 0.0, 15e3, 15e3)
    cells = Model(state.copy(), walls=walls, search="cells")
    direct = Model(state.copy(), walls=walls, search="direct")
    assert rows(cells) == rows(direct)
    assert sum(len(r) for r in rows(cells)) > 1000
    f_cells = cells.contact_forces()
    f_direct = direct.contact_forces()
    for a, b in zip(f_cells, f_direct, strict=True):
        assert np.array_equal(a, b)
    assert np.abs(f_cells[0]).max() > 0


def test_same_trajectories_through_shrinking(rng: np.random.Generator) -> None:
    """Step both for a while under wind against the box walls: identical to the last bit."""
    state = random_pack(rng, 400)
    walls = Walls.box(0.0, 0.0, 15e3, 15e3)
    kwargs = {"walls": walls, "wind": UniformField(10.0, 3.0)}
    cells = Model(state.copy(), search="cells", **kwargs)
    direct = Model(state.copy(), search="direct", **kwargs)
    dt = cells.time_step_limits().automatic
    for _ in range(10):
        cells.step(200, dt)
        direct.step(200, dt)
    assert cells.contacts.rebuilds > 2
    assert (cells.state.diameter < state.diameter).sum() > 50
    for name in ("position", "velocity", "diameter", "concentration", "thickness"):
        assert np.array_equal(getattr(cells.state, name), getattr(direct.state, name)), name
    assert rows(cells) == rows(direct)
    assert np.array_equal(cells.contacts.springs, direct.contacts.springs)


def test_rows_hold_every_pair_within_reach(rng: np.random.Generator) -> None:
    """Every pair closer than (D_i + D_j)/2 + skin is listed, in both rows, and no other."""
    state = random_pack(rng, 300)
    model = Model(state)
    skin = model.contacts.skin
    d = np.hypot(*(state.position[:, None, :] - state.position[None, :, :]).transpose(2, 0, 1))
    reach = 0.5 * (state.diameter[:, None] + state.diameter[None, :]) + skin
    expected = (d < reach) & ~np.eye(state.size, dtype=bool)
    listed = np.zeros_like(expected)
    for i, row in enumerate(rows(model)):
        listed[i, row] = True
    assert np.array_equal(listed, expected)


def test_row_capacity_grows(rng: np.random.Generator) -> None:
    """A crowded pack overflows the initial rows; they grow and nothing is lost."""
    pos = rng.uniform(0.0, 3000.0, (400, 2))
    state = ParticleState.from_floes(pos, 1000.0, 0.8, 0.2)
    model = Model(state)
    assert model.contacts.partners.shape[1] >= model.contacts.counts.max()
    assert model.contacts.counts.max() > 12


def test_left_particles_are_ignored() -> None:
    state = ParticleState.from_floes([[0.0, 0.0], [900.0, 0.0]], 1000.0, 0.8, 0.2)
    state.active[1] = False
    force, _, _ = Model(state).contact_forces()
    assert np.all(force == 0)

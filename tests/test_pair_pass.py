"""Each touching pair computed once (a pair pass, then a gather) gives the bits of each particle
computing its whole row (both sides of every pair), wherever the step is hardest: unequal
sizes, walls, ridging and merging, every contact length, a buffer that outgrows itself."""

from __future__ import annotations

import math

import numpy as np
import pytest

from floedem import (
    Model,
    ModelParameters,
    ParticleState,
    PlasticityParameters,
    UniformField,
    Walls,
    neighbours,
)
from floedem.integrate import PAIR_OVERFLOW, accumulate_contact_forces_by_rows, contact_facets
from floedem.neighbours import index_pairs
from floedem.parameters import ContactParameters
from floedem.setup.initial_ice import lattice_positions

FIELDS = ("position", "velocity", "angular_velocity", "mass", "diameter", "concentration",
          "thickness", "active")  # fmt: skip


def _jam(length: str, pair_pass_from: float, seed: int = 7, spread: float = 1.0) -> Model:
    """A pressed polydisperse pack blown against the sloping far wall of its basin: a hexagonal
    lattice of 1 km spacing, diameters 1-1.015 km (most pairs touch), every seventh 1.06 km
    (its neighbours yield), and 400 m particles in some of the lattice's gaps (crushed into
    their large neighbours under the width reading); ridging and spinning. ``spread`` > 1
    spaces the particles apart (the rows then gain pairs as the pack closes up)."""
    rng = np.random.default_rng(seed)
    pos = lattice_positions(0, 12e3, 0, 8e3, 1000.0, "hexagonal", jitter=0.0, seed=seed)
    diameter = rng.uniform(1000.0, 1015.0, len(pos))
    diameter[::7] = 1060.0
    gaps = pos[:-1:9] + np.array([500.0, 1000.0 / (2.0 * math.sqrt(3.0))])
    pos = spread * np.vstack([pos, gaps])
    diameter = np.concatenate([diameter, np.full(len(gaps), 400.0)])
    n = len(pos)
    state = ParticleState.from_floes(pos, diameter, rng.uniform(0.6, 1.0, n), 0.3)
    right = pos[:, 0].max() + 500.0
    walls = Walls().add_polygon([(-700.0, -700.0), (right + 200.0, -700.0),
                                 (right - 300.0, 8.7e3), (-700.0, 8.7e3)])  # fmt: skip
    parameters = ModelParameters(
        plasticity=PlasticityParameters(contact_length=length),
        contact=ContactParameters(rotation=True),
    )
    model = Model(state, parameters, walls=walls, wind=UniformField(25.0, 4.0))
    model.pair_pass_from = pair_pass_from
    return model


def _run(
    length: str, pair_pass_from: float, batches: int = 4, steps: int = 4000, spread: float = 1.0
) -> Model:
    """Four batches of 4,000 steps: the pack drifts into the wall and jams there."""
    model = _jam(length, pair_pass_from, spread=spread)
    dt = model.time_step_limits().automatic
    for k in range(batches):
        model.step(steps, dt, k * steps * dt)
    return model


@pytest.mark.parametrize("length", ["width", "cell", "facet", "mean-diameter"])
def test_the_pair_pass_gives_the_bits_of_whole_rows(length: str) -> None:
    pairs, rows = _run(length, 0.0), _run(length, math.inf)
    # the step was exercised where it is hardest: touching pairs, ridging, walls, merging
    assert pairs.contact_count() > 0.5 * np.count_nonzero(pairs.state.active)
    assert (pairs.state.diameter < _jam(length, 0.0).state.diameter).any()
    assert pairs.contacts.rebuilds > 1
    for name in FIELDS:
        assert np.array_equal(getattr(pairs.state, name), getattr(rows.state, name)), name
    for a, b in zip(pairs.contacts.lists, rows.contacts.lists, strict=True):
        assert np.array_equal(a, b)  # rows, wall rows and both copies of every spring


def test_merging_and_the_spring_copies_under_the_pair_pass() -> None:
    """The width reading merges crushed particles; both copies of a live spring agree."""
    model = _run("width", 0.0)
    start = _jam("width", 0.0).state
    assert np.count_nonzero(~model.state.active) > 0  # some were crushed into partners
    assert math.isclose(model.state.mass.sum(), start.mass.sum(), rel_tol=1e-12)
    partners, counts, springs = model.contacts.lists[:3]
    live = 0
    for i in range(model.state.size):
        for a in range(counts[i]):
            j = partners[i, a]
            b = int(np.flatnonzero(partners[j, : counts[j]] == i)[0])
            assert springs[i, a] == springs[j, b]
            live += springs[i, a] != 0.0
    assert live > 0


def test_pairs_are_numbered_once_and_found_from_both_sides() -> None:
    model = _jam("width", 0.0)
    partners, counts = model.contacts.lists[:2]
    ids = np.full(partners.shape, -7, dtype=partners.dtype)
    total = index_pairs(partners, counts, ids, np.zeros(len(counts), dtype=np.int64))
    seen = {}
    for i in range(len(counts)):
        for a in range(counts[i]):
            key = (min(i, partners[i, a]), max(i, partners[i, a]))
            seen.setdefault(key, set()).add(int(ids[i, a]))
    assert total == len(seen) > 0
    assert all(len(v) == 1 for v in seen.values())  # one number per pair, on both sides
    assert sorted(next(iter(v)) for v in seen.values()) == list(range(total))


def test_a_partner_whose_row_lacks_the_particle_is_computed_from_its_side() -> None:
    """Rows edited by hand so that j holds i but i does not hold j: -1, and the gather
    computes that contact itself, as whole rows do."""
    state = ParticleState.from_floes(np.array([[0.0, 0.0], [900.0, 0.0], [0.0, 950.0]]),
                                     1000.0, 0.9, 0.5)  # fmt: skip
    model = Model(state)
    partners, counts = model.contacts.lists[:2]
    row = [int(j) for j in partners[0, : counts[0]] if j != 1]
    partners[0, : len(row)] = row
    counts[0] = len(row)
    model.contacts.index()
    assert (model.contacts.pair_ids[1, : counts[1]] == -1).sum() == 1
    force, _, demand = model.contact_forces()
    work = tuple(a.copy() for a in model._work)
    lists = tuple(a.copy() for a in model.contacts.lists)
    contact_facets(model.state_arrays(), lists, model.segments, model.vertices,
                   model.constants, work[4])  # fmt: skip
    accumulate_contact_forces_by_rows(*model.state_arrays(), *lists, model.segments,
                                      model.vertices, model.constants, 0.0, *work)  # fmt: skip
    assert np.array_equal(force, work[0]) and np.array_equal(demand, work[2])
    assert force[1, 0] > 0.0 and force[0, 0] == 0.0  # only 1 feels the overlap with 0


def test_a_pair_buffer_that_overflows_in_a_batch_grows_and_the_bits_stay(monkeypatch) -> None:
    """With no headroom, a rebuild inside a batch that finds more pairs stops the batch
    (PAIR_OVERFLOW); the model grows the buffer and goes on, to the same bits."""
    monkeypatch.setattr(neighbours, "PAIR_HEADROOM", 0.0)
    statuses = []
    original = Model._run_steps_now

    def run_steps_now(self, *args):
        result = original(self, *args)
        statuses.append(result[1])
        return result

    monkeypatch.setattr(Model, "_run_steps_now", run_steps_now)
    tight = _run("width", 0.0, spread=1.3)
    monkeypatch.undo()
    roomy = _run("width", 0.0, spread=1.3)
    assert statuses.count(PAIR_OVERFLOW) > 0
    for name in FIELDS:
        assert np.array_equal(getattr(tight.state, name), getattr(roomy.state, name)), name
    for x, y in zip(tight.contacts.lists, roomy.contacts.lists, strict=True):
        assert np.array_equal(x, y)


def test_the_pass_is_chosen_by_how_many_pairs_touch() -> None:
    pos = lattice_positions(0, 10e3, 0, 5e3, 1000.0)
    apart = Model(ParticleState.from_floes(pos, 900.0, 0.9, 0.3))
    together = Model(ParticleState.from_floes(pos, 1050.0, 0.9, 0.3))
    assert not apart.pair_pass() and together.pair_pass()
    together.pair_pass_from = math.inf
    apart.pair_pass_from = 0.0
    assert apart.pair_pass() and not together.pair_pass()

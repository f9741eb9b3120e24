"""Binned wall search against the brute-force search over every segment and vertex."""

from __future__ import annotations

import numpy as np

from floedem import Walls
from floedem.neighbours import wall_features_by_direct_search, wall_features_near

SEGMENTS = 3000
SKIN = 100.0
CAPACITY = 64


def jagged_coast(rng: np.random.Generator) -> Walls:
    """A jagged ring coast (radius 30 km +- 1.5 km) with jagged islands inside: ~3000 segments."""
    walls = Walls()
    theta = np.linspace(0.0, 2 * np.pi, SEGMENTS - 200, endpoint=False)
    r = 30e3 + rng.uniform(-1.5e3, 1.5e3, theta.size)
    walls.add_polygon(np.column_stack([r * np.cos(theta), r * np.sin(theta)]))
    for cx, cy in [(-10e3, 5e3), (8e3, -6e3), (5e3, 12e3), (-4e3, -15e3)]:
        phi = np.linspace(0.0, 2 * np.pi, 50, endpoint=False)
        rho = 2e3 + rng.uniform(-600.0, 600.0, phi.size)
        walls.add_polygon(np.column_stack([cx + rho * np.cos(phi), cy + rho * np.sin(phi)]))
    return walls


def rows(search, position, diameter, active, walls: Walls) -> tuple[list[list[int]], int]:
    n = len(diameter)
    features = np.full((n, CAPACITY), -1, dtype=np.int64)
    counts = np.zeros(n, dtype=np.int64)
    longest = search(
        position, diameter, active, SKIN, walls.segments, walls.vertices(), features, counts
    )
    return [list(features[i, : counts[i]]) for i in range(n)], longest


def test_binned_rows_equal_brute_force(rng: np.random.Generator) -> None:
    walls = jagged_coast(rng)
    assert walls.count >= SEGMENTS
    n = 6000
    position = rng.uniform(-36e3, 36e3, (n, 2))  # some well outside the coast's box
    position[:200] = rng.uniform(-31e3, 31e3, (200, 2))
    diameter = rng.uniform(300.0, 1000.0, n)
    active = rng.random(n) > 0.1
    binned, longest_binned = rows(wall_features_near, position, diameter, active, walls)
    direct, longest_direct = rows(wall_features_by_direct_search, position, diameter, active, walls)
    assert longest_binned == longest_direct <= CAPACITY
    assert binned == direct
    touching = sum(1 for r in direct if r)
    assert touching > 300  # the test sees many particles near the coast, not only empty rows
    assert not any(binned[i] for i in np.flatnonzero(~active))


def test_particle_far_outside_the_walls_has_no_row() -> None:
    walls = Walls.box(0.0, 0.0, 1e4, 1e4)
    position = np.array([[-5e3, 5e3], [5e3, 5e3], [1e4 + 400.0, 5e3], [5e5, -5e5]])
    diameter = np.full(4, 1000.0)
    binned, _ = rows(wall_features_near, position, diameter, np.ones(4, bool), walls)
    direct, _ = rows(wall_features_by_direct_search, position, diameter, np.ones(4, bool), walls)
    assert binned == direct
    assert [len(r) for r in binned] == [0, 0, 1, 0]


def test_no_walls_gives_empty_rows() -> None:
    position = np.zeros((3, 2))
    binned, longest = rows(wall_features_near, position, np.ones(3), np.ones(3, bool), Walls())
    assert longest == 0 and binned == [[], [], []]

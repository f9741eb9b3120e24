"""Walls: segments and vertices are felt once each, with the contact law of Eqs. (2)-(8)."""

from __future__ import annotations

import numpy as np
import pytest

from floedem import Model, ParticleState, Walls

from .conftest import parameters

K = 1.0e7 * 0.2  # K_n = E h at N = N_max = 1


def force_on(x: float, y: float, walls: Walls) -> np.ndarray:
    state = ParticleState.from_floes([[x, y]], 1000.0, 1.0, 0.2)
    return Model(state, parameters(), walls=walls).contact_forces()[0][0]


@pytest.mark.parametrize("x", [-3.0, 0.0, 2.0, 6.0])
def test_joint_of_collinear_segments_is_felt_once(x: float) -> None:
    joined = Walls().add_polyline([(-1e4, 0.0), (0.0, 0.0), (1e4, 0.0)])
    whole = Walls().add_polyline([(-1e4, 0.0), (1e4, 0.0)])
    np.testing.assert_allclose(force_on(x, 499.0, joined), force_on(x, 499.0, whole), atol=1e-6)
    np.testing.assert_allclose(force_on(x, 499.0, whole), [0.0, K * 1.0], atol=1e-6)


def test_convex_corner_is_one_vertex_contact() -> None:
    walls = Walls.box(0.0, 0.0, 1e4, 1e4)
    f = force_on(-300.0, -300.0, walls)
    overlap = 500.0 - np.hypot(300.0, 300.0)
    np.testing.assert_allclose(f, -K * overlap / np.sqrt(2) * np.ones(2))


def test_concave_corner_is_two_segment_contacts() -> None:
    walls = Walls.box(0.0, 0.0, 1e4, 1e4)
    f = force_on(499.0, 498.0, walls)
    np.testing.assert_allclose(f, [K * 1.0, K * 2.0])


def test_vertex_table_names_the_segments_meeting_there() -> None:
    walls = Walls().add_polyline([(0.0, 0.0), (1.0, 0.0), (1.0, 1.0)])
    v = walls.vertices()
    assert v.shape == (3, 6)
    corner = v[np.all(v[:, :2] == [1.0, 0.0], axis=1)][0]
    assert sorted(corner[2:4]) == [0.0, 1.0] and np.all(corner[4:] == -1)

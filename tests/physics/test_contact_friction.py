"""Mohr-Coulomb friction at a wall, Eq. (8): stick below mu F_n, slide above."""

from __future__ import annotations

import numpy as np
import pytest

from floedem import Model, ParticleState, SurfaceTilt, Walls

from ..conftest import parameters

G = 9.81
MU = 0.5


def pressed_particle(pull_ratio: float):
    """A particle pushed onto the wall y = 0 and pulled along it, rotation locked."""
    state = ParticleState.from_floes([[0.0, 500.0]], 1000.0, 0.8, 0.2)
    press = 1.0e-5
    pull = pull_ratio * MU * press
    walls = Walls().add_polyline([(-1.0e6, 0.0), (1.0e6, 0.0)])
    model = Model(
        state,
        parameters(friction_coefficient=MU, rotation=False),
        walls=walls,
        tilt=SurfaceTilt("gradient", (-pull / G, press / G)),
    )
    return model, press, pull


def track(model: Model, batches: int = 200, steps: int = 100) -> np.ndarray:
    x = []
    for _ in range(batches):
        model.step(steps, 2.0)
        x.append(model.state.position[0, 0])
    return np.array(x)


@pytest.mark.parametrize("ratio", [0.5, 0.9])
def test_sticks_below_coulomb_limit(ratio: float) -> None:
    model, _, pull = pressed_particle(ratio)
    k_s = 1.0e7 * 0.2 * 0.8**15  # K_s = K_n of the wall contact
    x = track(model)
    late = x[len(x) // 4 :]
    # held by the tangential spring: it oscillates about a fixed point, no net drift
    static = model.state.mass[0] * pull / k_s
    assert np.ptp(late) <= 2.0 * static * 1.01
    assert abs(late[: len(late) // 2].mean() - late[len(late) // 2 :].mean()) < 0.1 * static


@pytest.mark.parametrize("ratio", [1.2, 2.0])
def test_slides_above_coulomb_limit(ratio: float) -> None:
    model, press, pull = pressed_particle(ratio)
    s = model.state
    model.step(5000, 2.0)
    u0, t0 = s.velocity[0, 0], 10000.0
    model.step(10000, 2.0)
    acceleration = (s.velocity[0, 0] - u0) / (30000.0 - t0)
    assert acceleration == pytest.approx(pull - MU * press, rel=0.01)


@pytest.mark.parametrize("ratio, sticks", [(0.8, True), (1.2, False)])
def test_squeezed_between_walls_with_rotation(ratio: float, sticks: bool) -> None:
    """Free to spin but squeezed between two walls, the disk cannot roll: it sticks or slides."""
    overlap = 0.5
    state = ParticleState.from_floes([[0.0, 500.0]], 1000.0, 0.8, 0.2)
    walls = Walls().add_polyline([(-1.0e6, overlap), (1.0e6, overlap)])
    walls.add_polyline([(-1.0e6, 1000.0 - overlap), (1.0e6, 1000.0 - overlap)])
    k_n = 1.0e7 * 0.2 * 0.8**15
    limit = 2 * MU * k_n * overlap
    pull = ratio * limit / state.mass[0]
    model = Model(
        state,
        parameters(friction_coefficient=MU),
        walls=walls,
        tilt=SurfaceTilt("gradient", (-pull / G, 0.0)),
    )
    if sticks:
        x = track(model)[50:]
        static = ratio * limit / (2 * k_n)
        assert np.ptp(x) <= 2.0 * static * 1.01
        assert abs(x[: len(x) // 2].mean() - x[len(x) // 2 :].mean()) < 0.1 * static
    else:
        model.step(5000, 2.0)
        u0 = state.velocity[0, 0]
        model.step(10000, 2.0)
        acceleration = (state.velocity[0, 0] - u0) / 20000.0
        assert acceleration == pytest.approx(pull - limit / state.mass[0], rel=0.01)
    assert abs(state.angular_velocity[0]) < 1e-9

"""Results do not depend on the number of threads (the force loop is a gather)."""

from __future__ import annotations

import numba
import numpy as np
import pytest

from floedem import Model, ParticleState, UniformField, Walls
from floedem.scenarios.common import lattice_positions


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_bitwise_identical_on_one_and_two_threads() -> None:
    pos = lattice_positions(0, 20e3, 0, 10e3, 1000.0, "hexagonal", jitter=20.0, seed=3)
    results = []
    for threads in (1, 2):
        numba.set_num_threads(threads)
        state = ParticleState.from_floes(pos, 1000.0, 0.8, 0.2)
        model = Model(
            state, walls=Walls.box(-10.0, -10.0, 25e3, 10e3), wind=UniformField(10.0, 1.0)
        )
        model.step(3000, model.time_step_limits().automatic)
        results.append(state)
    numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
    one, two = results
    assert (one.diameter < 1000.0).any()  # contacts yielded: the whole law was exercised
    for name in ("position", "velocity", "angular_velocity", "diameter", "thickness"):
        assert np.array_equal(getattr(one, name), getattr(two, name)), name

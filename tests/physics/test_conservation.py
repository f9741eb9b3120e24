"""Conservation of momentum and mass through many collisions."""

from __future__ import annotations

import numpy as np

from floedem import Model, ModelParameters, ParticleState
from floedem.setup.initial_ice import lattice_positions


def test_momentum_conserved_to_round_off(rng: np.random.Generator) -> None:
    pos = lattice_positions(0, 20e3, 0, 20e3, 1050.0, "hexagonal")
    diameter = rng.uniform(700.0, 1000.0, len(pos))
    velocity = rng.normal(0.0, 0.5, (len(pos), 2))
    state = ParticleState.from_floes(pos, diameter, 0.9, 0.3, velocity=velocity)
    params = ModelParameters(drag={"air_drag_coefficient": 0.0, "water_drag_coefficient": 0.0})
    model = Model(state, params)
    p0 = model.momentum()
    scale = (state.mass * np.hypot(*state.velocity.T)).sum()
    mass0 = state.mass.copy()
    touching = 0
    for _ in range(20):
        model.step(250, 0.5 * model.time_step_limits().automatic)
        touching += model.contact_count()
    assert touching > 100
    assert np.all(state.diameter <= diameter)  # some shrank: plasticity was active
    assert (state.diameter < diameter).sum() > 10
    assert np.max(np.abs(model.momentum() - p0)) / scale < 1e-13
    # mass moves between particles only when a crushed particle merges into its partner
    crushed = ~state.active
    assert np.all(state.mass[crushed] == 0.0)
    assert np.all(state.mass[~crushed] >= mass0[~crushed])
    assert abs(state.mass.sum() - mass0.sum()) <= 1e-12 * mass0.sum()

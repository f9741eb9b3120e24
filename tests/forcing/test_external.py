"""The forcing record and the compiled step agree on the order of its sixteen arrays."""

from __future__ import annotations

import inspect

from floedem import Model, ParticleState, UniformField
from floedem.forcing.external import ForcingArrays
from floedem.integrate import advance_particles
from floedem.state import ParticleState as State


def test_forcing_fields_are_the_steps_arguments_in_order() -> None:
    names = list(inspect.signature(advance_particles.py_func).parameters)
    n_state = len(State.__dataclass_fields__)
    assert names[n_state : n_state + len(ForcingArrays._fields)] == list(ForcingArrays._fields)


def test_the_model_fills_every_slot() -> None:
    state = ParticleState.from_floes([[0.0, 0.0], [2000.0, 0.0]], 1000.0, 0.9, 0.5)
    model = Model(state, wind=UniformField(5.0, 1.0))
    arrays = ForcingArrays(*model._forcing_tuple(0.0))
    assert arrays.wind_kind == 1 and list(arrays.wind_p[:2]) == [5.0, 1.0]
    assert arrays.coriolis.shape == (2,)
    assert arrays.problems.ndim == 2  # one row per particle only with gridded forcing

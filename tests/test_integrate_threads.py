"""Results do not depend on the number of threads (every loop writes only its own particle's
or its own pair's values)."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

import numba
import numpy as np
import pytest

from floedem import Model, ModelParameters, ParticleState, PlasticityParameters, UniformField, Walls
from floedem.setup.initial_ice import lattice_positions


@contextlib.contextmanager
def _threads(count: int) -> Iterator[None]:
    """Run the block on ``count`` threads, then on the configured number again."""
    numba.set_num_threads(count)
    try:
        yield
    finally:
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


def _run(threads: int, plastic: bool, pair_pass_from: float = 0.0) -> Model:
    with _threads(threads):
        pos = lattice_positions(0, 20e3, 0, 10e3, 1000.0, "hexagonal", jitter=20.0, seed=3)
        state = ParticleState.from_floes(pos, 1000.0, 0.8, 0.2)
        model = Model(
            state,
            ModelParameters(plasticity=PlasticityParameters(enabled=plastic)),
            walls=Walls.box(-10.0, -10.0, 25e3, 10e3),
            wind=UniformField(10.0, 1.0),
        )
        model.single_thread_below = 0  # 200 particles: on the threads asked for, not on one
        model.pair_pass_from = pair_pass_from  # 0: each pair once; inf: whole rows
        model.step(3000, model.time_step_limits().automatic)
    return model


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
@pytest.mark.parametrize("pair_pass_from", [0.0, np.inf], ids=["pairs", "rows"])
@pytest.mark.parametrize("plastic", [True, False], ids=["plastic", "elastic"])
def test_bitwise_identical_on_one_and_two_threads(plastic: bool, pair_pass_from: float) -> None:
    one, two = _run(1, plastic, pair_pass_from), _run(2, plastic, pair_pass_from)
    if plastic:  # contacts yielded: the whole law was exercised
        assert (one.state.diameter < 1000.0).any()
    else:  # a jammed pack: live tangential springs are compared below
        assert (one.state.diameter == 1000.0).all()
        assert (one.contacts.lists[2] != 0.0).any()
    assert one.contacts.rebuilds > 1
    assert one.contacts.rebuilds == two.contacts.rebuilds
    fields = ("position", "velocity", "angular_velocity", "diameter", "concentration", "thickness")
    for name in fields:
        assert np.array_equal(getattr(one.state, name), getattr(two.state, name)), name
    for a, b in zip(one.contacts.lists, two.contacts.lists, strict=True):
        assert np.array_equal(a, b)  # partner rows, counts and the tangential springs


def _thermo_run(threads: int) -> Model:
    from floedem.forcing.atmosphere import Atmosphere
    from floedem.thermodynamics import Thermodynamics

    with _threads(threads):
        pos = lattice_positions(0, 20e3, 0, 10e3, 1000.0, jitter=20.0, seed=4)
        n = np.linspace(0.5, 1.0, len(pos))
        state = ParticleState.from_floes(pos, 1000.0, n, np.linspace(0.05, 1.5, len(pos)))
        model = Model(state, wind=UniformField(8.0, 2.0))
        air = Atmosphere(air_temperature=lambda x, y, t: 250.0 + 1e-3 * x, shortwave=20.0,
                         longwave=200.0, dew_point=247.0, snowfall=1e-5)  # fmt: skip
        thermo = Thermodynamics(air)
        thermo.start_budget(model)
        for k in range(24):
            thermo.step(model, 3600.0 * k, 3600.0)
    return model


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_thermodynamics_bitwise_identical_on_one_and_two_threads() -> None:
    one, two = _thermo_run(1), _thermo_run(2)
    for name in ("mass", "concentration", "thickness", "snow_depth", "surface_temperature"):
        assert np.array_equal(getattr(one.state, name), getattr(two.state, name)), name
    assert (one.state.concentration > np.linspace(0.5, 1.0, one.state.size) - 1e-15).all()


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_a_small_model_steps_on_one_thread_and_gets_the_same_bits() -> None:
    """Below single_thread_below active particles the step runs on one thread (the measured
    crossover); the result is bitwise that of two threads, and the thread count is restored."""
    runs = []
    with _threads(2):
        for below in (0, 10_000):
            pos = lattice_positions(0, 10e3, 0, 5e3, 1000.0, jitter=20.0, seed=5)
            model = Model(ParticleState.from_floes(pos, 1000.0, 0.9, 0.3),
                          wind=UniformField(9.0, 2.0),
                          walls=Walls.box(-10.0, -10.0, 12e3, 5e3))  # fmt: skip
            model.single_thread_below = below
            model.step(1500, model.time_step_limits().automatic)
            assert numba.get_num_threads() == 2
            runs.append(model.state)
    for name in ("position", "velocity", "angular_velocity", "diameter"):
        assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name)), name


def _bonded_run(threads: int) -> Model:
    """A bonded pack (every pair within 2% and the walls frozen) blown against a wall: bonds
    carry load, and some break in tension, shear and by ridging."""
    from floedem.refreezing import Refreezing, RefreezingSettings

    with _threads(threads):
        pos = lattice_positions(0, 20e3, 0, 10e3, 1000.0, "hexagonal", jitter=8.0, seed=5)
        state = ParticleState.from_floes(pos, 1000.0, 1.0, np.linspace(0.1, 0.6, len(pos)))
        model = Model(
            state,
            ModelParameters(bonds={"flexural_strength": 3.0e5}),
            walls=Walls.box(-10.0, -10.0, 25e3, 10e3),
            wind=UniformField(25.0, 8.0),
        )
        model.single_thread_below = 0
        Refreezing(RefreezingSettings(enabled=True, formation_gap=0.03)).bond_cover(model)
        for _ in range(6):
            model.step(500, model.time_step_limits().automatic)
            model.bonds.compact()
    return model


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs 2 threads")
def test_bonds_are_bitwise_identical_on_one_and_two_threads() -> None:
    one, two = _bonded_run(1), _bonded_run(2)
    assert one.bonds.formed > 100
    assert sum(one.bonds.broken.values()) > 0 and len(one.bonds) > 0  # some broke, some held
    assert one.bonds.broken == two.bonds.broken
    for a, b in zip(one.bonds.checkpoint_arrays().values(), two.bonds.checkpoint_arrays().values(),
                    strict=True):  # fmt: skip
        assert np.array_equal(a, b)
    for name in ("position", "velocity", "angular_velocity", "diameter", "thickness"):
        assert np.array_equal(getattr(one.state, name), getattr(two.state, name)), name

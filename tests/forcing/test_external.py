"""The forcing a model holds: arrays in the step's order, windows of its own, checks anew."""

from __future__ import annotations

import inspect

import numpy as np
import pytest

from floedem import Model, ParticleState, UniformField
from floedem.errors import InputError
from floedem.forcing.external import ForcingArrays
from floedem.forcing.fields import FieldKind
from floedem.forcing.gridded import GriddedField
from floedem.integrate import advance_particles
from floedem.state import ParticleState as State
from floedem.units import HOUR


def test_forcing_fields_are_the_steps_arguments_in_order() -> None:
    names = list(inspect.signature(advance_particles.py_func).parameters)
    model = Model(State.from_floes(np.zeros((1, 2)), 1000.0, 0.8, 0.2))
    n_state = len(model.state_arrays())  # the state arrays the step takes, then the forcing
    assert names[n_state : n_state + len(ForcingArrays._fields)] == list(ForcingArrays._fields)


def test_the_model_fills_every_slot() -> None:
    state = ParticleState.from_floes([[0.0, 0.0], [2000.0, 0.0]], 1000.0, 0.9, 0.5)
    model = Model(state, wind=UniformField(5.0, 1.0))
    model.forcing.prepare(0.0, model.state.position)
    arrays = model.forcing.arrays()
    assert isinstance(arrays, ForcingArrays)
    assert arrays.wind_kind == 1 and list(arrays.wind_p[:2]) == [5.0, 1.0]
    assert arrays.coriolis.shape == (2,)
    assert arrays.problems.ndim == 2  # one row per particle only with gridded forcing


# ------------------------------------------------------------- one field, many models --
def _drifting(field) -> Model:
    from ..conftest import parameters

    state = ParticleState.from_floes([[-20e3, 5e3], [30e3, -10e3]], 1000.0, 0.8, 0.2)
    return Model(state, parameters(water_drag=0.0045), current=field)


def test_one_gridded_field_serves_two_models_at_different_times(plane_current) -> None:
    """Two models stepping alternately at different hours through one shared field end as
    each does with a field of its own: the loaded records belong to the model."""
    path = plane_current
    shared = GriddedField.from_files(path, "current")
    early, late = _drifting(shared), _drifting(shared)
    alone_early = _drifting(GriddedField.from_files(path, "current"))
    alone_late = _drifting(GriddedField.from_files(path, "current"))
    dt = 30.0
    for k in range(40):  # early runs 0-0.33 h, late 2.2-2.53 h: different record pairs
        early.step(1, dt, k * dt)
        late.step(1, dt, 2.2 * HOUR + k * dt)
        alone_early.step(1, dt, k * dt)
        alone_late.step(1, dt, 2.2 * HOUR + k * dt)
    assert np.array_equal(early.state.velocity, alone_early.state.velocity)
    assert np.array_equal(late.state.velocity, alone_late.state.velocity)
    assert not np.array_equal(early.state.velocity, late.state.velocity)
    assert not hasattr(shared, "records")  # the field itself holds no loaded records


def test_windows_of_analytic_fields_share_no_arrays() -> None:
    a = _drifting(UniformField(0.1, 0.0)).forcing.arrays()
    b = _drifting(UniformField(0.1, 0.0)).forcing.arrays()
    for name, x in a._asdict().items():
        if isinstance(x, np.ndarray):
            assert not np.shares_memory(x, getattr(b, name)), name


def test_assigning_a_field_checks_it_anew(plane_current) -> None:
    path = plane_current
    model = _drifting(UniformField())
    with pytest.raises(InputError, match="expected a floedem Field"):
        model.wind = "strong"
    model.current = GriddedField.from_files(path, "current")
    assert model.forcing.arrays().cur_kind == int(FieldKind.GRIDDED)
    assert model.forcing.problems.shape == (2, 4)  # per-particle problems with gridded forcing


def test_peak_speed_of_a_scaled_field_counts_the_scale_once(plane_current) -> None:
    """Records are stored in m/s; a file in cm/s (scale 0.01) must not be scaled twice."""
    from floedem.safety import field_peak_speed

    path = plane_current
    model = _drifting(GriddedField.from_files(path, "current", scale=0.01))
    model.step(1, 10.0, 0.0)
    window = model.forcing.windows["current"]
    expected = float(np.hypot(window.records[..., 0], window.records[..., 1]).max())
    assert expected > 0.002  # the test file's speeds are 0.2-0.7 (x 0.01)
    got = field_peak_speed(model.current, model.forcing.samples["current"], window.records)
    assert got == pytest.approx(expected, rel=1e-12)


def test_a_wrong_number_of_coriolis_values_is_named() -> None:
    state = ParticleState.from_floes([[0.0, 0.0], [2000.0, 0.0], [4000.0, 0.0]], 1000.0, 0.9, 0.5)
    with pytest.raises(InputError, match="coriolis: 2 values for 3 particles"):
        Model(state, coriolis=np.array([1e-4, 1e-4]))


def test_current_and_ssh_on_one_grid_are_mapped_once_and_give_the_same_bits() -> None:
    """bohai-example's current and SSH come from one CMEMS file: the step maps each particle
    onto that grid once for both; the result is bitwise that of mapping it twice."""
    from floedem.config import load_config
    from floedem.forcing.fields import GRID_SHARED

    runs = []
    for shared in (True, False):
        model = load_config({"run": {"scenario": "bohai-example"}}).build().model
        assert model.forcing.windows["tilt"].p[GRID_SHARED] == 1.0
        if not shared:
            model.forcing.windows["tilt"].p[GRID_SHARED] = 0.0
        model.step(200, 1.0, 0.0)
        runs.append(model.state)
    for name in ("position", "velocity", "angular_velocity", "diameter", "thickness"):
        assert np.array_equal(getattr(runs[0], name), getattr(runs[1], name)), name
    assert np.abs(runs[0].velocity).max() > 0

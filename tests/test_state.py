"""Bad input raises an error naming the field and the allowed range."""

from __future__ import annotations

import numpy as np
import pytest

from floedem import (
    ContactParameters,
    InputError,
    Model,
    ModelParameters,
    OpenBoundary,
    ParticleState,
    SurfaceTilt,
    UniformField,
    VortexField,
    Walls,
)


def state(**overrides) -> ParticleState:
    s = ParticleState.from_floes([[0.0, 0.0], [2000.0, 0.0]], 1000.0, 0.8, 0.2)
    for name, (index, value) in overrides.items():
        getattr(s, name)[index] = value
    return s


@pytest.mark.parametrize(
    "field, value, words",
    [
        ("thickness", -0.1, ["thickness", "> 0"]),
        ("thickness", 0.0, ["thickness", "> 0"]),
        ("concentration", 1.2, ["concentration", "(0, 1.0]"]),
        ("concentration", 0.0, ["concentration", "(0, 1.0]"]),
        ("diameter", 0.0, ["diameter", "> 0"]),
        ("diameter", -5.0, ["diameter", "> 0"]),
        ("mass", -1.0, ["mass", "> 0"]),
    ],
)
def test_bad_particle_values(field: str, value: float, words: list[str]) -> None:
    s = state(**{field: (1, value)})
    with pytest.raises(InputError) as err:
        Model(s)
    for word in words:
        assert word in str(err.value)
    assert "particle 1" in str(err.value)


@pytest.mark.parametrize("field", ["position", "velocity", "thickness", "angular_velocity"])
def test_nan_in_state(field: str) -> None:
    s = state()
    getattr(s, field).flat[1] = np.nan
    with pytest.raises(InputError, match=f"{field}: NaN"):
        Model(s)


def test_mass_must_match_floes() -> None:
    s = state()
    s.mass[0] *= 1.01
    with pytest.raises(InputError, match="mass: particle 0"):
        Model(s)


def test_concentration_above_custom_max() -> None:
    params = ModelParameters(ice={"max_concentration": 0.7})
    with pytest.raises(InputError, match=r"concentration.*\(0, 0.7\]"):
        Model(state(), params)


@pytest.mark.parametrize("value", [0.0, -0.5, 1.5, float("nan")])
def test_restitution_outside_unit_interval(value: float) -> None:
    with pytest.raises(ValueError) as err:
        ContactParameters(restitution=value)
    text = str(err.value)
    assert "restitution" in text
    assert any(w in text for w in ("greater than 0", "less than or equal to 1", "finite number"))


def test_parameter_dict_errors_become_input_errors() -> None:
    with pytest.raises(InputError, match="restitution"):
        Model(state(), {"contact": {"restitution": 2.0}})
    with pytest.raises(InputError, match="Extra inputs"):
        Model(state(), {"contact": {"restitution_coefficient": 0.5}})


def test_water_lighter_than_ice() -> None:
    with pytest.raises(ValueError, match="water_density must exceed ice_density"):
        ModelParameters(ice={"ice_density": 917.0, "water_density": 900.0})


@pytest.mark.parametrize(
    "make, words",
    [
        (lambda: UniformField(float("nan"), 0.0), "UniformField.u"),
        (lambda: VortexField(angular_rate=float("inf")), "VortexField.angular_rate"),
        (lambda: SurfaceTilt("gradient", (float("nan"), 0.0)), "SurfaceTilt.gradient_x"),
        (lambda: SurfaceTilt("steep"), "SurfaceTilt.mode"),
        (lambda: Walls([[0, 0, 0, 0]]), "zero length"),
        (lambda: Walls().add_polygon([(0, 0), (1, 1)]), "at least 3"),
        (lambda: Walls([[0, 0, float("nan"), 1]]), "NaN"),
        (lambda: OpenBoundary((0, 0), (0, 0), (1, 0)), "must differ"),
    ],
)
def test_bad_fields_and_geometry(make, words: str) -> None:
    with pytest.raises(InputError, match=words):
        make()


def test_bad_model_options() -> None:
    with pytest.raises(InputError, match="search"):
        Model(state(), search="grid")
    with pytest.raises(InputError, match="skin"):
        Model(state(), skin=-1.0)
    with pytest.raises(InputError, match="coriolis"):
        Model(state(), coriolis=np.nan)
    with pytest.raises(InputError, match="at least one particle"):
        Model(ParticleState.from_floes(np.zeros((0, 2)), 1.0, 0.5, 0.1))

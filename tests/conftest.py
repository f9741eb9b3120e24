"""Shared helpers for the test suite."""

from __future__ import annotations

import numpy as np
import pytest

from floedem import (
    ContactParameters,
    DragParameters,
    ModelParameters,
    PlasticityParameters,
)


def parameters(
    plastic: bool = False,
    air_drag: float = 0.0,
    water_drag: float = 0.0,
    reading: str = "continuum",
    **contact: object,
) -> ModelParameters:
    """Table 1 parameters with drag and plasticity switched as asked (both off by default)."""
    return ModelParameters(
        contact=ContactParameters(**contact),
        plasticity=PlasticityParameters(enabled=plastic, reading=reading),
        drag=DragParameters(air_drag_coefficient=air_drag, water_drag_coefficient=water_drag),
    )


@pytest.fixture
def rng() -> np.random.Generator:
    return np.random.default_rng(20140101)


def pytest_collection_modifyitems(config, items) -> None:
    """Everything under tests/scenarios is an end-to-end scenario run (marker ``scenario``)."""
    for item in items:
        if "scenarios" in item.path.parts:
            item.add_marker(pytest.mark.scenario)

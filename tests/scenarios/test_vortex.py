"""The vortex case (paper Sec. 3.2) at reduced resolution: early free drift and invariants."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from floedem.scenarios.vortex import vortex
from floedem.simulation import Simulation

RHO_A, RHO_W, C_A, C_W = 1.3, 1017.0, 0.015, 0.0045
HOURS = 6.0


@pytest.fixture(scope="module")
def run():
    case = vortex(days=HOURS / 24.0, diameter=10e3)
    start = case.model.state.copy()
    Simulation(case.model, stop_time=case.stop_time).run()
    return case, start


def free_drift_position(case, x0: np.ndarray, t: float) -> np.ndarray:
    """Still water, f = 0: free ice moves at r/(1+r) of the local wind, r = sqrt(rho_a C_a/...)."""
    ratio = np.sqrt(RHO_A * C_A / (RHO_W * C_W))
    share = ratio / (1 + ratio)
    wind = case.model.wind

    def rhs(_, p):
        return share * wind.sample(p[:1], p[1:], 0.0)[0]

    return solve_ivp(rhs, (0.0, t), x0, rtol=1e-9, atol=1e-3).y[:, -1]


def test_ice_edge_follows_free_drift(run) -> None:
    """The bottom row of ice (the edge facing the vortex) drifts freely at first."""
    case, start = run
    s = case.model.state
    y0 = start.position[:, 1]
    edge = np.flatnonzero((y0 == y0.min()) & (np.abs(start.position[:, 0] - 250e3) < 150e3))
    assert len(edge) >= 20
    errors = []
    for i in edge:
        expected = free_drift_position(case, start.position[i], case.stop_time)
        travelled = np.hypot(*(expected - start.position[i]))
        errors.append(np.hypot(*(s.position[i] - expected)) / travelled)
    assert np.median(errors) < 0.02
    assert np.max(errors) < 0.05


def test_invariants(run) -> None:
    case, start = run
    s = case.model.state
    assert np.all(s.concentration <= 1.0)
    assert np.all(s.concentration[s.thickness > 0.2] == 1.0)
    assert np.array_equal(s.mass, start.mass)
    assert s.active.all()
    inside = (s.position >= 0) & (s.position <= 500e3)
    assert inside.all()


def test_ice_turns_with_the_vortex(run) -> None:
    """Above the centre the vortex wind blows towards -x: the ice there moves left."""
    case, start = run
    s = case.model.state
    near = np.abs(start.position[:, 0] - 250e3) < 50e3
    low = start.position[:, 1] < 300e3
    assert np.all(s.velocity[near & low, 0] < 0)

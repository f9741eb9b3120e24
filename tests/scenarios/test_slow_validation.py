"""Long validation runs (minutes): run with ``python -m pytest -m slow``.

They repeat, at full size, checks that validation/REPORT.md reports, so that a change which
spoils the agreement with the paper or with theory shows up as a failing test.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from floedem.analysis.jam_theory import equilibrium_thickness, jam_thickness, measure_jam
from floedem.scenarios.jam import jam
from floedem.scenarios.vortex import vortex
from floedem.simulation import Simulation

pytestmark = pytest.mark.slow


def test_vortex_full_case() -> None:
    """Five days of the paper's vortex at D = 5 km and dt = 6 s: edge drift, pile-up, mass."""
    case = vortex(dt="paper")
    start = case.model.state.copy()
    edge = np.flatnonzero(
        np.isclose(start.position[:, 1], start.position[:, 1].min())
        & (np.abs(start.position[:, 0] - 250e3) < 150e3)
    )
    sim = Simulation(case.model, dt=case.dt, stop_time=86400.0)
    sim.run()
    share = np.sqrt(1.3 * 0.015 / (1017 * 0.0045))
    share /= 1 + share
    wind = case.model.wind
    errors = []
    for i in edge:
        sol = solve_ivp(
            lambda _, p: share * wind.sample(p[:1], p[1:], 0.0)[0],
            (0, 86400.0),
            start.position[i],
            rtol=1e-9,
            atol=1e-3,
        )
        moved = np.hypot(*(sol.y[:, -1] - start.position[i]))
        errors.append(np.hypot(*(case.model.state.position[i] - sol.y[:, -1])) / moved)
    assert np.median(errors) < 0.01 and np.max(errors) < 0.03
    sim.stop_time = case.stop_time
    sim.run()
    s = case.model.state
    left = s.position[:, 0] < 50e3
    assert s.concentration[left].mean() > s.concentration[~left].mean()
    assert np.array_equal(s.mass, start.mass) and s.active.all()


def test_jam_with_bank_friction_reaches_equilibrium_thickness() -> None:
    """A long jam in a 4 km channel with mu = 0.5 banks levels off near h_eq (measured k_0)."""
    case = jam(
        width=4e3,
        loose_length=150e3,
        days=6.0,
        lattice="hexagonal",
        jitter=20.0,
        bank_friction=None,
    )
    Simulation(case.model, stop_time=case.stop_time).run()
    m = measure_jam(case.model, 4e3)
    h_eq = equilibrium_thickness(m["surface_stress"], 4e3, m["lateral_ratio"], 0.5)
    downstream = m["thickness"][len(m["thickness"]) // 2 : -1]
    assert 0.2 < m["lateral_ratio"] < 1.0
    assert abs(downstream.mean() / h_eq - 1) < 0.25
    # friction holds the jam: far thinner than the frictionless profile would be
    wide = jam_thickness(m["x"][-2] - m["edge"], 0.5, m["surface_stress"])
    assert downstream.mean() < 0.8 * wide

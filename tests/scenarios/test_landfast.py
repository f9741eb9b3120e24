"""Landfast ice in a bay: a bonded cover holds below the analytic break-out wind and breaks out
above it (within 10%), under a slowly ramping offshore wind."""

from __future__ import annotations

import math

import numpy as np
import pytest

from floedem.refreezing import Refreezing, RefreezingSettings
from floedem.scenarios.landfast import landfast
from floedem.simulation import Simulation, TimeInterval

pytestmark = pytest.mark.scenario

D = 500.0
LENGTH = 10.0e3
WIDTH = 2.0e3
H = 0.5
C_A = 0.0015
RHO_AIR = 1.3


def analytic_breakout_wind():
    """U* from the head bond's strength, written out: Timco & O'Brien at S = 5 ppt, -5 C,
    the size effect (w / 1 m)^-1/2, w = D, t_b = h, rows of L/D particles on a square lattice."""
    brine = 5.0 * (49.185 / 5.0 + 0.532) / 1000.0
    sigma = 1.76e6 * math.exp(-5.88 * math.sqrt(brine)) * D**-0.5
    row_load_per_u2 = (LENGTH / D) * RHO_AIR * C_A * math.pi * D**2 / 4.0
    return math.sqrt(sigma * D * H / row_load_per_u2)


def ramp_run(anchored, days=0.8, ramp_days=1.0, factor=2.0):
    u_star = analytic_breakout_wind()
    case = landfast(
        days=days, length=LENGTH, width=WIDTH, diameter=D, thickness=H, anchored=anchored,
        wind_max=factor * u_star, ramp_days=ramp_days,
    )  # fmt: skip
    sim = Simulation(case.model, stop_time=case.stop_time)
    settings = RefreezingSettings(enabled=True, initial=True, form=False, grow=False)
    sim.add_operation(Refreezing(settings), TimeInterval(3600.0))
    history = []

    def record(s):
        t = s.clock.time
        history.append((t, s.model.bonds.broken_total(), float(s.model.state.position[:, 0].min())))

    sim.add_callback(record, TimeInterval(300.0))
    sim.run()
    speed = np.array([factor * u_star * min(1.0, t / (ramp_days * 86400.0)) for t, _, _ in history])
    broken = np.array([b for _, b, _ in history])
    x_min = np.array([x for _, _, x in history])
    return u_star, speed, broken, x_min, case


def test_head_anchored_cover_breaks_out_at_the_analytic_wind():
    u_star, speed, broken, x_min, case = ramp_run("head")
    assert case.metadata["breakout_wind_head_m_s"] == pytest.approx(u_star, rel=1e-9)
    assert len(case.model.bonds) + case.model.bonds.broken_total() > 0
    first = int(np.argmax(broken > 0))
    assert broken[first] > 0, "the cover never broke"
    # it held at every wind up to 0.9 U*, and broke below 1.1 U*
    assert broken[speed <= 0.9 * u_star].max() == 0
    assert speed[first] <= 1.1 * u_star
    # what broke first is the head, and the cover then left the coast
    assert x_min[-1] > x_min[first] + D


def test_a_cover_frozen_to_the_whole_coast_holds_longer():
    u_star, speed, broken, _, _ = ramp_run("coast", days=0.5)
    assert broken[speed <= 1.1 * u_star].max() == 0

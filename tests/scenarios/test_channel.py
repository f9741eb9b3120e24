"""The channel case (paper Sec. 3.1) over its first hours: free drift of the front, invariants."""

from __future__ import annotations

import numpy as np
import pytest

from floedem.scenarios.channel import CHANNEL_PRESETS, ChannelGeometry, channel
from floedem.simulation import Simulation, TimeInterval

RHO_A, RHO_W, C_W = 1.3, 1017.0, 0.0045
HOURS = 4.0
CENTRE_BAND = 3.0e3


def free_drift(c_a: float, wind: float = 10.0, current: float = 0.2) -> float:
    """Closed form: rho_a C_a (V_a - u)^2 = rho_w C_w (u - V_w)^2."""
    r = np.sqrt(RHO_A * c_a / (RHO_W * C_W))
    return (r * wind + current) / (1 + r)


@pytest.fixture(scope="module", params=sorted(CHANNEL_PRESETS))
def run(request):
    case = channel(preset=request.param, days=HOURS / 24.0)
    model = case.model
    mass0 = model.state.mass.copy()
    fronts, times, snapshots = [], [], []

    def record(sim: Simulation) -> None:
        s = sim.model.state
        # the front on the centre line: near the banks the converging bell mouth squeezes
        # particles forward, a little faster than free drift
        centre = np.abs(s.position[:, 1]) < CENTRE_BAND
        fronts.append(float((s.position[centre, 0] + 0.5 * s.diameter[centre]).max()))
        times.append(sim.clock.time)
        snapshots.append((s.concentration.copy(), s.thickness.copy()))

    sim = Simulation(model, stop_time=case.stop_time)
    sim.add_callback(record, TimeInterval(1800.0))
    sim.run()
    return request.param, model, mass0, np.array(times), np.array(fronts), snapshots


def test_front_moves_at_free_drift_speed(run) -> None:
    preset, _, _, t, front, _ = run
    u = free_drift(CHANNEL_PRESETS[preset]["air_drag_coefficient"])
    late = t >= 3600.0
    speed = np.polyfit(t[late], front[late], 1)[0]
    assert speed == pytest.approx(u, rel=0.01)
    assert front[-1] - ChannelGeometry().ice_length == pytest.approx(u * t[-1], rel=0.01)


def test_concentration_and_thickness_rules(run) -> None:
    _, model, mass0, _, _, snapshots = run
    for n, h in snapshots:
        assert np.all(n <= 1.0)
        thick = h > 0.2
        assert np.all(n[thick] == 1.0)  # thickness grows only where N = N_max
    s = model.state
    assert np.array_equal(s.mass, mass0)
    volume_mass = 917.0 * s.thickness * s.concentration * np.pi / 4 * s.diameter**2
    assert np.max(np.abs(volume_mass / mass0 - 1)) < 1e-12
    assert model.mass_left() == 0.0

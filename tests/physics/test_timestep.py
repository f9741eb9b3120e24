"""Time step from Eq. (10): automatic choice, warning, refusal, refresh as ice thickens."""

from __future__ import annotations

import math
import warnings

import pytest

from floedem import FloedemWarning, Model, ParticleState, StabilityError, SurfaceTilt, Walls
from floedem.physics.timestep import stability_limit
from floedem.simulation import Simulation


def model(thickness: float = 0.2, plastic: bool = True) -> Model:
    state = ParticleState.from_floes([[0.0, 0.0], [5000.0, 0.0]], 1000.0, 0.8, thickness)
    return Model(state, {"plasticity": {"enabled": plastic}})


def expected_contact_time(h: float, n: float, restitution: float = 0.5) -> float:
    """T_bc = pi / sqrt(K_n/m* (1 - zeta^2)) for two equal particles (D = 1 km)."""
    k = 1.0e7 * h * n**15
    m = 917.0 * h * 0.8 * math.pi / 4 * 1e6
    ln_e = math.log(restitution)
    zeta = -ln_e / math.sqrt(math.pi**2 + ln_e**2)
    return math.pi / math.sqrt(k / (m / 2) * (1 - zeta**2))


def test_automatic_step_from_stiffest_reachable_contact() -> None:
    limits = model().time_step_limits()
    # the two particles are 4 km apart, beyond the skin: no candidate contact, so the bound is a
    # particle against an equal twin (m* = m/2), at N = N_max = 1 as plasticity can raise N there
    # (the same value as the former "two lightest at the largest h" rule for equal particles)
    assert limits.contact_time == pytest.approx(expected_contact_time(0.2, 1.0), rel=1e-12)
    assert limits.automatic == pytest.approx(limits.contact_time / 20, rel=1e-12)
    without = model(plastic=False).time_step_limits()
    assert without.contact_time == pytest.approx(expected_contact_time(0.2, 0.8), rel=1e-12)


def test_refreshed_as_ice_thickens() -> None:
    m = model()
    before = m.time_step_limits().automatic
    s = m.state
    s.thickness[0] *= 4.0
    s.concentration[0] /= 4.0
    after = m.time_step_limits().automatic
    # K_n of particle 0 against its twin quadruples at the same mass: dt halves
    assert after == pytest.approx(before / 2, rel=1e-12)
    sim = Simulation(m, stop_time=10.0)
    assert sim.current_time_step() == pytest.approx(after, rel=1e-12)


def test_coarse_user_step_warns() -> None:
    m = model()
    limits = m.time_step_limits()
    with pytest.warns(FloedemWarning, match="coarser than T_bc/10"):
        Simulation(m, dt=1.2 * limits.coarse, stop_time=10.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        Simulation(m, dt=0.9 * limits.coarse, stop_time=10.0)


def test_unstable_user_step_refused() -> None:
    m = model()
    limits = m.time_step_limits()
    with pytest.raises(StabilityError, match=r"unstable.*T_bc"):
        Simulation(m, dt=1.01 * limits.unstable, stop_time=10.0)


@pytest.mark.parametrize("factor, stable", [(0.97, True), (1.03, False)])
def test_stability_limit_is_where_a_contact_blows_up(factor: float, stable: bool) -> None:
    """A particle pressed onto a wall (m* = m) oscillates about its rest overlap: the
    oscillation decays below the limit of one contact and grows above it."""
    accel = 1.0e-3
    state = ParticleState.from_floes([[0.0, 500.0]], 1000.0, 1.0, 0.2)
    walls = Walls().add_polyline([(-1e5, 0.0), (1e5, 0.0)])
    m = Model(
        state,
        {"plasticity": {"enabled": False}},
        walls=walls,
        tilt=SurfaceTilt("gradient", (0.0, accel / 9.81)),
    )
    k = 1.0e7 * 0.2
    rest = state.mass[0] * accel / k
    state.position[0, 1] = 500.0 - 0.5 * rest
    dt = factor * stability_limit(k, state.mass[0], m.constants.damping_ratio)
    m.step(300, dt)
    deviation = abs(500.0 - state.position[0, 1] - rest)
    if stable:
        assert deviation < 1e-3 * rest
    else:
        assert deviation > 0.5 * rest


def test_bad_dt_values() -> None:
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ValueError, match="time step"):
            Simulation(model(), dt=bad, stop_time=1.0)

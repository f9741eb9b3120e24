"""Binary collisions against the linear spring-dashpot solution, Eqs. (5)-(7) and (10)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from floedem import Model, ParticleState
from floedem.parameters import damping_ratio

from ..conftest import parameters

E = 1.0e7
J = 15.0


def clamped_solution(omega0: float, zeta: float) -> tuple[float, float]:
    """Contact time and restitution of the no-tension spring-dashpot (Schwager & Poeschel 2007).

    The force m*(omega0^2 x + 2 beta x') first vanishes at omega t = pi - atan2(2 beta omega,
    omega^2 - beta^2); the restitution is the relative speed then over the impact speed.
    """
    beta = zeta * omega0
    omega = omega0 * math.sqrt(1.0 - zeta**2)
    t_c = (math.pi - math.atan2(2.0 * beta * omega, omega**2 - beta**2)) / omega
    e = (
        math.exp(-beta * t_c)
        * (beta * math.sin(omega * t_c) - omega * math.cos(omega * t_c))
        / omega
    )
    return t_c, e


def test_clamped_closed_form_matches_direct_integration() -> None:
    """Guard the closed form used below with an independent ODE solution."""
    omega0, zeta = 0.3, 0.4

    def rhs(t, y):
        force = max(omega0**2 * y[0] + 2 * zeta * omega0 * y[1], 0.0)
        return [y[1], -force]

    def force_zero(t, y):
        return omega0**2 * y[0] + 2 * zeta * omega0 * y[1] if t > 1e-6 else 1.0

    force_zero.terminal = True
    force_zero.direction = -1
    sol = solve_ivp(rhs, (0, 100), [0.0, 1.0], events=force_zero, rtol=1e-11, atol=1e-13)
    t_c, e = clamped_solution(omega0, zeta)
    assert sol.t_events[0][0] == pytest.approx(t_c, rel=1e-6)
    assert -sol.y_events[0][0][1] == pytest.approx(e, rel=1e-6)


def collide(
    restitution: float,
    no_tension: bool,
    diameters=(1000.0, 1000.0),
    thicknesses=(0.2, 0.2),
    concentrations=(0.9, 0.9),
    speed: float = 0.5,
    steps_per_contact: int = 2000,
):
    """Head-on collision; returns measured contact time, restitution and the theory's inputs."""
    d1, d2 = diameters
    pos = np.array([[0.0, 0.0], [0.5 * (d1 + d2), 0.0]])
    state = ParticleState.from_floes(
        pos, np.array(diameters), np.array(concentrations), np.array(thicknesses)
    )
    state.velocity[:, 0] = [speed, 0.0]
    params = parameters(restitution=restitution, no_tension=no_tension)
    model = Model(state, params)
    m_eff = state.mass[0] * state.mass[1] / state.mass.sum()
    k_n = E * np.mean(thicknesses) * np.mean(concentrations) ** J
    zeta = damping_ratio(restitution)
    omega0 = math.sqrt(k_n / m_eff)
    t_bc = math.pi / math.sqrt(k_n / m_eff * (1 - zeta**2))
    dt = t_bc / steps_per_contact
    c_n = 2 * zeta * math.sqrt(m_eff * k_n)

    def gap_and_force():
        x = state.position[1, 0] - state.position[0, 0]
        overlap = 0.5 * (state.diameter[0] + state.diameter[1]) - x
        rate = state.velocity[0, 0] - state.velocity[1, 0]
        return overlap, k_n * overlap + c_n * rate

    t = 0.0
    end = None
    prev_overlap, prev_force = gap_and_force()
    for _ in range(3 * steps_per_contact):
        model.step(1, dt)
        t += dt
        overlap, force = gap_and_force()
        signal, prev = (force, prev_force) if no_tension else (overlap, prev_overlap)
        if t > 0.1 * t_bc and signal <= 0 < prev:
            end = t - dt * signal / (signal - prev)
            break
        prev_overlap, prev_force = overlap, force
    assert end is not None, "contact did not end"
    model.step(steps_per_contact, dt)  # fly apart: no force after the contact ends
    relative = state.velocity[1, 0] - state.velocity[0, 0]
    return end, relative / speed, t_bc, omega0, zeta


@pytest.mark.parametrize("restitution", [0.2, 0.5, 0.9])
def test_linear_contact_time_and_restitution(restitution: float) -> None:
    t_c, e, t_bc, _, _ = collide(restitution, no_tension=False)
    assert t_c == pytest.approx(t_bc, rel=0.01)
    assert e == pytest.approx(restitution, rel=0.01)


@pytest.mark.parametrize("restitution", [0.2, 0.5, 0.9])
def test_unequal_masses_linear(restitution: float) -> None:
    t_c, e, t_bc, _, _ = collide(
        restitution,
        no_tension=False,
        diameters=(1000.0, 600.0),
        thicknesses=(0.2, 0.6),
        concentrations=(0.95, 0.85),
    )
    assert t_c == pytest.approx(t_bc, rel=0.01)
    assert e == pytest.approx(restitution, rel=0.01)


@pytest.mark.parametrize("restitution", [0.2, 0.5, 0.9])
@pytest.mark.parametrize("unequal", [False, True])
def test_clamped_contact_matches_schwager_poeschel(restitution: float, unequal: bool) -> None:
    kwargs = (
        {"diameters": (1000.0, 600.0), "thicknesses": (0.2, 0.6), "concentrations": (0.95, 0.85)}
        if unequal
        else {}
    )
    t_c, e, _, omega0, zeta = collide(restitution, no_tension=True, **kwargs)
    t_expected, e_expected = clamped_solution(omega0, zeta)
    assert t_c == pytest.approx(t_expected, rel=0.01)
    assert e == pytest.approx(e_expected, rel=0.01)
    # the clamp matters: it changes e by more than the tolerance for strong damping
    if restitution <= 0.5:
        assert abs(e_expected - restitution) > 0.02 * restitution

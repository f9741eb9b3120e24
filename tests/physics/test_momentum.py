"""Free drift and inertial oscillation of a single particle against closed forms, Eq. (1)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import fsolve

from floedem import Model, ParticleState, SurfaceTilt, UniformField

from ..conftest import parameters

RHO_W = 1017.0
RHO_A = 1.3
C_W = 0.0045
C_A = 0.015


def one_particle(**model_kwargs) -> Model:
    state = ParticleState.from_floes([[0.0, 0.0]], 1000.0, 0.8, 0.2)
    return Model(state, **model_kwargs)


def run_series(model: Model, dt: float, steps: int) -> np.ndarray:
    velocities = np.empty((steps + 1, 2))
    velocities[0] = model.state.velocity[0]
    for k in range(steps):
        model.step(1, dt, k * dt)
        velocities[k + 1] = model.state.velocity[0]
    return velocities


def test_spin_up_under_constant_force_is_tanh() -> None:
    """m du/dt = m a - A rho_w C_w u^2 gives u = U tanh(t/T), U = sqrt(a m/(A rho_w C_w))."""
    slope = 2.0e-6
    g = 9.81
    model = one_particle(
        parameters=parameters(water_drag=C_W), tilt=SurfaceTilt("gradient", (-slope, 0.0))
    )
    s = model.state
    accel = g * slope
    area = math.pi / 4 * s.diameter[0] ** 2
    b = area * RHO_W * C_W / s.mass[0]
    speed = math.sqrt(accel / b)
    timescale = 1.0 / math.sqrt(accel * b)
    dt = timescale / 400
    u = run_series(model, dt, 1600)[:, 0]
    t = dt * np.arange(len(u))
    expected = speed * np.tanh(t / timescale)
    assert np.max(np.abs(u - expected)) < 0.01 * speed
    assert u[-1] == pytest.approx(expected[-1], rel=1e-3)


def test_spin_up_in_wind_follows_riccati_solution() -> None:
    """Wind relative to the ice and water drag: du/dt = a (V - u)^2 - b u^2, solved exactly."""
    wind = 10.0
    model = one_particle(
        parameters=parameters(air_drag=C_A, water_drag=C_W), wind=UniformField(wind, 0.0)
    )
    s = model.state
    area_per_mass = math.pi / 4 * s.diameter[0] ** 2 / s.mass[0]
    a = area_per_mass * RHO_A * C_A
    b = area_per_mass * RHO_W * C_W
    # du/dt = k (u - u1)(u - u2), k = a - b < 0, roots of (a-b)u^2 - 2aVu + aV^2
    k = a - b
    disc = math.sqrt((2 * a * wind) ** 2 - 4 * k * a * wind**2)
    roots = sorted([(2 * a * wind - disc) / (2 * k), (2 * a * wind + disc) / (2 * k)])
    u1 = next(r for r in roots if 0 < r < wind)
    u2 = next(r for r in roots if r != u1)
    lam = k * (u1 - u2)
    timescale = 1.0 / abs(lam)
    dt = timescale / 400
    u = run_series(model, dt, 4000)[:, 0]
    t = dt * np.arange(len(u))
    c = u1 / u2
    expected = (u1 - u2 * c * np.exp(lam * t)) / (1 - c * np.exp(lam * t))
    assert np.max(np.abs(u - expected)) < 0.01 * u1
    steady = (
        math.sqrt(RHO_A * C_A / (RHO_W * C_W)) * wind / (1 + math.sqrt(RHO_A * C_A / (RHO_W * C_W)))
    )
    assert u[-1] == pytest.approx(steady, rel=1e-3)


def test_steady_drift_with_coriolis_closed_form() -> None:
    """Constant force F, quadratic water drag, Coriolis: speed and turning angle in closed form.

    F - c s^2 (cos th, sin th) + m f s (sin th, -cos th) = 0 gives
    c^2 s^4 + m^2 f^2 s^2 = F^2 and tan th = -m f / (c s).
    """
    f = 1.4e-4
    slope = 2.0e-6
    model = one_particle(
        parameters=parameters(water_drag=C_W),
        tilt=SurfaceTilt("gradient", (-slope, 0.0)),
        coriolis=f,
    )
    s = model.state
    m = s.mass[0]
    c = math.pi / 4 * s.diameter[0] ** 2 * RHO_W * C_W
    force = m * 9.81 * slope
    s2 = (-((m * f) ** 2) + math.sqrt((m * f) ** 4 + 4 * c**2 * force**2)) / (2 * c**2)
    speed = math.sqrt(s2)
    angle = -math.atan(m * f / (c * speed))
    model.step(40000, 5.0)
    v = model.state.velocity[0]
    assert math.hypot(*v) == pytest.approx(speed, rel=0.01)
    assert math.atan2(v[1], v[0]) == pytest.approx(angle, rel=0.01)
    assert angle < -0.1  # the turning is large enough to be tested


def test_wind_drift_with_coriolis_matches_steady_equations() -> None:
    """Wind and water drag relative to the ice, with Coriolis: the steady balance of Eq. (1)."""
    f = 1.2e-4
    wind = np.array([10.0, 0.0])
    current = np.array([0.1, -0.05])
    model = one_particle(
        parameters=parameters(air_drag=C_A, water_drag=C_W),
        wind=UniformField(*wind),
        current=UniformField(*current),
        coriolis=f,
    )
    s = model.state
    area = math.pi / 4 * s.diameter[0] ** 2
    m = s.mass[0]

    def residual(v):
        v = np.asarray(v)
        ra = wind - v
        rw = current - v
        drag = area * (RHO_A * C_A * np.hypot(*ra) * ra + RHO_W * C_W * np.hypot(*rw) * rw)
        return drag - m * f * np.array([-v[1], v[0]])

    expected = fsolve(residual, [0.5, 0.0], xtol=1e-13)
    model.step(40000, 5.0)
    v = model.state.velocity[0]
    assert np.hypot(*(v - expected)) < 0.01 * np.hypot(*expected)


def test_inertial_oscillation_period() -> None:
    """No drag, no contacts: the velocity turns at rate f, period 2 pi / f."""
    f = 1.4e-4
    model = one_particle(parameters=parameters(), coriolis=f)
    model.state.velocity[0] = [0.3, 0.0]
    period = 2 * math.pi / f
    dt = 60.0
    steps = int(3.2 * period / dt)
    u = run_series(model, dt, steps)
    t = dt * np.arange(len(u))
    x = u[:, 0]
    crossings = [
        t[k] - dt * x[k] / (x[k + 1] - x[k]) for k in range(len(x) - 1) if x[k] > 0 >= x[k + 1]
    ]
    # successive downward zero crossings of u are one period apart
    measured = np.diff(crossings).mean()
    assert len(crossings) >= 3
    assert measured == pytest.approx(period, rel=0.005)
    # the speed is conserved (the Coriolis force does no work)
    assert np.hypot(*u[-1]) == pytest.approx(0.3, rel=1e-9)
    # northern hemisphere (f > 0): clockwise turning, so v goes negative first
    assert u[steps // 8, 1] < 0

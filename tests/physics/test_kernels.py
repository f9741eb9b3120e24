"""Every scalar physics kernel against its formula or a property it must have, one call each.

Fast: no model is built. With NUMBA_DISABLE_JIT=1 they run as plain Python (coverage).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from floedem.forcing.fields import bilinear, vortex_velocity
from floedem.parameters import (
    IceParameters,
    ModelParameters,
    buoyant_weight_factor,
    damping_ratio,
    passive_pressure_coefficient,
    plastic_stress_factor,
)
from floedem.physics import contact, momentum, plasticity, timestep

E, H, J = 1.0e7, 0.4, 15.0


@pytest.mark.parametrize("exponent", [15.0, 2.5, 0.0, 1.0])
@pytest.mark.parametrize("n", [0.3, 0.85, 1.0])
def test_concentration_factor_is_the_power(n: float, exponent: float) -> None:
    got = contact.concentration_factor(n, 1.0, exponent)
    assert got == pytest.approx((n / 1.0) ** exponent, rel=1e-13)
    assert contact.concentration_factor(0.45, 0.9, exponent) == pytest.approx(0.5**exponent)


def test_stiffness_damping_and_plastic_limit_eqs_5_6_3_9() -> None:
    f = 0.9**J
    k = contact.normal_stiffness(E, H, f)
    assert k == pytest.approx(E * H * f)
    assert contact.normal_damping(0.2, 3.0e8, k) == pytest.approx(2 * 0.2 * math.sqrt(3e8 * k))
    sigma = contact.plastic_stress(2709.0, H, f)
    assert sigma == pytest.approx(2709.0 * H * f)
    assert contact.plastic_force(H, 0.9, 800.0, sigma) == pytest.approx(H * 0.9 * 800.0 * sigma)


def test_normal_force_cap_and_no_tension() -> None:
    # elastic + damping below the cap
    assert contact.normal_force(1e6, 1e5, 0.2, 0.1, 1e9, True, True) == pytest.approx(2.1e5)
    # capped at F_p
    assert contact.normal_force(1e6, 0.0, 5.0, 0.0, 1e6, True, True) == 1e6
    # the cap only with plasticity
    assert contact.normal_force(1e6, 0.0, 5.0, 0.0, 1e6, False, True) == 5e6
    # separating fast: the dashpot would pull; no tension clamps at 0, or not
    assert contact.normal_force(1e6, 1e6, 0.1, -1.0, 1e9, True, True) == 0.0
    assert contact.normal_force(1e6, 1e6, 0.1, -1.0, 1e9, True, False) == pytest.approx(-9e5)


def test_tangential_force_coulomb_cap_and_rescaled_spring() -> None:
    k, c, mu, fn = 2e6, 1e4, 0.5, 1e5
    force, x = contact.tangential_force(k, c, 0.01, 0.2, fn, mu)  # below the cap
    assert force == pytest.approx(-(k * 0.01 + c * 0.2)) and x == 0.01
    force, x = contact.tangential_force(k, c, 1.0, 0.2, fn, mu)  # sliding
    assert force == pytest.approx(-mu * fn)
    assert -(k * x + c * 0.2) == pytest.approx(force)  # the spring holds exactly the cap


def test_plastic_overlap_and_shares() -> None:
    assert contact.plastic_overlap(3.0, 1e6, 1e6) == pytest.approx(2.0)
    assert contact.plastic_overlap(0.5, 1e6, 1e6) == 0.0
    assert contact.overlap_share(False, 1.0, 9.0) == 0.5
    assert contact.overlap_share(True, 2.0, 2.0) == 0.5
    s_i, s_j = contact.side_strength(0.2, 1.0, 1.0), contact.side_strength(0.6, 1.0, 1.0)
    assert s_i == pytest.approx(0.04) and s_j == pytest.approx(0.36)
    share_i = contact.overlap_share(True, s_i, s_j)
    assert share_i == pytest.approx(0.9)  # the thinner side ridges 9 times as much
    assert share_i + contact.overlap_share(True, s_j, s_i) == pytest.approx(1.0)


def test_contact_lengths_of_each_reading() -> None:
    assert contact.contact_length(0, 400.0, 600.0, 1000.0, 900.0, 0.0, 0.0) == 500.0
    assert contact.contact_length(1, 400.0, 600.0, 1000.0, 900.0, 0.0, 0.0) == 900.0
    assert contact.contact_length(2, 400.0, 600.0, 1000.0, 900.0, 300.0, 200.0) == 200.0
    assert contact.wall_contact_length(0, 400.0, 1000.0, 300.0) == 400.0
    assert contact.wall_contact_length(1, 400.0, 1000.0, 300.0) == 1000.0
    assert contact.facet_length(1000.0, 800.0, 2) == 1000.0
    assert contact.facet_length(1000.0, 800.0, 6) == pytest.approx(800.0 / math.sqrt(3))
    assert contact.facet_length(1000.0, 800.0, 4) == pytest.approx(800.0)


def test_clipped_edge_keeps_the_points_of_the_cell(rng) -> None:
    """Against brute force: the points of the line that satisfy 2 q.e <= gap."""
    for _ in range(50):
        nx, ny = np.cos(a := rng.uniform(0, 2 * np.pi)), np.sin(a)
        offset = rng.uniform(-2, 2)
        ex, ey = rng.normal(0, 3, 2)
        gap = rng.normal(0, 5)
        low, high = contact.clipped_edge(-4.0, 4.0, offset, nx, ny, ex, ey, gap)
        t = np.linspace(-4, 4, 4001)
        qx, qy = offset * nx - t * ny, offset * ny + t * nx
        inside = t[2 * (qx * ex + qy * ey) <= gap]
        if inside.size == 0:
            assert high <= low + 1e-9
        else:
            assert low == pytest.approx(inside.min(), abs=2.1e-3)
            assert high == pytest.approx(inside.max(), abs=2.1e-3)


def test_reduced_mass() -> None:
    assert contact.reduced_mass(2.0, 2.0) == 1.0
    assert contact.reduced_mass(1.0, 1e12) == pytest.approx(1.0)


def test_momentum_update_solves_eq_1() -> None:
    """v' satisfies m (v' - v)/dt = F + c_a (V_a - v') + c_w (V_w - v') - m f k x (v' + v)/2."""
    m, v, f_ext, ca, cw = 4e8, np.array([0.2, -0.1]), np.array([3e5, -1e5]), 2e5, 6e6
    wind, cur, f, dt = np.array([10.0, 4.0]), np.array([0.1, 0.3]), 1.2e-4, 30.0
    new = np.array(momentum.momentum_update(m, *v, *f_ext, ca, cw, *wind, *cur, f, dt), dtype=float)
    mean = 0.5 * (new + v)
    coriolis = m * f * np.array([-mean[1], mean[0]])
    residual = m * (new - v) / dt - (f_ext + ca * (wind - new) + cw * (cur - new) - coriolis)
    assert np.abs(residual).max() < 1e-6 * np.abs(f_ext).max()
    # Coriolis alone turns the velocity and keeps its speed (Crank-Nicolson)
    turned = momentum.momentum_update(m, *v, 0.0, 0.0, 0.0, 0.0, 0, 0, 0, 0, f, 600.0)
    assert math.hypot(*turned) == pytest.approx(math.hypot(*v), rel=1e-14)


def test_drag_area_and_rate() -> None:
    assert momentum.drag_area(False, 1000.0, 0.6) == pytest.approx(math.pi * 1e6 / 4)
    assert momentum.drag_area(True, 1000.0, 0.6) == pytest.approx(0.6 * math.pi * 1e6 / 4)
    assert momentum.drag_rate(4.5, 10.0, 3.0, 4.0) == pytest.approx(4.5 * 10.0 * 5.0)


def test_plastic_deformation_keeps_mass_concentration_first() -> None:
    rho, d = 917.0, 1000.0
    assert plasticity.shrunk_diameter(d, 10.0) == 980.0
    assert plasticity.shrunk_diameter(d, 400.0) == 500.0  # at most half the radius a step
    mass = rho * 0.3 * 0.8 * math.pi * d**2 / 4
    n, h = plasticity.deformed_floes(mass, 950.0, 0.8, 0.3, 1.0, rho)
    assert h == 0.3 and n == pytest.approx(0.8 * (1000 / 950) ** 2)
    n, h = plasticity.deformed_floes(mass, 800.0, 0.8, 0.3, 1.0, rho)
    assert n == 1.0 and rho * h * n * math.pi * 800.0**2 / 4 == pytest.approx(mass)


def test_binary_contact_time_and_stability_eq_10() -> None:
    k, m, zeta = 4e6, 2e8, damping_ratio(0.5)
    t_bc = timestep.binary_contact_time(k, m, zeta)
    omega_d = math.sqrt(k / m) * math.sqrt(1 - zeta**2)
    assert t_bc == pytest.approx(math.pi / omega_d)  # half a damped period
    assert timestep.contact_rate(t_bc, zeta) == pytest.approx(k / m)
    dt = timestep.stability_limit(k, m, zeta)
    assert timestep.unstable_rate(dt, zeta) == pytest.approx(k / m)
    # the explicit scheme's amplification at the limit is 1: just above, a contact grows
    close = timestep.stability_limit(k, m, zeta, timestep.CLOSE_PACKED_MODE_FACTOR)
    assert close < dt


def test_damping_ratio_of_restitution_eq_7() -> None:
    """A linear spring-dashpot with zeta rebounds with e = exp(-pi zeta / sqrt(1 - zeta^2))."""
    for e in (0.1, 0.5, 0.9):
        z = damping_ratio(e)
        assert math.exp(-math.pi * z / math.sqrt(1 - z * z)) == pytest.approx(e)


def test_plastic_stress_factor_eq_9() -> None:
    k_p = math.tan(math.pi / 4 + math.radians(46.0) / 2) ** 2
    gamma = (1 - 917.0 / 1017.0) * 917.0 * 9.81 / 2
    assert passive_pressure_coefficient(46.0) == pytest.approx(k_p)
    assert buoyant_weight_factor(IceParameters()) == pytest.approx(gamma)
    assert plastic_stress_factor(ModelParameters()) == pytest.approx(k_p * gamma)


def test_vortex_eq_11_solid_body_inside_and_one_over_r_outside() -> None:
    omega, lam = 1e-5, 5e5  # core radius sqrt(lam / omega) = 223.6 km
    u, v = vortex_velocity(1e5, 0.0, 0.0, 0.0, omega, lam)
    assert (u, v) == pytest.approx((0.0, omega * 1e5))
    u, v = vortex_velocity(0.0, 4e5, 0.0, 0.0, omega, lam)
    assert (u, v) == pytest.approx((-lam / 4e5, 0.0))
    assert vortex_velocity(0.0, 0.0, 0.0, 0.0, omega, lam) == (0.0, 0.0)


def test_bilinear_is_exact_for_bilinear_functions(rng) -> None:
    def f(x, y):
        return 2.0 + 3.0 * x - 1.5 * y + 0.7 * x * y

    for sx, sy in rng.uniform(0, 1, (20, 2)):
        got = bilinear(f(0, 0), f(1, 0), f(0, 1), f(1, 1), sx, sy)
        assert got == pytest.approx(f(sx, sy), rel=1e-13)

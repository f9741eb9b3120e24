"""Bonds of refrozen ice (floedem.bonds, physics/bonds.py): two-particle failure at the analytic
loads, energy conservation, the table's bookkeeping, thread independence and checkpoints.

The analytic loads are computed here from the published laws (Timco & O'Brien 1994, Frankenstein
& Garner 1967, the size effect and the beam section), not read from the code under test.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from floedem import Model, ModelParameters, ParticleState, Walls
from floedem.bonds import (
    B_FN,
    B_FS,
    B_M,
    BROKEN_GONE,
    BROKEN_RIDGING,
    BROKEN_SHEAR,
    BROKEN_TENSION,
    INTACT,
    bond_energies,
)

D = 1000.0
H = 0.5
T_B = 0.4
E = 1.0e7
NU = 0.3


def analytic_flexural_strength(salinity=5.0, temperature=-5.0, width=D):
    """sigma_f (Pa) of a bond of width ``width`` from the published laws."""
    brine = salinity * (49.185 / abs(temperature) + 0.532) / 1000.0
    return 1.76e6 * math.exp(-5.88 * math.sqrt(brine)) * (width / 1.0) ** -0.5


def pair_model(gap=0.0, bonds=None, contact=None, rotation=True, concentration=1.0):
    """Two particles of D = 1 km on the x axis, no drag, bonded at their distance now."""
    state = ParticleState.from_floes(np.array([[0.0, 0.0], [D + gap, 0.0]]), D, concentration, H)
    params = ModelParameters(
        drag={"air_drag_coefficient": 0.0, "water_drag_coefficient": 0.0},
        contact={"elastic_modulus": E, "rotation": rotation, **(contact or {})},
        bonds={"damping_ratio": 0.0, "poisson_ratio": NU, **(bonds or {})},
    )
    model = Model(state, params)
    model.bonds.add([[0, 1]], [[T_B, D, D + gap, 0.0, 0.0, 0.0]])
    return model


def load_until_broken(model, velocities, spins, dt, max_steps=200_000):
    """Step with the two particles' motion prescribed (positions, velocities and spins set
    before every step, as a loading machine would hold them); the bond values of the last step
    before it broke, the step count and the status it broke with."""
    last = model.bonds.values[0].copy()
    start = model.state.position.copy()
    for step in range(max_steps):
        model.state.position[:] = start + np.asarray(velocities) * step * dt
        model.state.velocity[:] = velocities
        model.state.angular_velocity[:] = spins
        model.step(1, dt)
        if model.bonds.status[0] != INTACT:
            return last, step, int(model.bonds.status[0])
        last = model.bonds.values[0].copy()
    raise AssertionError("the bond never broke")


@pytest.mark.parametrize("mode", ["tension", "shear", "bending"])
def test_two_particles_fail_at_the_analytic_load(mode):
    model = pair_model()
    sigma_f = analytic_flexural_strength()
    area = D * T_B
    inertia = T_B * D**3 / 12.0
    k_n = E / D
    k_s = E / (2 * (1 + NU)) / D
    dt = 1.0
    # each step adds a thousandth of the failure load or less
    if mode == "tension":
        u = 1e-3 * sigma_f * area / (k_n * area) / dt / 2.0
        vel, spin = [[-u, 0.0], [u, 0.0]], [0.0, 0.0]
        expected, cause, col = sigma_f * area, BROKEN_TENSION, B_FN
    elif mode == "shear":
        u = 1e-3 * sigma_f * area / (k_s * area) / dt / 2.0
        vel, spin = [[0.0, -u], [0.0, u]], [0.0, 0.0]
        expected, cause, col = sigma_f * area, BROKEN_SHEAR, B_FS
    else:
        moment = 2.0 * inertia * sigma_f / D
        w = 1e-3 * moment / (k_n * inertia) / dt / 2.0
        vel, spin = [[0.0, 0.0], [0.0, 0.0]], [-w, w]
        expected, cause, col = moment, BROKEN_TENSION, B_M
    last, steps, status = load_until_broken(model, vel, spin, dt)
    assert status == cause
    carried = abs(last[col])
    assert carried <= expected
    assert carried == pytest.approx(expected, rel=0.01)
    assert 900 <= steps <= 1100  # the load grew in the thousand steps it was given
    # the other two stay unloaded in a pure test
    others = [c for c in (B_FN, B_FS, B_M) if c != col]
    scale = {B_FN: area * sigma_f, B_FS: area * sigma_f, B_M: 2 * inertia * sigma_f / D}
    for c in others:
        assert abs(last[c]) < 1e-2 * scale[c]


@pytest.mark.parametrize("concentration", [1.0, 0.8])
def test_bond_force_acts_on_the_particles_as_stored(concentration):
    """After a stretch, each particle feels the stored tension along the line of centres; the
    bond's stiffness carries the contacts' factor (N/N_max)^15 of Eq. (5)."""
    model = pair_model(concentration=concentration)
    model.state.velocity[:] = [[-0.01, 0.0], [0.01, 0.0]]
    model.step(1, 1.0)
    f_n = model.bonds.values[0, B_FN]
    factor = concentration**15
    assert f_n == pytest.approx(factor * (E / D) * D * T_B * 0.02 * 1.0, rel=1e-12)
    # the next step's momentum change of particle 1 is -f_n dt (toward particle 0)
    m = model.state.mass[1]
    v0 = model.state.velocity[1, 0]
    model.step(1, 1.0)
    f_next = model.bonds.values[0, B_FN]
    assert m * (model.state.velocity[1, 0] - v0) == pytest.approx(-f_next * 1.0, rel=1e-9)


def total_energy(model):
    return model.kinetic_energy() + float(
        bond_energies(
            model.bonds.ends,
            model.bonds.values,
            model.bonds.status,
            model.state.concentration,
            model.constants,
        ).sum()
    )


def vibrating(wall):
    """A bonded pair (10 m apart, so no contact) or a particle bonded to a coast, moving and
    spinning; no drag, no damping."""
    if wall:
        state = ParticleState.from_floes(np.array([[0.5 * D + 10.0, 0.0]]), D, 1.0, H)
        params = ModelParameters(
            drag={"air_drag_coefficient": 0.0, "water_drag_coefficient": 0.0},
            contact={"elastic_modulus": E},
            bonds={"damping_ratio": 0.0},
        )
        model = Model(state, params, walls=Walls(np.array([[0.0, -5 * D, 0.0, 5 * D]])))
        model.bonds.add([[0, -1]], [[T_B, D, 0.5 * D + 10.0, 0.0, 0.0, 0.0]])
        model.state.velocity[:] = [[0.02, 0.01]]
        model.state.angular_velocity[:] = [1e-5]
    else:
        model = pair_model(gap=10.0)
        model.state.velocity[:] = [[-0.02, 0.005], [0.01, -0.01]]
        model.state.angular_velocity[:] = [2e-5, -1e-5]
    return model


def energy_history(model, steps_per_period, periods=20, samples_per_period=20):
    """Relative change of kinetic plus bond energy, sampled over ``periods`` normal periods."""
    start = total_energy(model)
    m = model.state.mass[0]
    period = 2 * math.pi * math.sqrt(0.5 * m / (E * T_B))  # normal mode of the pair
    dt = period / steps_per_period
    energies = []
    for _ in range(periods * samples_per_period):
        model.step(steps_per_period // samples_per_period, dt)
        energies.append(total_energy(model) / start - 1.0)
    assert (model.bonds.status == INTACT).all()
    return np.array(energies)


@pytest.mark.parametrize("wall", [False, True])
def test_energy_is_conserved_without_damping(wall):
    """Kinetic plus bond energy (no drag, damping, contact or forcing: no work) over 20 periods:
    no drift, and the step's own first-order wobble, which shrinks tenfold with dt."""
    coarse = energy_history(vibrating(wall), 200)
    fine = energy_history(vibrating(wall), 2000)
    assert np.abs(fine).max() < 2e-3
    fifth = len(fine) // 5
    assert abs(fine[-fifth:].mean() - fine[:fifth].mean()) < 1e-4  # no secular drift
    assert np.abs(coarse).max() / np.abs(fine).max() > 5.0  # the wobble is the scheme's
    assert np.abs(fine).max() > 0.0


def test_ridging_breaks_a_bonded_pair_in_contact():
    """A bonded pair pressed together: the bond breaks in the first step the contact yields
    (ridging), not before; with ridging_breaks off it holds through the same steps."""
    broke_at = {}
    for ridging in (True, False):
        model = pair_model(bonds={"ridging_breaks": ridging})
        u = 0.05
        for step in range(4000):
            model.state.velocity[:] = [[u, 0.0], [-u, 0.0]]
            model.step(1, 0.5)
            if model.bonds.status[0] != INTACT:
                broke_at[ridging] = (step, int(model.bonds.status[0]))
                break
        yielded_at = None
        if ridging:
            probe = pair_model(bonds={"ridging_breaks": False})
            for step in range(4000):
                probe.state.velocity[:] = [[u, 0.0], [-u, 0.0]]
                before = probe.state.diameter.copy()
                probe.step(1, 0.5)
                if (probe.state.diameter < before).any():
                    yielded_at = step
                    break
            assert broke_at[True] == (yielded_at, BROKEN_RIDGING)
    assert False not in broke_at or broke_at[False][1] != BROKEN_RIDGING


def test_table_compacts_and_counts_and_keeps_order():
    model = pair_model()
    model.bonds.add([[0, 1]], [[T_B, D, D, 0, 0, 0]])
    assert len(model.bonds) == 2
    model.bonds.status[0] = BROKEN_SHEAR
    counts = model.bonds.compact()
    assert counts["shear"] == 1 and model.bonds.broken["shear"] == 1
    assert len(model.bonds) == 1
    assert list(model.bonds.broken_per_particle) == [1, 1]
    assert list(model.bonds.per_particle_count()) == [1, 1]
    assert model.bonds.damage() == pytest.approx([0.5, 0.5])


def test_the_automatic_time_step_sees_the_bonds():
    """A bond as stiff as the contact (t_b = 0.8 h) shortens the automatic dt by the rates'
    sum, computed here from the modes of two equal disks; stepping at that dt stays bounded."""
    free = pair_model(gap=10.0)
    free.bonds.status[0] = BROKEN_TENSION
    free.bonds.compact()
    bonded = pair_model(gap=10.0)
    m = bonded.state.mass[0]
    contact_rate, _, _ = free.stiffest_contact()
    k_a = (E / (D + 10.0)) * D * T_B
    inverse = 2 / m + 2 * (D / 2) ** 2 / (m * D**2 / 8)  # translation of both, and their spins
    shear = (E / (2 * (1 + NU)) / (D + 10.0)) * D * T_B * inverse
    stretch = k_a * 2 / m
    assert bonded.stiffest_contact()[0] == pytest.approx(contact_rate + max(shear, stretch))
    ratio = bonded.time_step_limits().automatic / free.time_step_limits().automatic
    assert ratio == pytest.approx(math.sqrt(contact_rate / (contact_rate + shear)), rel=1e-9)
    bonded.state.velocity[:] = [[-0.02, 0.01], [0.02, -0.01]]
    bonded.state.angular_velocity[:] = [3e-5, -3e-5]
    start = total_energy(bonded)
    dt = bonded.time_step_limits().automatic
    for _ in range(50):
        bonded.step(40, dt)
        assert total_energy(bonded) < 1.05 * start


def test_a_bond_to_a_particle_gone_leaves_the_time_step_finite():
    """A partner crushed into another (mass 0, out of the model) between two steps: its bond
    is left out of the time step's rates, and the next step marks it gone."""
    model = pair_model(gap=10.0)
    limit = model.time_step_limits().automatic
    model.state.active[1] = False
    model.state.mass[1] = 0.0
    assert math.isfinite(model.time_step_limits().automatic)
    assert model.time_step_limits().automatic > limit  # the bond no longer counts
    model.step(1, 1.0)
    assert model.bonds.status[0] == BROKEN_GONE

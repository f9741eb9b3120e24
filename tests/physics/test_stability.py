"""The automatic time step follows the contacts that can occur, and is refreshed within a batch.

dt = T_bc/20 of the stiffest *candidate* contact (pairs within the Verlet skin, particles near
a wall), Eq. (10); a batch stops early when a rebuild or ridging may have made a contact stiffer
than STIFFNESS_MARGIN above the one its dt was chosen for (docs/model.md, Sec. 5).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from floedem import Model, ParticleState, StabilityError, SurfaceTilt, Walls
from floedem.physics.stability import candidate_rates
from floedem.physics.timestep import (
    DEFAULT_STEPS_PER_CONTACT,
    STIFFNESS_MARGIN,
    binary_contact_time,
    stability_limit,
)
from floedem.simulation import Simulation
from tests.conftest import parameters

PUSH = 0.01
"""Acceleration (m/s^2) of the tilt that presses particles onto the wall at y = 0."""


def contact_rate(model: Model, h: float, n: float, m_star: float, plastic_bound: bool) -> float:
    """K_n/m* of Eq. (5) for pair values h, N; with ``plastic_bound`` the factor is 1."""
    p = model.parameters
    factor = 1.0 if plastic_bound else (n / p.ice.max_concentration) ** p.contact.stiffness_exponent
    return p.contact.elastic_modulus * h * factor / m_star


def segment_distance(point: np.ndarray, segment: np.ndarray) -> float:
    """Distance from a point to a segment (x0, y0, x1, y1)."""
    a, b = segment[:2], segment[2:4]
    t = np.clip(np.dot(point - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
    return float(np.hypot(*(point - (a + t * (b - a)))))


def brute_force_candidates(model: Model) -> tuple[float, set[int], np.ndarray]:
    """Largest K_n/m* over all pairs and walls within the skin, by testing every one: the
    rate, its particles {i, j} ({i, -1} at a wall) and each particle's largest (0: none)."""
    s = model.state
    skin = model.contacts.skin
    plastic = model.parameters.plasticity.enabled
    each = np.zeros(s.size)
    best, who = 0.0, set()
    act = np.flatnonzero(s.active)
    for i in act:
        for j in act:
            gap = np.hypot(*(s.position[j] - s.position[i]))
            if j != i and gap < 0.5 * (s.diameter[i] + s.diameter[j]) + skin:
                m_star = s.mass[i] * s.mass[j] / (s.mass[i] + s.mass[j])
                h = 0.5 * (s.thickness[i] + s.thickness[j])
                n = 0.5 * (s.concentration[i] + s.concentration[j])
                each[i] = max(each[i], contact_rate(model, h, n, m_star, plastic))
                if each[i] > best:
                    best, who = each[i], {int(i), int(j)}
        near = [segment_distance(s.position[i], seg) for seg in model.segments]
        if near and min(near) < 0.5 * s.diameter[i] + skin:
            rate = contact_rate(model, s.thickness[i], s.concentration[i], s.mass[i], plastic)
            each[i] = max(each[i], rate)
            if rate > best:
                best, who = rate, {int(i), -1}
    return best, who, each


def random_pack(rng: np.random.Generator, plastic: bool, n: int = 90) -> Model:
    """A polydisperse pack with random h and N in a box, some particles at its walls."""
    position = rng.uniform(0.0, 8000.0, (n, 2))
    diameter = rng.uniform(200.0, 1200.0, n)
    state = ParticleState.from_floes(
        position, diameter, rng.uniform(0.5, 1.0, n), rng.uniform(0.1, 2.0, n)
    )
    walls = Walls.box(-300.0, -300.0, 8300.0, 8300.0)
    return Model(state, parameters(plastic=plastic), walls=walls, skin=250.0)


@pytest.mark.parametrize("plastic", [True, False])
def test_stiffest_candidate_equals_brute_force(rng: np.random.Generator, plastic: bool) -> None:
    model = random_pack(rng, plastic)
    expected, who, each = brute_force_candidates(model)
    assert (each > 0).sum() > 40 and who  # most particles have candidates
    rate, i, j = model.stiffest_contact()
    assert rate == pytest.approx(expected, rel=1e-12)
    assert {i, j} == who
    np.testing.assert_allclose(per_particle_rates(model, math.inf)[0], each, rtol=1e-12)
    # inactive particles make no contact: drop the stiffest one and its partner
    for k in who - {-1}:
        model.state.active[k] = False
    model.rebuild()
    expected, who, each = brute_force_candidates(model)
    rate, i, j = model.stiffest_contact()
    assert rate == pytest.approx(expected, rel=1e-12)
    assert {i, j} == who
    np.testing.assert_allclose(per_particle_rates(model, math.inf)[0], each, rtol=1e-12)
    limits = model.time_step_limits()
    zeta = model.constants.damping_ratio
    assert limits.contact_time == pytest.approx(binary_contact_time(expected, 1.0, zeta), 1e-12)


def per_particle_rates(model: Model, limit: float) -> tuple[np.ndarray, np.ndarray]:
    """The kernel's per-particle largest K_n/m* and threshold thickness for ``limit``."""
    s, c = model.state, model.contacts
    rates, thresholds = np.zeros(s.size), np.zeros(s.size)
    candidate_rates(
        s.mass, s.thickness, s.concentration, s.active, c.partners, c.counts, c.lists[4],
        model.constants, limit, rates, thresholds,
    )  # fmt: skip
    return rates, thresholds


def test_threshold_thickness_keeps_every_candidate_below_the_limit(
    rng: np.random.Generator,
) -> None:
    """Every particle thickened to its threshold at once: no candidate exceeds the limit."""
    model = random_pack(rng, plastic=True)
    before = model.stiffest_contact()[0]
    limit = (1.0 + STIFFNESS_MARGIN) * before
    _, thresholds = per_particle_rates(model, limit)
    has = np.isfinite(thresholds)
    assert has.sum() > 40 and (thresholds[has] > model.state.thickness[has]).all()
    model.state.thickness[has] = thresholds[has]
    after = model.stiffest_contact()[0]
    assert before < after <= limit * (1.0 + 1e-12)


def test_no_candidate_falls_back_to_an_equal_twin() -> None:
    """Far-apart particles and no wall: each particle against a copy of itself (m* = m/2)."""
    state = ParticleState.from_floes(
        [[0.0, 0.0], [1e4, 0.0], [2e4, 0.0]], [1000.0, 600.0, 800.0], 0.8, [0.2, 0.5, 0.3]
    )
    model = Model(state, parameters(plastic=False))
    rates = [
        contact_rate(model, state.thickness[k], 0.8, 0.5 * state.mass[k], False) for k in range(3)
    ]
    rate, i, j = model.stiffest_contact()
    assert (i, j) == (int(np.argmax(rates)), int(np.argmax(rates)))
    assert rate == pytest.approx(max(rates), rel=1e-12)


def small_at_wall_model(big_behind: bool) -> tuple[Model, float]:
    """A 100 m particle at a wall and a thick 3 km one, far away or right behind it.

    Returns the model and the old bound's rate: largest h anywhere with the lightest mass,
    K_n/m* = E h_max / (m_min / 2).
    """
    small = [0.0, 49.0]  # 1 m into the wall at y = 0
    big = [0.0, 100.0 + 1500.0 - 1.0] if big_behind else [20e3, 8e3]
    state = ParticleState.from_floes([small, big], [100.0, 3000.0], [0.8, 1.0], [0.2, 3.0])
    walls = Walls().add_polyline([(-5e4, 0.0), (5e4, 0.0)])
    model = Model(state, parameters(plastic=True), walls=walls)
    old = contact_rate(model, 3.0, 1.0, 0.5 * state.mass[0], True)
    return model, old


@pytest.mark.parametrize("big_behind", [False, True])
def test_dt_is_that_of_the_contacts_that_exist(big_behind: bool) -> None:
    model, old_rate = small_at_wall_model(big_behind)
    s = model.state
    small_at_wall = contact_rate(model, 0.2, 0.8, s.mass[0], True)
    pair = contact_rate(model, 1.6, 0.9, s.mass[0] * s.mass[1] / (s.mass[0] + s.mass[1]), True)
    expected = max(small_at_wall, pair) if big_behind else small_at_wall
    zeta = model.constants.damping_ratio
    dt = model.time_step_limits().automatic
    assert dt == pytest.approx(
        binary_contact_time(expected, 1.0, zeta) / DEFAULT_STEPS_PER_CONTACT, rel=1e-12
    )
    old_dt = binary_contact_time(old_rate, 1.0, zeta) / DEFAULT_STEPS_PER_CONTACT
    # far: sqrt((E 3 / (m/2)) / (E 0.2 / m)) = sqrt(30) times larger; behind: the pair's mean
    # h = 1.6 m with m* ~ m: sqrt(6 / 1.6) = 1.94 times larger
    assert dt / old_dt == pytest.approx(math.sqrt(old_rate / expected), rel=1e-12)
    assert dt > (5.4 if not big_behind else 1.9) * old_dt


def pressed_model(pair: bool) -> Model:
    """One fully packed 1 km particle (or two stacked) pressed hard onto a wall: it ridges."""
    floes = [[0.0, 500.0], [0.0, 1500.0]] if pair else [[0.0, 500.0]]
    state = ParticleState.from_floes(floes, 1000.0, 1.0, 0.2)
    walls = Walls().add_polyline([(-1e5, 0.0), (1e5, 0.0)])
    tilt = SurfaceTilt("gradient", (0.0, PUSH / 9.81))
    return Model(state, parameters(plastic=True), walls=walls, tilt=tilt)


def touching_rate(model: Model) -> float:
    """Largest K_n/m* over the contacts that touch now (actual N), by numpy; 0 if none."""
    s = model.state
    act = np.flatnonzero(s.active)
    best = 0.0
    for i in act:
        if s.position[i, 1] < 0.5 * s.diameter[i]:  # the wall y = 0
            best = max(
                best, contact_rate(model, s.thickness[i], s.concentration[i], s.mass[i], False)
            )
        for j in act[act > i]:
            if np.hypot(*(s.position[j] - s.position[i])) < 0.5 * (s.diameter[i] + s.diameter[j]):
                m_star = s.mass[i] * s.mass[j] / (s.mass[i] + s.mass[j])
                h = 0.5 * (s.thickness[i] + s.thickness[j])
                n = 0.5 * (s.concentration[i] + s.concentration[j])
                best = max(best, contact_rate(model, h, n, m_star, False))
    return best


def record_batches(model: Model) -> list[tuple[int, int, float, float]]:
    """Wrap ``model.step`` to log (steps asked, steps done, dt, start time) of every batch."""
    log = []
    step = model.step

    def logged(nsteps: int, dt: float, time: float = 0.0, stiffness_bound=None) -> int:
        done = step(nsteps, dt, time, stiffness_bound=stiffness_bound)
        log.append((nsteps, done, dt, time))
        return done

    model.step = logged
    return log


def replay(log: list, pair: bool, check) -> Model:
    """Step a fresh copy one step at a time with the logged dts, calling ``check(model, dt)``
    before each step (same steps, same bits as the batches)."""
    model = pressed_model(pair)
    for _, done, dt, time in log:
        for k in range(done):
            check(model, dt)
            assert model.step(1, dt, time + k * dt) == 1
    return model


@pytest.mark.parametrize("pair", [False, True])
def test_batch_is_cut_as_ridging_stiffens_contacts(pair: bool) -> None:
    model = pressed_model(pair)
    log = record_batches(model)
    stats = Simulation(model, stop_time=400.0, batch_steps=1000).run()
    assert model.state.thickness.max() > 3 * 0.2  # it did ridge, K_n at least 3x
    asked, done, first_dt, _ = log[0]
    assert done < asked  # the first batch was cut short
    assert stats.extra["stiffened_batches"] >= 1
    assert min(dt for _, _, dt, _ in log) < first_dt / 1.6  # and dt shrank

    zeta = model.constants.damping_ratio
    worst = []

    def check(m: Model, dt: float) -> None:
        rate = touching_rate(m)
        if rate > 0.0:
            t_bc = binary_contact_time(rate, 1.0, zeta)
            worst.append(dt / t_bc)
            assert dt <= t_bc / 10.0

    again = replay(log, pair, check)
    np.testing.assert_array_equal(again.state.thickness, model.state.thickness)
    np.testing.assert_array_equal(again.state.position, model.state.position)
    assert len(worst) > 100
    # every step is within the margin of T_bc/20 of every touching contact
    bound = math.sqrt(1.0 + STIFFNESS_MARGIN) / DEFAULT_STEPS_PER_CONTACT
    assert max(worst) <= bound * (1.0 + 1e-12)


def test_user_dt_refused_once_ridging_makes_it_unstable() -> None:
    model = pressed_model(pair=False)
    dt = 0.7 * model.time_step_limits().unstable
    log = record_batches(model)
    with pytest.warns(Warning, match="coarser"):
        sim = Simulation(model, dt=dt, stop_time=2000.0, batch_steps=1000)
    with pytest.raises(StabilityError, match=r"at t = .* s \(step \d+\).*particle 0 at a wall"):
        sim.run()
    assert 0.0 < sim.clock.time < 2000.0
    zeta = model.constants.damping_ratio

    def check(m: Model, step_dt: float) -> None:  # no step was run while unstable
        rate = touching_rate(m)
        if rate > 0.0:
            assert step_dt <= stability_limit(rate, 1.0, zeta)

    replay(log, False, check)


def test_direct_step_calls_keep_doing_every_step() -> None:
    model = pressed_model(pair=False)
    dt = model.time_step_limits().automatic
    assert model.step(100, dt) == 100  # h grows 45% meanwhile
    assert model.state.thickness[0] > 1.4 * 0.2
    # with a bound, the same state stops early as ridging goes on
    assert model.step(100, dt, 100 * dt, stiffness_bound=model.stiffest_contact()[0]) < 100

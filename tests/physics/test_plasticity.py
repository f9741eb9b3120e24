"""Plastic limit and particle deformation, Eqs. (3), (9) and Sec. 2.3."""

from __future__ import annotations

import math

import numpy as np
import pytest

from floedem import FunctionField, Model, ParticleState, Walls
from floedem.analysis.diagnostics import pair_forces
from floedem.parameters import PlasticityParameters
from floedem.simulation import IterationInterval, Simulation

from ..conftest import parameters

RHO_I = 917.0
RHO_W = 1017.0
G = 9.81
PHI = 46.0
J = 15.0


def plastic_limit(h: float, n: float, d: float) -> float:
    """F_p = h N D sigma_p with sigma_p = tan^2(pi/4+phi/2)(1-rho_i/rho_w)(rho_i g h/2) N^j."""
    k_p = math.tan(math.pi / 4 + math.radians(PHI) / 2) ** 2
    sigma = k_p * (1 - RHO_I / RHO_W) * RHO_I * G * h / 2 * n**J
    return h * n * d * sigma


@pytest.mark.parametrize("reading", ["continuum", "paper-literal"])
def test_pressed_pair_yields_then_thickens(reading: str) -> None:
    """Two equal particles pressed together: the force is capped at F_p, whose contact length is
    the undeformed width (continuum) or the current mean diameter (paper-literal)."""
    speed = 0.32
    pos = np.array([[-500.0, 0.0], [500.0, 0.0]])
    state = ParticleState.from_floes(pos, 1000.0, 0.8, 0.2)
    current = FunctionField(lambda x, y, t: (-speed * np.sign(x), 0.0 * y))
    params = parameters(plastic=True, water_drag=0.0045, reading=reading)
    model = Model(state, params, current=current)
    m0 = state.mass.copy()
    assert 0.8 * math.pi / 4 * 1e6 * RHO_W * 0.0045 * speed**2 > plastic_limit(0.2, 1.0, 894.0)
    history = []

    def record(sim: Simulation) -> None:
        s = sim.model.state
        force, _, demand = sim.model.contact_forces()
        h = s.thickness.mean()
        n = s.concentration.mean()
        d = s.diameter.mean() if reading == "paper-literal" else 1000.0
        history.append(
            (
                np.hypot(*force[0]),
                plastic_limit(h, n, d),
                demand[0],
                *s.diameter,
                *s.concentration,
                *s.thickness,
            )
        )

    sim = Simulation(model, stop_iteration=6000)
    sim.add_callback(record, IterationInterval(1))
    sim.run()
    h = np.array(history)
    force, limit, demand = h[:, 0], h[:, 1], h[:, 2]
    diameter, conc, thick = h[:, 3:5], h[:, 5:7], h[:, 7:9]
    # the normal force never exceeds F_p, and equals it while the contact yields
    assert np.all(force <= limit * (1 + 1e-12))
    yielding = demand > 0
    assert yielding.sum() > 50
    assert np.allclose(force[yielding], limit[yielding], rtol=1e-12)
    # both shrink alike (symmetric), and only shrink
    assert np.all(np.diff(diameter[:, 0]) <= 0)
    assert np.array_equal(diameter[:, 0], diameter[:, 1])
    assert diameter[-1, 0] < (0.85 if reading == "paper-literal" else 0.95) * 1000.0
    # N reaches N_max = 1 before h grows; h grows afterwards
    grown = thick[:, 0] > 0.2 * (1 + 1e-12)
    assert grown.any() and not grown.all()
    assert np.all(conc[grown, 0] == 1.0)
    assert np.all(thick[~grown, 0] == 0.2)
    assert thick[-1, 0] > 0.25
    # mass is conserved to round-off: m = rho_i h N pi D^2/4 at every step
    mass = RHO_I * thick * conc * math.pi / 4 * diameter**2
    assert np.max(np.abs(mass / m0 - 1)) < 1e-12
    assert np.array_equal(model.state.mass, m0)


def test_no_plasticity_means_no_deformation() -> None:
    pos = np.array([[-500.0, 0.0], [500.0, 0.0]])
    state = ParticleState.from_floes(pos, 1000.0, 0.8, 0.2)
    current = FunctionField(lambda x, y, t: (-0.32 * np.sign(x), 0.0 * y))
    model = Model(state, parameters(plastic=False, water_drag=0.0045), current=current)
    Simulation(model, stop_iteration=500).run()
    assert np.all(state.diameter == 1000.0)
    assert np.all(state.concentration == 0.8)


@pytest.mark.parametrize("overlap", [0.5, 5.0])
def test_plastic_demand_pair_splits_wall_takes_all(overlap: float) -> None:
    """delta_p = delta - F_p/K_n: half to each particle of a pair, all of it against a wall."""
    h, n, d = 0.2, 0.9, 1000.0
    k_n = 1e7 * h * n**J
    f_p = plastic_limit(h, n, d)
    expected = overlap - f_p / k_n
    assert expected > 0
    pair = ParticleState.from_floes([[0.0, 0.0], [d - overlap, 0.0]], d, n, h)
    _, _, demand = Model(pair, parameters(plastic=True)).contact_forces()
    assert demand == pytest.approx([expected / 2, expected / 2], rel=1e-9)
    single = ParticleState.from_floes([[0.0, d / 2 - overlap]], d, n, h)
    walls = Walls().add_polyline([(-1e5, 0.0), (1e5, 0.0)])
    force, _, demand = Model(single, parameters(plastic=True), walls=walls).contact_forces()
    assert demand[0] == pytest.approx(expected, rel=1e-9)
    assert force[0, 1] == pytest.approx(f_p, rel=1e-12)


def test_several_yielding_contacts_take_the_largest_demand() -> None:
    """A particle squeezed by two neighbours shrinks by the larger demand, not the sum."""
    h, n, d = 0.2, 0.9, 1000.0
    pos = [[0.0, 0.0], [-(d - 2.0), 0.0], [d - 4.0, 0.0]]
    state = ParticleState.from_floes(pos, d, n, h)
    _, _, demand = Model(state, parameters(plastic=True)).contact_forces()
    elastic = plastic_limit(h, n, d) / (1e7 * h * n**J)
    assert demand[0] == pytest.approx((4.0 - elastic) / 2, rel=1e-9)
    assert demand[1] == pytest.approx((2.0 - elastic) / 2, rel=1e-9)


K_P_GAMMA = math.tan(math.pi / 4 + math.radians(PHI) / 2) ** 2 * (1 - RHO_I / RHO_W) * RHO_I * G / 2


@pytest.mark.parametrize("reading", ["continuum", "paper-literal"])
def test_wall_contact_length_is_the_undeformed_width(reading: str) -> None:
    """A ridged particle (D < W) at a wall yields at h N W sigma_p (continuum) or h N D sigma_p
    (paper-literal): the width is what carries the load of the strip behind it."""
    h, d, w = 0.8, 500.0, 1000.0
    state = ParticleState.from_floes([[0.0, d / 2 - 3.0]], d, 1.0, h)
    state.width[:] = w
    walls = Walls().add_polyline([(-1e5, 0.0), (1e5, 0.0)])
    model = Model(state, parameters(plastic=True, reading=reading), walls=walls)
    force, _, demand = model.contact_forces()
    length = w if reading == "continuum" else d
    assert force[0, 1] == pytest.approx(plastic_limit(h, 1.0, length), rel=1e-12)
    assert demand[0] == pytest.approx(3.0 - plastic_limit(h, 1.0, length) / (1e7 * h), rel=1e-9)


def test_pair_contact_length_is_the_smaller_width() -> None:
    """Between unequal particles the contact is no wider than the narrower one."""
    h, n = 0.3, 1.0
    d_small, d_big = 400.0, 1200.0
    gap = 0.5 * (d_small + d_big) - 5.0
    state = ParticleState.from_floes([[0.0, 0.0], [gap, 0.0]], [d_small, d_big], n, h)
    force, _, _ = Model(state, parameters(plastic=True)).contact_forces()
    assert -force[0, 0] == pytest.approx(plastic_limit(h, n, d_small), rel=1e-12)
    assert force[1, 0] == pytest.approx(plastic_limit(h, n, d_small), rel=1e-12)


@pytest.mark.parametrize(
    ("reading", "h_i", "h_j"), [("continuum", 0.2, 0.6), ("paper-literal", 0.2, 0.6)]
)
def test_plastic_overlap_shared_by_strength(reading: str, h_i: float, h_j: float) -> None:
    """The thinner (weaker) side takes the larger share of delta_p, in inverse proportion to its
    own plastic limit h^2 N (N/N_max)^j; paper-literal: half each."""
    d, overlap = 1000.0, 4.0
    state = ParticleState.from_floes([[0.0, 0.0], [d - overlap, 0.0]], d, 1.0, [h_i, h_j])
    _, _, demand = Model(state, parameters(plastic=True, reading=reading)).contact_forces()
    h = 0.5 * (h_i + h_j)
    plastic = overlap - plastic_limit(h, 1.0, d) / (1e7 * h)
    assert plastic > 0
    share_i = h_j**2 / (h_i**2 + h_j**2) if reading == "continuum" else 0.5
    assert demand[0] == pytest.approx(share_i * plastic, rel=1e-9)
    assert demand[1] == pytest.approx((1 - share_i) * plastic, rel=1e-9)
    assert demand[0] + demand[1] == pytest.approx(plastic, rel=1e-9)


@pytest.mark.parametrize("reading", ["continuum", "paper-literal"])
def test_crushed_particle_merges_into_its_partner(reading: str) -> None:
    """A yielding particle below merge_ratio of its partner's D is crushed into it: the total
    mass, the total momentum and the partner's diameter are kept, m = rho_i h N pi D^2/4 holds."""
    d_small, d_big = 100.0, 1000.0
    gap = 0.5 * (d_small + d_big) - 4.0
    velocity = np.array([[0.3, 0.1], [-0.2, 0.05]])
    state = ParticleState.from_floes(
        [[0.0, 0.0], [gap, 0.0]], [d_small, d_big], 0.9, 0.3, velocity=velocity
    )
    model = Model(state, parameters(plastic=True, reading=reading))
    twin_state = state.copy()
    twin_params = parameters(plastic=True, reading=reading)
    twin_params = twin_params.model_copy(
        update={"plasticity": twin_params.plasticity.model_copy(update={"merge_ratio": 0.0})}
    )
    twin = Model(twin_state, twin_params)
    mass0 = state.mass.sum()
    momentum0 = model.momentum()
    model.step(1, 0.01)
    twin.step(1, 0.01)
    big0 = (twin_state.diameter[1], twin_state.concentration[1], twin_state.thickness[1])
    if reading == "paper-literal":
        assert state.active.all()
        return
    assert not state.active[0] and state.mass[0] == 0.0
    assert state.mass.sum() == pytest.approx(mass0, rel=1e-15)
    assert model.momentum() == pytest.approx(momentum0, rel=1e-12)
    assert state.diameter[1] == big0[0]
    assert state.concentration[1] > big0[1] and state.thickness[1] == big0[2]
    assert twin_state.active.all()
    expected = RHO_I * state.thickness[1] * state.concentration[1] * math.pi / 4 * big0[0] ** 2
    assert state.mass[1] == pytest.approx(expected, rel=1e-12)


def test_no_merge_between_similar_sizes() -> None:
    """Particles within merge_ratio of each other's size ridge, they are not crushed."""
    d = np.array([600.0, 1000.0])
    state = ParticleState.from_floes([[0.0, 0.0], [800.0 - 4.0, 0.0]], d, 0.9, 0.3)
    model = Model(state, parameters(plastic=True))
    _, _, demand = model.contact_forces()
    assert demand[0] > 0
    model.step(1, 0.01)
    assert state.active.all()


def _cell_parameters():
    p = parameters(plastic=True)
    return p.model_copy(
        update={"plasticity": PlasticityParameters(enabled=True, contact_length="cell")}
    )


def test_cell_contact_length_is_the_shared_power_cell_edge() -> None:
    """Four equal disks in a hexagonal patch: the edge the cells of 0 and 1 share runs between
    the circumcentres of the two triangles (0, 1, 2) and (0, 1, 3), d / sqrt(3) long, and a
    yielding contact carries h N (d / sqrt 3) sigma_p; the edge to 2, which has 3 on no side,
    is cut by 1 on one side only."""
    h, d_disk, d = 0.5, 1000.0, 990.0
    s3 = math.sqrt(3.0)
    xy = [[0.0, 0.0], [d, 0.0], [d / 2, d * s3 / 2], [d / 2, -d * s3 / 2]]
    state = ParticleState.from_floes(xy, d_disk, 1.0, h)
    model = Model(state, _cell_parameters())
    i, j, f = pair_forces(model)
    force = {(a, b): math.hypot(*v) for a, b, v in zip(i, j, f, strict=True)}
    assert force[(0, 1)] == pytest.approx(plastic_limit(h, 1.0, d / s3), rel=1e-9)
    # 0-2: cut by 1's radical line at the circumcentre of (0, 1, 2), open on the far side up to
    # half the width W = D from the line of centres
    assert force[(0, 2)] == pytest.approx(
        plastic_limit(h, 1.0, d / (2 * s3) + d_disk / 2), rel=1e-9
    )
    # 2 and 3 do not touch
    assert (2, 3) not in force


def test_cell_contact_length_at_a_wall_is_the_particles_share_of_it() -> None:
    """Three equal disks in a row pressed on a wall, spacing s: the middle one's cell meets the
    wall over s, an end one's over s/2 inside and W/2 outside."""
    h, d_disk, s = 0.6, 1000.0, 950.0
    y = d_disk / 2 - 4.0
    state = ParticleState.from_floes([[-s, y], [0.0, y], [s, y]], d_disk, 1.0, h)
    walls = Walls().add_polyline([(-1e5, 0.0), (1e5, 0.0)])
    force, _, _ = Model(state, _cell_parameters(), walls=walls).contact_forces()
    assert force[1, 1] == pytest.approx(plastic_limit(h, 1.0, s), rel=1e-9)
    assert force[0, 1] == pytest.approx(plastic_limit(h, 1.0, s / 2 + d_disk / 2), rel=1e-9)
    assert force[2, 1] == pytest.approx(force[0, 1], rel=1e-12)


def test_cell_contact_length_of_a_lone_pair_is_the_smaller_width() -> None:
    """With nothing beside it, a pair's cell edge is capped by the narrower undeformed width."""
    h = 0.3
    d_small, d_big = 400.0, 1200.0
    gap = 0.5 * (d_small + d_big) - 5.0
    state = ParticleState.from_floes([[0.0, 0.0], [gap, 0.0]], [d_small, d_big], 1.0, h)
    force, _, _ = Model(state, _cell_parameters()).contact_forces()
    assert force[1, 0] == pytest.approx(plastic_limit(h, 1.0, d_small), rel=1e-12)
    assert force[0, 0] == -force[1, 0]


def test_cell_contact_forces_are_equal_and_opposite(rng) -> None:
    """A jittered, overlapping pack of unequal disks: each pair's cell edge is computed once
    from the lower index, so the contact forces cancel and the total force is zero."""
    n = 60
    xy = np.stack(np.meshgrid(np.arange(10.0), np.arange(6.0)), -1).reshape(-1, 2) * 900.0
    xy += rng.uniform(-60.0, 60.0, xy.shape)
    state = ParticleState.from_floes(xy, rng.uniform(800.0, 1100.0, n), 1.0, 0.4)
    force, _, demand = Model(state, _cell_parameters()).contact_forces()
    assert np.count_nonzero(demand) > 10  # many contacts yield, so the edge matters
    scale = np.abs(force).max()
    assert np.abs(force.sum(axis=0)).max() < 1e-12 * scale * n

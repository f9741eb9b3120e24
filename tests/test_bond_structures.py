"""Bonded structures (floedem.bonds, physics/bonds.py) against structural mechanics: a cantilever
of bonded disks against the discrete chain and Euler-Bernoulli, and a bonded triangular lattice
under uniaxial stress against its effective modulus (Hopkins, Frankenstein & Thorndike 2004,
J. Geophys. Res. 109:C10019, bonded sea-ice lattices).

Every expected value is derived here from the parallel-bond law (Potyondy & Cundall 2004) as the
module's docstring states it, not read from a run: a bond of thickness t_b, width w and length L
(the distance at formation) has section A = w t_b, I = t_b w^3 / 12 and stiffnesses per area
k_n = E / L, k_s = G / L, G = E / (2 (1 + nu)); so it is an axial spring K_n = k_n A (N/m), a
shear spring K_s = k_s A (N/m) between its two end points and a rotational spring
k_theta = k_n I = E I / L (N m / rad) between its two ends' rotations. Its end points sit on the
line of centres, splitting it in proportion to the diameters (at a coast: on the coast).

Strengths are set far above the loads (no bond breaks) and the particles are 1e-3 D apart, so
that no contact acts; rotation is on (the default).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from floedem import Model, ModelParameters, ParticleState, UniformField, Walls
from floedem.bonds import B_FN, B_FS, B_M, INTACT

D = 1000.0  # particle diameter (m)
GAP = 1.0e-3 * D  # gap between neighbours (and to the coast) at formation (m)
S = D + GAP  # centre spacing (m)
H = 1.0  # floe thickness (m)
T_B = 0.5  # bond thickness (m)
WIDTH = D  # bond width (m)
E = 1.0e7  # bond (and contact) Young's modulus (Pa)
NU = 0.3  # bond Poisson ratio: G = E / (2 (1 + nu))
G = E / (2.0 * (1.0 + NU))
AREA = WIDTH * T_B
INERTIA = T_B * WIDTH**3 / 12.0
UNBREAKABLE = {"flexural_strength": 1.0e12, "poisson_ratio": NU}


def bond_rows(count: int, length: float) -> np.ndarray:
    """Values of ``count`` new unloaded bonds of the given length (``BOND_VALUE_NAMES``)."""
    return np.tile([T_B, WIDTH, length, 0.0, 0.0, 0.0], (count, 1))


def bond_period(mass: float, length: float = S) -> float:
    """sqrt(m / (k_n A)) of a particle on one bond of length ``length`` (s)."""
    return math.sqrt(mass / (E * AREA / length))


# ------------------------------------------------------------------------------ cantilever --


def chain_deflection(x, hinge, length, load):
    """Static deflection of a chain of rigid disks joined by bonds (the exact discrete sum).

    Disk m (centre x[m]) is joined to disk m - 1 (or, for m = 0, to the clamp) by bond m, whose
    end points meet at ``hinge[m]`` (the mid-point of the centres; for the clamp, the coast at
    x = 0) and whose formation length is ``length[m]``; each disk carries ``load`` (N) across
    the row. The chain is statically determinate: bond m carries the shear of the disks beyond
    it, V_m = load (N - m), and the moment about its point, M_m = load sum_{k>=m} (x_k -
    hinge_m). Its rotational spring k_n I = E I / L_m opens by dtheta_m = M_m L_m / (E I), its
    shear spring K_s = G A / L_m slides by ds_m = V_m L_m / (G A); the disks beyond turn and
    move rigidly with it. So, for small rotations, disk m turns by theta_m = sum_{k<=m}
    dtheta_k and its centre moves by y_m = sum_{k<=m} [dtheta_k (x_m - hinge_k) + ds_k].

    Returns (y, theta, shear V, moment M) per disk/bond.
    """
    n = len(x)
    shear = load * (n - np.arange(n))
    moment = np.array([load * np.sum(x[m:] - hinge[m]) for m in range(n)])
    turn = moment * length / (E * INERTIA)
    slide = shear * length / (G * AREA)
    y = np.array(
        [np.sum(turn[: m + 1] * (x[m] - hinge[: m + 1]) + slide[: m + 1]) for m in range(n)]
    )
    return y, np.cumsum(turn), shear, moment


def test_cantilever_matches_the_chain_and_euler_bernoulli():
    """A row of N = 20 bonded disks along x, the first bonded to a coast on x = 0 (the clamp),
    under a uniform wind across the row: the static deflection against the discrete chain
    (within 2%) and the tip's against Euler-Bernoulli (within 5%).

    The chain as a beam: the disks are rigid, so all compliance sits in the joints, one per
    spacing s = D + gap. A joint's rotational spring k_theta = E I / L with L = s opens by
    M / k_theta, i.e. the chain bends by M / (k_theta s) per length: a beam of
    EI_beam = k_theta s = E I (I = t_b w^3 / 12, the bond's). Likewise its shear spring
    K_s = G A / s slides by V / K_s per spacing: a shear rigidity GA_beam = K_s s = G A. The
    clamp's bond, of length s/2 (D/2 + gap), is a joint of half the compliance at x = 0: with
    it the discrete bending sum is the trapezoidal rule of the continuum integral. A load P per
    disk is q = P / s per length over l = N s (the disks fill [0, l]), so the continuum free end
    deflects delta = q l^4 / (8 E I) (Euler-Bernoulli) + q l^2 / (2 G A) (the Timoshenko shear
    term, (E/G) w^2 / (3 l^2) = 0.2% of it here); the chain's free end (the last disk's outer
    edge, at x = l) deflects (1 + 1/N^2) times the bending part plus the same shear part.

    The load: at rest a particle in a wind U with no current feels exactly
    rho_a C_a (pi D^2 / 4) U^2 (the water drag vanishes at v = 0). A small U with a large C_a
    gives the wanted load with a strong linearised air drag 2 rho_a C_a A_p U, a mass-
    proportional damping: it damps every mode at the rate c / 2m, set to 0.8 of the first
    bending frequency, so that the chain settles in some ten 1/omega_1.
    """
    n = 20
    x = D / 2 + GAP + S * np.arange(n)
    l = n * S
    hinge = np.concatenate([[0.0], 0.5 * (x[:-1] + x[1:])])
    length = np.concatenate([[D / 2 + GAP], np.full(n - 1, S)])

    state = ParticleState.from_floes(np.column_stack([x, np.zeros(n)]), D, 1.0, H)
    mass = state.mass[0]
    ice = ModelParameters().ice
    # the load for a tip deflection of 5e-4 l (small rotations), and a wind to give it
    ei = E * INERTIA
    delta_eb = 5.0e-4 * l
    q = 8.0 * ei * delta_eb / l**4
    load = q * S
    omega_1 = 1.875104**2 * math.sqrt(ei / (mass / S * l**4))  # first cantilever mode
    wind = load / (0.8 * mass * omega_1)  # c / (2 m) = load / (U m) = 0.8 omega_1
    air_drag = load / (ice.air_density * 0.25 * math.pi * D**2 * wind**2)
    params = ModelParameters(
        drag={"air_drag_coefficient": air_drag, "water_drag_coefficient": 0.0},
        contact={"elastic_modulus": E, "rotation": True},
        bonds={**UNBREAKABLE, "damping_ratio": 0.5},
    )
    model = Model(
        state,
        params,
        walls=Walls(np.array([[0.0, -5.0 * D, 0.0, 5.0 * D]])),
        wind=UniformField(0.0, wind),
        current=UniformField(0.0, 0.0),
    )
    ends = np.array([[0, -1]] + [[m - 1, m] for m in range(1, n)])
    model.bonds.add(ends, np.concatenate([bond_rows(1, D / 2 + GAP), bond_rows(n - 1, S)]))

    # the clamp's bond is the stiffest: dt = 1/20 of its particle's bond period
    dt = bond_period(mass, D / 2 + GAP) / 20.0
    theta = np.zeros(n)  # the disks' rotations, integrated step by step
    previous = np.inf
    for _ in range(400):
        for _ in range(500):
            model.step(1, dt)
            theta += model.state.angular_velocity * dt
        tip = model.state.position[-1, 1]
        if abs(tip - previous) < 1e-7 * delta_eb:
            break
        previous = tip
    else:
        raise AssertionError("the cantilever did not settle")
    assert np.abs(model.state.velocity).max() < 1e-5 * delta_eb * omega_1
    assert (model.bonds.status == INTACT).all()
    gaps = np.diff(model.state.position[:, 0])
    assert gaps.min() > D and model.state.position[0, 0] > D / 2  # no contact acted

    y_chain, theta_chain, shear, moment = chain_deflection(x, hinge, length, load)
    y = model.state.position[:, 1]
    edge = y[-1] + theta[-1] * (l - x[-1])  # the free end, on the last disk at x = l
    edge_chain = y_chain[-1] + theta_chain[-1] * (l - x[-1])
    # the discrete chain, disk by disk and at the free end
    assert np.abs(y - y_chain).max() < 0.02 * y_chain[-1]
    assert np.abs(theta - theta_chain).max() < 0.02 * theta_chain[-1]
    assert edge == pytest.approx(edge_chain, rel=0.02)
    # the continuum beam: Euler-Bernoulli's tip (Timoshenko's shear term is 0.2% of it)
    assert edge == pytest.approx(delta_eb, rel=0.05)
    assert edge_chain == pytest.approx(
        delta_eb * (1 + 1 / n**2) + q * l**2 / (2 * G * AREA), rel=1e-3
    )
    # the bonds carry the statically determinate forces (on i; the clamp's i is disk 0, its
    # t points along -y and its partner, the coast, does not turn)
    values = model.bonds.values
    assert values[:, B_FS] == pytest.approx(shear, rel=0.01)
    assert values[:, B_M] == pytest.approx(np.concatenate([[-1.0], np.ones(n - 1)]) * moment,
                                           rel=0.01)  # fmt: skip
    assert np.abs(values[:, B_FN]).max() < 1e-2 * shear[0]


# ---------------------------------------------------------------------------------- lattice --


def voigt_basis() -> np.ndarray:
    """The strain tensors of the Voigt unit strains (eps_xx, eps_yy, gamma_xy = 2 eps_xy)."""
    return np.array([[[1.0, 0.0], [0.0, 0.0]], [[0.0, 0.0], [0.0, 1.0]], [[0.0, 0.5], [0.5, 0.0]]])


def lattice_stiffness(k_normal: float, k_shear: float, spacing: float):
    """2-D stiffness (N/m, Voigt) of a triangular lattice of bonds under affine strain, and the
    effective Young's modulus (N/m) and Poisson ratio of uniaxial stress.

    Each particle owns 3 bonds (directions n at 0, 60 and 120 degrees, t = z x n) and a cell of
    area A_cell = sqrt(3)/2 L^2. An affine strain eps moves the far end of a bond by L eps n
    relative to the near one; with no particle rotation (by symmetry: the torques
    r K_s L t.eps.n of the three directions sum to zero) the bond stretches by L n.eps.n and
    shears by L t.eps.n, so the energy density is
    W = (1/A_cell) sum_n [K_n (L n.eps.n)^2 + K_s (L t.eps.n)^2] / 2 = eps : C : eps / 2.
    C is isotropic (closed form: C_11 = sqrt(3)/4 (3 K_n + K_s), C_12 = sqrt(3)/4 (K_n - K_s),
    so nu = (K_n - K_s)/(3 K_n + K_s) and E_eff = 2 sqrt(3) K_n (K_n + K_s)/(3 K_n + K_s));
    here it is summed numerically from the directions.
    """
    area = math.sqrt(3.0) / 2.0 * spacing**2
    c = np.zeros((3, 3))
    for angle in np.radians([0.0, 60.0, 120.0]):
        n = np.array([math.cos(angle), math.sin(angle)])
        t = np.array([-n[1], n[0]])
        stretch = np.array([n @ e @ n for e in voigt_basis()]) * spacing
        slide = np.array([t @ e @ n for e in voigt_basis()]) * spacing
        c += k_normal * np.outer(stretch, stretch) + k_shear * np.outer(slide, slide)
    c /= area
    compliance = np.linalg.inv(c)
    return c, 1.0 / compliance[0, 0], -compliance[0, 1] / compliance[0, 0]


def triangular_lattice(rows: int, columns: int):
    """Centres of a triangular lattice of spacing S with rows along x: odd rows hold
    ``columns`` particles at x = k S, even rows (the first and last among them, ``rows`` odd)
    one fewer at x = (k + 1/2) S. Returns the centres and each one's row."""
    height = math.sqrt(3.0) / 2.0 * S
    centres, row = [], []
    for r in range(rows):
        xs = (np.arange(columns - 1) + 0.5) * S if r % 2 == 0 else np.arange(columns) * S
        centres += [(x, r * height) for x in xs]
        row += [r] * len(xs)
    return np.array(centres), np.array(row)


def strip_stresses(model, pairs, start, row, rows, cuts):
    """sigma_xx (N/m) across vertical cuts, per strip between the centre lines of rows r and
    r + 1: each strip (height sqrt(3)/2 S) holds the one diagonal bond that crosses the cut
    between the two rows and half of each row's bond across it (the rows' bonds lie on the
    strips' edges). The force of the right part on the left is F_n n + F_s t on the bond's end
    i when i is on the left (n from i to j, F_n tension positive), its opposite when not."""
    height = math.sqrt(3.0) / 2.0 * S
    position = model.state.position
    values = model.bonds.values
    out = np.zeros((len(cuts), rows - 1))
    for b, (i, j) in enumerate(pairs):
        d = position[j] - position[i]
        n = d / np.hypot(*d)
        force_x = values[b, B_FN] * n[0] - values[b, B_FS] * n[1]  # t = (-n_y, n_x)
        if start[i, 0] > start[j, 0]:
            force_x = -force_x
        lo, hi = sorted((start[i, 0], start[j, 0]))
        for c, cut in enumerate(cuts):
            if not lo < cut < hi:
                continue
            if row[i] != row[j]:
                out[c, min(row[i], row[j])] += force_x
                continue
            if row[i] > 0:
                out[c, row[i] - 1] += 0.5 * force_x
            if row[i] < rows - 1:
                out[c, row[i]] += 0.5 * force_x
    return out / height


@pytest.mark.parametrize("strain", [1.0e-3, -2.0e-4], ids=["tension", "compression"])
def test_lattice_under_uniaxial_stress(strain):
    """A 9-row triangular lattice (85 particles), every neighbour pair bonded, stretched (or
    squeezed) along its rows by its two ends; top and bottom free. Uniform stress across 8
    vertical cuts, strip by strip (within 5%), and stress/strain and the lateral contraction at
    the lattice's effective modulus and Poisson ratio (within 5%).

    The grips: the first and last particle of each row have their x-displacement prescribed
    (position and velocity set before every step, y and spin free), eps x about the lattice's
    middle: the affine displacement, as the rows' ends lie at two x each (x = 0 and S/2 on the
    left). Then the affine uniaxial stress of the lattice is the exact static state: an interior
    particle is a centre of symmetry; at the free rows (bonds at 60 and 120 degrees missing) the
    missing forces sum to the traction sigma.e_y = 0; at the grips those missing have no y
    component and no torque. The outer rows are the shorter ones, so that at each corner the
    missing bonds are a free row's pair plus a grip's set (the other way round a corner would
    lack a lone diagonal). Flat grips (each end held at one x) would leave a boundary layer
    instead. The grips move at a constant rate for 2000 steps, then hold for 3000 while bond
    damping settles the lattice.
    """
    rows, columns = 9, 10
    start, row = triangular_lattice(rows, columns)
    distance = np.linalg.norm(start[:, None] - start[None], axis=2)
    pairs = np.column_stack(np.nonzero(np.triu(np.abs(distance - S) < 1e-6 * S, 1)))
    assert len(start) == 85 and len(pairs) == 220

    state = ParticleState.from_floes(start, D, 1.0, H)
    params = ModelParameters(
        contact={"elastic_modulus": E, "rotation": True},
        bonds={**UNBREAKABLE, "damping_ratio": 0.7},
    )
    model = Model(state, params, wind=UniformField(0.0, 0.0), current=UniformField(0.0, 0.0))
    model.bonds.add(pairs, bond_rows(len(pairs), S))

    grip = np.zeros(len(start), dtype=bool)
    for r in range(rows):
        members = np.nonzero(row == r)[0]
        grip[members[[np.argmin(start[members, 0]), np.argmax(start[members, 0])]]] = True
    lever = start[grip, 0] - start[:, 0].mean()
    dt = bond_period(state.mass[0]) / 30.0
    ramp, hold = 2000, 3000
    rate = strain / (ramp * dt)
    for step in range(ramp + hold):
        model.state.position[grip, 0] = start[grip, 0] + rate * dt * min(step, ramp) * lever
        model.state.velocity[grip, 0] = (rate if step < ramp else 0.0) * lever
        model.step(1, dt)
    model.state.position[grip, 0] = start[grip, 0] + strain * lever
    free = ~grip
    assert np.abs(model.state.velocity[free]).max() < 1e-6 * abs(strain) * S / dt
    assert (model.bonds.status == INTACT).all()
    now = model.state.position
    gaps = np.linalg.norm(now[pairs[:, 1]] - now[pairs[:, 0]], axis=1)
    assert gaps.min() > D  # no contact acted

    # the strain, from the free particles' displacements: uniform (affine) within 5%
    u = now - start
    eps_xx, offset_x = np.polyfit(start[free, 0], u[free, 0], 1)
    eps_yy, offset_y = np.polyfit(start[free, 1], u[free, 1], 1)
    assert eps_xx == pytest.approx(strain, rel=0.05)
    residual = u[free, 0] - (eps_xx * start[free, 0] + offset_x)
    assert np.abs(residual).max() < 0.05 * abs(strain) * S
    residual = u[free, 1] - (eps_yy * start[free, 1] + offset_y)
    assert np.abs(residual).max() < 0.05 * abs(eps_yy) * S

    k_normal = E * AREA / S
    k_shear = G * AREA / S
    c, modulus, poisson = lattice_stiffness(k_normal, k_shear, S)
    assert c[0, 0] == pytest.approx(c[1, 1]) and c[2, 2] == pytest.approx(0.5 * (c[0, 0] - c[0, 1]))
    cuts = (np.arange(1, columns - 1) + 0.25) * S
    sigma = strip_stresses(model, pairs, start, row, rows, cuts)
    mean = sigma.mean()
    assert np.sign(mean) == np.sign(strain)
    assert np.abs(sigma / mean - 1.0).max() < 0.05  # uniform, cut by cut and strip by strip
    assert mean / eps_xx == pytest.approx(modulus, rel=0.05)
    assert -eps_yy / eps_xx == pytest.approx(poisson, rel=0.05)

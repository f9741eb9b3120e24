"""SIMIP fields of the gridding: divergence, shear and stress invariants against hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest

from floedem import Model, ParticleState
from floedem.analysis.diagnostics import contact_stress
from floedem.analysis.gridding import (
    RegularGrid,
    cell_stress,
    contact_stress_fields,
    stress_invariants,
    velocity_divergence_shear,
)
from floedem.errors import InputError

from ..conftest import parameters

A = 2.0e-6  # strain rate (s-1)
GRID = RegularGrid(x0=-300.0, y0=1000.0, dx=100.0, dy=250.0, nx=7, ny=5)


def _xy() -> tuple[np.ndarray, np.ndarray]:
    return np.meshgrid(GRID.x, GRID.y)


@pytest.mark.parametrize(
    "velocity, divergence, shear",
    [
        (lambda x, y: (A * x + 0.1, A * y - 0.2), 2 * A, 0.0),  # uniform expansion
        (lambda x, y: (A * y, A * x), 0.0, 2 * A),  # pure shear
        (lambda x, y: (A * x, -A * y), 0.0, 2 * A),  # pure strain, the same shear rotated
        (lambda x, y: (-A * y, A * x), 0.0, 0.0),  # rigid rotation: no deformation
        (lambda x, y: (-A * x, 0.0 * y), -A, A),  # uniaxial convergence
    ],
)
def test_divergence_and_shear_of_linear_fields(velocity, divergence, shear) -> None:
    u, v = velocity(*_xy())
    div, she = velocity_divergence_shear(u, v, GRID)
    np.testing.assert_allclose(div, divergence, atol=1e-18)
    np.testing.assert_allclose(she, shear, atol=1e-18)


def test_divergence_of_a_quadratic_field_inside_and_nan() -> None:
    x, _ = _xy()
    u = 1e-9 * x**2  # du/dx = 2e-9 x, exact for centred differences of a parabola
    v = np.zeros_like(u)
    v[2, 3] = np.nan
    div, shear = velocity_divergence_shear(u, v, GRID)
    inner = np.isfinite(div)
    inner[:, [0, -1]] = False  # one-sided at the edges
    np.testing.assert_allclose(div[inner], 2e-9 * x[inner], rtol=1e-12)
    # the cell without velocity, its y neighbours (dv/dy) and x neighbours (dv/dx, in shear)
    assert np.isnan(div[2, 3]) and np.isnan(div[1, 3]) and np.isnan(div[3, 3])
    assert np.isfinite(div[2, 2]) and np.isnan(shear[2, 2]) and np.isnan(shear[2, 4])
    assert np.isfinite(div).sum() == GRID.nx * GRID.ny - 3
    one_row = RegularGrid(x0=0.0, y0=0.0, dx=1.0, dy=1.0, nx=4, ny=1)
    assert np.isnan(velocity_divergence_shear(np.ones((1, 4)), np.ones((1, 4)), one_row)[0]).all()
    with pytest.raises(InputError, match="shapes"):
        velocity_divergence_shear(u[:, :3], v, GRID)


def test_stress_of_a_compressed_pair_and_a_diagonal_pair() -> None:
    g = RegularGrid(x0=500.0, y0=500.0, dx=1000.0, dy=1000.0, nx=2, ny=1)
    force = 1.0e5  # N, pushing the particles apart: the force on i points away from j
    pi = np.array([[100.0, 500.0], [1300.0, 300.0]])
    pj = np.array([[500.0, 500.0], [1300.0 + 300.0, 300.0 + 300.0]])
    d = math.hypot(300.0, 300.0)
    f = np.array([[-force, 0.0], [-force / math.sqrt(2), -force / math.sqrt(2)]])
    s = cell_stress(pi, pj, f, g)
    # cell 0: s_xx = f_x l_x / A = -1e5 * 400 / 1e6 = -40 N/m, the rest 0
    np.testing.assert_allclose(s[0, 0], [[-40.0, 0.0], [0.0, 0.0]], atol=1e-12)
    # cell 1: f along the diagonal branch, |f| |l| / A = 1e5 * 424.26 / 1e6 = 42.43 N/m
    np.testing.assert_allclose(s[0, 1], -force * d / 1e6 * np.full((2, 2), 0.5), rtol=1e-12)
    average, shear = stress_invariants(s)
    np.testing.assert_allclose(average[0], [-20.0, -force * d / 2e6], rtol=1e-12)
    np.testing.assert_allclose(shear[0], [20.0, force * d / 2e6], rtol=1e-12)
    # a contact whose midpoint lies outside the grid is left out
    out = cell_stress([[-900.0, 0.0]], [[-700.0, 0.0]], [[-force, 0.0]], g)
    assert not out.any()


def test_isotropic_stress_has_no_shear() -> None:
    s = np.array([[-3.0, 0.0], [0.0, -3.0]])
    average, shear = stress_invariants(s)
    assert average == -3.0 and shear == 0.0
    average, shear = stress_invariants(np.array([[1.0, 2.0], [2.0, -1.0]]))  # pure shear
    assert average == 0.0 and shear == pytest.approx(math.sqrt(5.0), rel=1e-15)


def test_contact_stress_fields_of_a_squeezed_row_match_the_love_weber_diagnostic() -> None:
    # three disks along x, 990 m apart with D = 1000 m: two overlapping contacts
    xy = np.array([[1000.0, 1500.0], [1990.0, 1500.0], [2980.0, 1500.0]])
    state = ParticleState.from_floes(xy, 1000.0, 1.0, 0.5)
    model = Model(state, parameters())
    g = RegularGrid(x0=2000.0, y0=1500.0, dx=4000.0, dy=3000.0, nx=1, ny=1)
    fields = contact_stress_fields(model, g)
    whole = contact_stress(model, np.ones(3, bool), g.cell_area)  # compression positive
    assert whole[0, 0] > 0 and abs(whole[1, 1]) < 1e-9 * whole[0, 0]
    assert fields["sistressave"][0, 0] == pytest.approx(-0.5 * np.trace(whole), rel=1e-12)
    assert fields["sistressmax"][0, 0] == pytest.approx(0.5 * whole[0, 0], rel=1e-12)

"""Floes as bonded clusters and the power-law fit of their size distribution.

Labels are checked against a union-find written here; the fit against samples drawn from known
power laws by inverse CDF.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from floedem.analysis.floes import (
    PowerLawFit,
    fit_power_law,
    floe_areas,
    floe_diameters,
    floe_labels,
    floe_summary,
    landfast_floes,
)

# A hand-built system of 10 particles; particle 7 is not in the model.
#   0-3-5 joined (3-5, 5-0); 1-2 broken; 2-8 joined; 4-7 has an inactive end;
#   4 holds a wall bond; 6 is joined to 9; 1's wall bond is broken; 8 holds a wall bond;
#   7 (inactive) holds a wall bond, which makes no floe landfast (not the last one either).
HAND_ENDS = np.array(
    [[3, 5], [5, 0], [1, 2], [2, 8], [4, 7], [4, -1], [9, 6], [1, -3], [8, -2], [7, -1]],
    dtype=np.int64,
)
HAND_ALIVE = np.array([True, True, False, True, True, True, True, False, True, True])
HAND_ACTIVE = np.array([True] * 7 + [False] + [True] * 2)
# Floes numbered by smallest member: {0,3,5}, {1}, {2,8}, {4}, {6,9}.
HAND_LABELS = np.array([0, 1, 2, 0, 3, 0, 4, -1, 2, 4])
HAND_LANDFAST = np.array([False, False, True, True, False])


def union_find_labels(ends: np.ndarray, alive: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Reference labels: union-find over the alive bonds between two active particles."""
    n = len(active)
    parent = list(range(n))

    def root(a: int) -> int:
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for (i, j), ok in zip(ends.tolist(), alive.tolist(), strict=True):
        if ok and j >= 0 and active[i] and active[j]:
            parent[root(i)] = root(j)
    labels = np.full(n, -1, dtype=np.int64)
    number: dict[int, int] = {}
    for p in range(n):  # in order of particle index: a floe's number is met at its smallest
        if active[p]:
            labels[p] = number.setdefault(root(p), len(number))
    return labels


def random_system(seed: int, n: int = 300, bonds: int = 260):
    """Random bonds (some broken, some to walls) among particles some of which are inactive."""
    rng = np.random.default_rng(seed)
    ends = rng.integers(0, n, size=(bonds, 2))
    to_wall = rng.random(bonds) < 0.1
    ends[to_wall, 1] = -rng.integers(1, 5, size=int(to_wall.sum()))
    alive = rng.random(bonds) < 0.8
    active = rng.random(n) < 0.9
    area = rng.uniform(1e4, 1e6, size=n)
    return ends.astype(np.int64), alive, active, area


def test_labels_of_the_hand_built_system() -> None:
    np.testing.assert_array_equal(floe_labels(HAND_ENDS, HAND_ALIVE, HAND_ACTIVE), HAND_LABELS)


def test_labels_do_not_depend_on_the_order_or_direction_of_bonds() -> None:
    order = np.random.default_rng(1).permutation(len(HAND_ENDS))
    ends = HAND_ENDS[order].copy()
    pair = ends[:, 1] >= 0
    ends[pair] = ends[pair][:, ::-1]
    labels = floe_labels(ends, HAND_ALIVE[order], HAND_ACTIVE)
    np.testing.assert_array_equal(labels, HAND_LABELS)


@pytest.mark.parametrize("seed", range(6))
def test_labels_match_union_find_on_random_systems(seed: int) -> None:
    ends, alive, active, _ = random_system(seed)
    labels = floe_labels(ends, alive, active)
    assert labels.dtype == np.int64
    np.testing.assert_array_equal(labels, union_find_labels(ends, alive, active))


def test_no_bonds_every_active_particle_is_a_floe() -> None:
    active = np.array([False, True, True, False, True])
    labels = floe_labels(np.empty((0, 2), dtype=np.int64), np.empty(0, dtype=bool), active)
    np.testing.assert_array_equal(labels, [-1, 0, 1, -1, 2])


def test_landfast_floes_of_the_hand_built_system() -> None:
    labels = floe_labels(HAND_ENDS, HAND_ALIVE, HAND_ACTIVE)
    np.testing.assert_array_equal(landfast_floes(labels, HAND_ENDS, HAND_ALIVE), HAND_LANDFAST)


@pytest.mark.parametrize("seed", range(3))
def test_floe_areas_conserve_the_active_area(seed: int) -> None:
    ends, alive, active, area = random_system(seed)
    labels = floe_labels(ends, alive, active)
    areas = floe_areas(labels, area)
    assert areas.sum() == pytest.approx(area[active].sum(), rel=1e-12)
    reference = union_find_labels(ends, alive, active)
    for f in (0, len(areas) // 2, len(areas) - 1):
        assert areas[f] == pytest.approx(area[reference == f].sum(), rel=1e-12)


def test_floe_diameters_are_of_circles_of_equal_area() -> None:
    np.testing.assert_allclose(floe_diameters(np.array([math.pi, 0.0, 25 * math.pi])), [2, 0, 10])


def test_summary_of_the_hand_built_system() -> None:
    area = np.arange(1.0, 11.0)  # particle p has area p + 1; floes 11, 2, 12, 5, 17
    summary = floe_summary(HAND_ENDS, HAND_ALIVE, HAND_ACTIVE, area)
    assert summary["floes"] == 5
    assert summary["landfast"] == 2
    assert summary["largest_area"] == pytest.approx(17.0)
    assert summary["mean_area"] == pytest.approx(47.0 / 5)
    fit = summary["diameter_fit"]
    assert isinstance(fit, PowerLawFit)
    assert math.isnan(fit.alpha)  # five floes are too few to fit


def power_law_sample(alpha: float, x_min: float, n: int, rng: np.random.Generator) -> np.ndarray:
    """Inverse CDF of p(x) ∝ x^-alpha, x >= x_min: x = x_min (1 - u)^(-1/(alpha - 1))."""
    return x_min * (1.0 - rng.random(n)) ** (-1.0 / (alpha - 1.0))


@pytest.mark.parametrize("alpha", [2.0, 2.8])
@pytest.mark.parametrize("seed", range(5))
def test_fit_recovers_alpha_with_known_x_min(alpha: float, seed: int) -> None:
    x_min = 50.0
    sizes = power_law_sample(alpha, x_min, 5000, np.random.default_rng(seed))
    fit = fit_power_law(sizes, x_min=x_min)
    assert fit.n_tail == 5000
    assert fit.x_min == x_min
    assert abs(fit.alpha - alpha) < 3 * fit.sigma
    assert 0 < fit.ks < 0.05


@pytest.mark.parametrize("alpha", [2.0, 2.8])
def test_standard_error_matches_the_spread_over_seeds(alpha: float) -> None:
    seeds = 400  # the spread itself is then known to about 3.5%
    first = int(1000 * alpha)
    fits = [
        fit_power_law(power_law_sample(alpha, 1.0, 5000, np.random.default_rng(first + s)), 1.0)
        for s in range(seeds)
    ]
    spread = np.std([f.alpha for f in fits], ddof=1)
    sigma = np.mean([f.sigma for f in fits])
    assert sigma == pytest.approx(spread, rel=0.2)


@pytest.mark.parametrize("seed", range(2))
def test_fit_finds_the_start_of_a_power_law_tail(seed: int) -> None:
    """Lognormal below a break at x_b, power law above it; x_min unknown."""
    rng = np.random.default_rng(seed)
    alpha, x_b, n = 2.5, 10.0, 5000
    tail = power_law_sample(alpha, x_b, n // 2, rng)
    body = rng.lognormal(math.log(3.0), 0.6, size=3 * n)
    body = body[body < x_b][: n - tail.size]
    assert body.size == n - tail.size
    fit = fit_power_law(rng.permutation(np.concatenate([body, tail])))
    assert x_b / 2 <= fit.x_min <= 2 * x_b
    assert abs(fit.alpha - alpha) < 0.15


def test_too_few_floes_give_a_nan_fit() -> None:
    for fit in (
        fit_power_law(np.array([3.0, 4.0, 9.0])),
        fit_power_law(np.array([3.0, 4.0, 9.0]), x_min=1.0),
        fit_power_law(np.array([])),
        fit_power_law(np.full(50, 7.0)),  # all alike: no exponent
        fit_power_law(power_law_sample(2.0, 1.0, 100, np.random.default_rng(0)), x_min=1e6),
    ):
        assert math.isnan(fit.alpha) and math.isnan(fit.sigma) and math.isnan(fit.ks)


@pytest.mark.parametrize(
    ("sizes", "problem"),
    [([1.0, math.nan, 2.0], "NaN"), ([1.0, -2.0, 3.0], "negative"), ([1.0, math.inf], "infinite")],
)
def test_bad_sizes_are_refused(sizes: list[float], problem: str) -> None:
    with pytest.raises(ValueError, match=problem):
        fit_power_law(np.array(sizes))


def test_bad_x_min_is_refused() -> None:
    with pytest.raises(ValueError, match="x_min"):
        fit_power_law(np.array([1.0, 2.0]), x_min=0.0)

"""Floes as connected clusters of bonded particles, and the floe size distribution (FSD).

Units: SI throughout — areas in m², diameters (sizes) in m; exponents are dimensionless.

A *floe* is a connected component of the graph whose nodes are the active particles and whose
edges are the alive particle-particle bonds. The bonds are given as

- ``ends``: int64 (B, 2); ``ends[b, 0]`` is a particle index ``i >= 0``; ``ends[b, 1]`` is a
  particle index ``j >= 0`` or ``-(k + 1)`` for a bond to wall segment ``k`` (landfast ice);
- ``alive``: bool (B,), False for a broken bond (ignored);
- ``active``: bool (n,), False for particles not in the model (label -1, joined to nothing).

Wall bonds join no particles; a floe holding an alive wall bond is *landfast*. The FSD is fitted
with the continuous maximum-likelihood power law of Clauset, Shalizi & Newman (2009, SIAM
Review 51:661), x_min chosen by the Kolmogorov-Smirnov distance. See docs/floes.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

MIN_TAIL = 10
"""Fewest floes in a tail (x >= x_min) that a power law is fitted to; fewer give a NaN fit.

Clauset et al. (2009) find that about 50 or more are needed for a reliable estimate; this is the
floor below which no estimate is returned at all."""
INACTIVE = -1
"""The label of a particle not in the model."""
WALL_END_OFFSET = 1
"""A wall end is stored as ``-(k + WALL_END_OFFSET)`` for wall segment ``k``."""
CIRCLE_AREA_PER_DIAMETER_SQUARED = math.pi / 4.0
"""Area of a circle per squared diameter, a = (π/4) d²; defines a floe's equivalent diameter."""


def _check_bonds(ends: np.ndarray, alive: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    ends = np.asarray(ends, dtype=np.int64).reshape(-1, 2)
    alive = np.asarray(alive, dtype=bool).reshape(-1)
    if alive.shape[0] != ends.shape[0]:
        raise ValueError(f"ends has {ends.shape[0]} bonds but alive has {alive.shape[0]} entries")
    if ends.size and (ends[:, 0].min() < 0 or ends[:, 0].max() >= n or ends[:, 1].max() >= n):
        raise ValueError(f"bond ends must be particle indices in [0, {n}) (or negative walls)")
    return ends, alive


def floe_labels(ends: np.ndarray, alive: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Each particle's floe number, (n,) int64; ``-1`` for inactive particles.

    Floes are numbered 0..F-1 in the order of each floe's smallest particle index, so the
    labels do not depend on the order of the bonds. An active particle without an alive bond to
    another active particle is a floe of its own. Bonds that are broken, that have an inactive
    end, or that end at a wall join no particles.
    """
    active = np.asarray(active, dtype=bool).reshape(-1)
    n = active.shape[0]
    ends, alive = _check_bonds(ends, alive, n)
    i, j = ends[:, 0], ends[:, 1]
    joins = alive & (j >= 0)
    joins[joins] &= active[i[joins]] & active[j[joins]]
    graph = sp.coo_matrix(
        (np.ones(int(joins.sum()), dtype=np.int8), (i[joins], j[joins])), shape=(n, n)
    ).tocsr()
    _, component = connected_components(graph, directed=False)
    labels = np.full(n, INACTIVE, dtype=np.int64)
    members = np.flatnonzero(active)
    if members.size == 0:
        return labels
    # Renumber the components in order of their smallest (first-met) active particle.
    found, first = np.unique(component[members], return_index=True)
    rank = np.empty(found.size, dtype=np.int64)
    rank[np.argsort(first, kind="stable")] = np.arange(found.size)
    labels[members] = rank[np.searchsorted(found, component[members])]
    return labels


def floe_count(labels: np.ndarray) -> int:
    """The number of floes F in ``labels`` (0 if no particle is active)."""
    labels = np.asarray(labels)
    return int(labels.max()) + 1 if labels.size else 0


def landfast_floes(labels: np.ndarray, ends: np.ndarray, alive: np.ndarray) -> np.ndarray:
    """(F,) bool: whether each floe holds at least one alive bond to a wall segment.

    A wall bond of an inactive particle (label -1) makes no floe landfast.
    """
    labels = np.asarray(labels, dtype=np.int64)
    ends, alive = _check_bonds(ends, alive, labels.shape[0])
    flags = np.zeros(floe_count(labels), dtype=bool)
    wall = alive & (ends[:, 1] <= -WALL_END_OFFSET)
    held = labels[ends[wall, 0]]
    flags[held[held >= 0]] = True
    return flags


def particle_areas(concentration: np.ndarray, diameter: np.ndarray) -> np.ndarray:
    """Ice area N π D²/4 of each particle (m²), the area its floes cover."""
    return np.asarray(concentration) * CIRCLE_AREA_PER_DIAMETER_SQUARED * np.asarray(diameter) ** 2


def floe_areas(labels: np.ndarray, area: np.ndarray) -> np.ndarray:
    """(F,) the summed ice area (m²) of each floe's particles."""
    labels = np.asarray(labels, dtype=np.int64)
    area = np.asarray(area, dtype=float)
    if area.shape != labels.shape:
        raise ValueError(f"area has shape {area.shape} but labels has shape {labels.shape}")
    inside = labels >= 0
    return np.bincount(labels[inside], weights=area[inside], minlength=floe_count(labels))


def floe_diameters(areas: np.ndarray) -> np.ndarray:
    """Equivalent diameters (m) of floes of area ``areas`` (m²): d = sqrt(4a/π)."""
    return np.sqrt(np.asarray(areas, dtype=float) / CIRCLE_AREA_PER_DIAMETER_SQUARED)


@dataclass(frozen=True)
class PowerLawFit:
    """A continuous power law p(x) ∝ x^-alpha for x >= x_min, fitted by maximum likelihood.

    Fields are NaN where no fit could be made (``n_tail`` then says how many sizes there were).
    """

    alpha: float
    """The exponent of the number density p(x) (not of the cumulative, which is alpha - 1)."""
    sigma: float
    """Standard error of alpha, (alpha - 1)/sqrt(n_tail)."""
    x_min: float
    """Lower bound of the power-law tail, in the units of the sizes."""
    n_tail: int
    """Number of sizes x >= x_min."""
    ks: float
    """Kolmogorov-Smirnov distance between the tail's empirical CDF and the fitted CDF."""


def _check_sizes(sizes: np.ndarray) -> np.ndarray:
    x = np.asarray(sizes, dtype=float).reshape(-1)
    if np.isnan(x).any():
        raise ValueError(f"sizes contain NaN ({int(np.isnan(x).sum())} of {x.size})")
    if np.isinf(x).any():
        raise ValueError(f"sizes contain infinite values ({int(np.isinf(x).sum())} of {x.size})")
    if (x < 0).any():
        raise ValueError(f"sizes must be non-negative ({int((x < 0).sum())} negative)")
    return x


def _ks_distance(tail: np.ndarray, alpha: float, x_min: float) -> float:
    """KS distance for a sorted tail: the sup over both sides of each step of the empirical CDF."""
    n = tail.size
    model = 1.0 - (tail / x_min) ** (1.0 - alpha)
    steps = np.arange(1, n + 1) / n
    return float(max(np.max(np.abs(steps - model)), np.max(np.abs(steps - 1.0 / n - model))))


def _nan_fit(x_min: float, n_tail: int) -> PowerLawFit:
    return PowerLawFit(math.nan, math.nan, x_min, n_tail, math.nan)


def _fit_tail(tail: np.ndarray, x_min: float) -> PowerLawFit:
    """MLE on a sorted tail, all >= x_min > 0; NaN if all equal x_min (alpha unbounded)."""
    n = tail.size
    log_sum = float(np.sum(np.log(tail / x_min)))
    if log_sum <= 0.0:
        return _nan_fit(x_min, n)
    alpha = 1.0 + n / log_sum
    return PowerLawFit(
        alpha, (alpha - 1.0) / math.sqrt(n), x_min, n, _ks_distance(tail, alpha, x_min)
    )


def fit_power_law(
    sizes: np.ndarray, x_min: float | None = None, min_tail: int = MIN_TAIL
) -> PowerLawFit:
    """Fit p(x) ∝ x^-alpha for x >= x_min to ``sizes`` (Clauset, Shalizi & Newman 2009).

    The continuous maximum-likelihood estimate is alpha = 1 + n / Σ ln(x_i / x_min) over the n
    sizes x_i >= x_min, with standard error (alpha - 1)/sqrt(n). With ``x_min=None`` it is the
    distinct size that minimises the Kolmogorov-Smirnov distance between the tail's empirical CDF
    and the fitted CDF 1 - (x/x_min)^(1-alpha), among tails of at least ``min_tail`` sizes.

    Any size variable can be fitted. Note which one: for floe *areas* a this is the exponent
    alpha_a of the number density of floe area; observed FSD exponents (about 2-3) are usually
    quoted for floe diameter d (or "size"). With a ∝ d², n(d) = n(a) da/dd ∝ d^-(2 alpha_a - 1),
    so alpha_d = 2 alpha_a - 1; fit ``floe_diameters(areas)`` to get alpha_d directly. Exponents of
    cumulative distributions, N(>x) ∝ x^-(alpha-1), are smaller by one.

    Sizes of zero are allowed and never in a tail (x_min > 0). Returns a fit with NaN fields,
    not an error, when fewer than ``min_tail`` sizes are in the tail (or no positive sizes
    differ). Raises ValueError for NaN, infinite or negative sizes, a non-positive x_min, or
    ``min_tail < 2``.
    """
    if min_tail < 2:
        raise ValueError(f"min_tail must be at least 2, got {min_tail}")
    x = np.sort(_check_sizes(sizes))
    if x_min is not None:
        if not (math.isfinite(x_min) and x_min > 0.0):
            raise ValueError(f"x_min must be positive and finite, got {x_min}")
        tail = x[np.searchsorted(x, x_min, side="left") :]
        if tail.size < min_tail:
            return _nan_fit(float(x_min), int(tail.size))
        return _fit_tail(tail, float(x_min))

    x = x[x > 0.0]
    if x.size < min_tail:
        return _nan_fit(math.nan, int(x.size))
    # Each distinct size once (its first place in the sorted sizes), with enough above it.
    candidates = np.flatnonzero(np.r_[True, x[1:] != x[:-1]])
    candidates = candidates[x.size - candidates >= min_tail]
    best: PowerLawFit | None = None
    for k in candidates:
        fit = _fit_tail(x[k:], float(x[k]))
        if not math.isnan(fit.ks) and (best is None or fit.ks < best.ks):
            best = fit
    if best is None:
        return _nan_fit(math.nan, int(x.size))
    return best


def floe_summary(
    ends: np.ndarray, alive: np.ndarray, active: np.ndarray, area: np.ndarray
) -> dict[str, object]:
    """The floes of one snapshot, for output writers.

    Keys: ``floes`` (count), ``landfast`` (count of landfast floes), ``largest_area`` and
    ``mean_area`` (m², NaN without floes) and ``diameter_fit``, the :class:`PowerLawFit` of the
    floes' equivalent diameters (x_min chosen by KS; its alpha is the diameter exponent).
    """
    labels = floe_labels(ends, alive, active)
    areas = floe_areas(labels, area)
    fast = landfast_floes(labels, ends, alive)
    return {
        "floes": int(areas.size),
        "landfast": int(fast.sum()),
        "largest_area": float(areas.max()) if areas.size else math.nan,
        "mean_area": float(areas.mean()) if areas.size else math.nan,
        "diameter_fit": fit_power_law(floe_diameters(areas)),
    }

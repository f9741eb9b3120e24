"""Plastic deformation of a particle: rafting and ridging, Sec. 2.3.

Units: m, kg. When a contact yields, the particle shrinks. Its concentration rises at fixed
thickness until it reaches N_max, and only then does the thickness grow. The mass never changes:
N and h are recomputed from the mass, so that m = rho_i h N pi D^2/4 holds to round-off at every
step rather than drifting over many small updates.
"""

from __future__ import annotations

import math

from floedem._jit import kernel

MAX_RADIUS_FRACTION_PER_STEP = 0.5
"""A particle never loses more than this fraction of its radius in one step (numerical guard)."""


@kernel
def shrunk_diameter(diameter: float, radius_reduction: float) -> float:
    """Diameter after a plastic radius reduction (m), Sec. 2.3."""
    reduction = min(radius_reduction, MAX_RADIUS_FRACTION_PER_STEP * 0.5 * diameter)
    return diameter - 2.0 * reduction


@kernel
def deformed_floes(
    mass: float,
    diameter: float,
    concentration: float,
    thickness: float,
    max_concentration: float,
    ice_density: float,
) -> tuple[float, float]:
    """Concentration and thickness of a particle of new ``diameter``, mass conserved, Sec. 2.3.

    N rises at fixed h until N = N_max; after that h rises at N = N_max.
    """
    area = 0.25 * math.pi * diameter * diameter
    new_concentration = mass / (ice_density * thickness * area)
    if new_concentration <= max_concentration:
        return new_concentration, thickness
    return max_concentration, mass / (ice_density * max_concentration * area)

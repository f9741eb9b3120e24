"""Time step from the binary contact time, Eq. (10), and the stability of the scheme.

Units: s, N/m, kg.

floedem integrates contacts explicitly (semi-implicit Euler: velocities first, then positions
with the new velocities). For one linear spring-dashpot contact of angular frequency
omega_0 = sqrt(K_n/m*) and damping ratio zeta, that scheme is stable for
dt < (2/omega_0)(sqrt(1 + zeta^2) - zeta). In a close-packed (triangular) pack the fastest
collective mode has omega^2 = 3 omega_0^2 and damping ratio sqrt(3) zeta (every bond is the same
spring and dashpot), so a dense pack needs dt below about 1/sqrt(3) of the binary limit.

floedem refuses a time step above the binary limit (every contact would be unstable) and warns
about one coarser than T_bc/10. For the default damping (e = 0.5) the binary limit is about
0.50 T_bc and the close-packed one about 0.25 T_bc; the warning names the close-packed limit when
a step exceeds it too. Plastic yielding caps contact forces, which bounds what a mode between
the two limits can do.
"""

from __future__ import annotations

import math

CLOSE_PACKED_MODE_FACTOR = 3.0
"""omega_max^2 / omega_0^2 of the fastest mode of a triangular close packing of equal disks."""

DEFAULT_STEPS_PER_CONTACT = 20.0
"""Automatic dt = T_bc / 20, as the paper recommends (Sec. 2.4)."""

COARSE_STEPS_PER_CONTACT = 10.0
"""A user time step coarser than T_bc / 10 gets a warning."""

STIFFNESS_MARGIN = 0.1
"""A batch of steps stops early once a candidate contact may be stiffer (in K_n/m*) than this
fraction above the contact its dt was chosen for; then dt is chosen again. T_bc scales as
(K_n/m*)^(-1/2), so an automatic step stays within 5% of T_bc/20 of every contact that exists."""


def binary_contact_time(stiffness: float, mass: float, damping_ratio: float) -> float:
    """Binary contact time T_bc = pi / sqrt(K_n / m* (1 - zeta_n^2)) (s), Eq. (10)."""
    return math.pi / math.sqrt(stiffness / mass * (1.0 - damping_ratio**2))


def contact_rate(contact_time: float, damping_ratio: float) -> float:
    """K_n / m* (1/s^2) of a contact of binary contact time T_bc, Eq. (10) inverted."""
    return (math.pi / contact_time) ** 2 / (1.0 - damping_ratio**2)


def unstable_rate(dt: float, damping_ratio: float) -> float:
    """K_n / m* (1/s^2) at which ``dt`` reaches the stability limit of one contact."""
    omega = 2.0 / dt * (math.sqrt(1.0 + damping_ratio**2) - damping_ratio)
    return omega * omega


def stability_limit(
    stiffness: float, mass: float, damping_ratio: float, mode_factor: float = 1.0
) -> float:
    """Largest stable dt (s) of the semi-implicit Euler scheme for one spring-dashpot contact.

    With ``mode_factor`` = CLOSE_PACKED_MODE_FACTOR it is the limit of the fastest mode of a
    close-packed pack instead.
    """
    omega = math.sqrt(mode_factor * stiffness / mass)
    zeta = math.sqrt(mode_factor) * damping_ratio
    return 2.0 / omega * (math.sqrt(1.0 + zeta * zeta) - zeta)

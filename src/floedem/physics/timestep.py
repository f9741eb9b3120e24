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


def binary_contact_time(stiffness: float, mass: float, damping_ratio: float) -> float:
    """Binary contact time T_bc = pi / sqrt(K_n / m* (1 - zeta_n^2)) (s), Eq. (10)."""
    return math.pi / math.sqrt(stiffness / mass * (1.0 - damping_ratio**2))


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

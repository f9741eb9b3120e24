"""One bond of refrozen ice between two particles, or between a particle and a coast: a
parallel bond after Potyondy & Cundall (2004, Int. J. Rock Mech. Min. Sci. 41:1329), with the
strength of sea ice. Units: SI (N, m, Pa, s, K; temperatures of the strength laws in deg C).

Not in the paper, which names "the refreezing and break-up of the ice cover" as future work;
docs/model.md, Sec. 13 gives the law and the readings.

Geometry, as for contacts: n is the unit vector from particle i to its partner (or from i to the
nearest point of the coast), t = k x n. The bond is a beam of width w (in the plane), thickness
t_b (the refrozen ice) and length L (the centres' distance when it formed): cross-section
A = w t_b and second moment I = t_b w^3 / 12 about the vertical. It carries a normal force F_n
(tension positive), a shear force F_s and a moment M, each grown from zero at formation by the
relative motion of the two bodies:

    dF_n = k_n A v_n dt,   dF_s = k_s A v_s dt,   dM = k_n I (omega_j - omega_i) dt,

v_n, v_s the normal and tangential velocity of the partner's bond end relative to i's. The
force on i is F_n n + F_s t (on j the opposite), the torque on i r_i F_s + M and on j
r_j F_s - M. The arms r_i, r_j split the centres' distance in proportion to the diameters (at
a coast r_i is the whole distance), and the same arms enter v_s, so that the bond's power is
exactly the rate of its elastic energy and a pair turning as a rigid body does not load it.
The elastic energy is F_n^2/(2 k_n A) + F_s^2/(2 k_s A) + M^2/(2 k_n I), with k_n = E f / L and
k_s = G f / L, f the contacts' concentration factor (N/N_max)^j of Eq. (5) (floedem.bonds).
"""

from __future__ import annotations

import math

from floedem._jit import kernel

TIMCO_OBRIEN_COEFFICIENT = 1.76e6
"""sigma_f = 1.76 MPa exp(-5.88 sqrt(nu_b)), Timco & O'Brien (1994, Cold Reg. Sci. Technol.
22:285), fitted to 939 flexural tests of sea and fresh-water ice."""
TIMCO_OBRIEN_EXPONENT = 5.88
FRANKENSTEIN_GARNER_A = 49.185
"""nu_b = S (49.185/|T| + 0.532) / 1000 (S in ppt, T in deg C, -22.9 <= T <= -0.5),
Frankenstein & Garner (1967, J. Glaciol. 6:943)."""
FRANKENSTEIN_GARNER_B = 0.532
PER_MILLE = 1.0e-3


@kernel
def brine_volume_fraction(salinity: float, temperature: float) -> float:
    """Brine volume fraction nu_b (-) of sea ice of bulk salinity S (ppt) at T (deg C < 0),
    Frankenstein & Garner (1967)."""
    return salinity * (FRANKENSTEIN_GARNER_A / abs(temperature) + FRANKENSTEIN_GARNER_B) * PER_MILLE


@kernel
def flexural_strength(brine_volume: float) -> float:
    """Flexural strength sigma_f (Pa) from the brine volume fraction, Timco & O'Brien (1994)."""
    return TIMCO_OBRIEN_COEFFICIENT * math.exp(-TIMCO_OBRIEN_EXPONENT * math.sqrt(brine_volume))


@kernel
def scaled_strength(strength: float, size: float, reference: float, exponent: float) -> float:
    """Strength of a bond of size ``size`` (m) from a strength measured at ``reference`` (m):
    sigma (size/reference)^-exponent (the size effect of ice strength; exponent 1/2 is linear
    elastic fracture mechanics, Dempsey et al. 1999)."""
    if exponent == 0.0:
        return strength
    return strength * (size / reference) ** (-exponent)


@kernel
def bond_section(width: float, thickness: float) -> tuple[float, float]:
    """Cross-section area A = w t_b (m^2) and second moment I = t_b w^3 / 12 (m^4)."""
    return width * thickness, thickness * width**3 / 12.0


@kernel
def bond_increments(
    k_n: float, k_s: float, area: float, inertia: float, v_n: float, v_s: float, spin: float,
    dt: float,
) -> tuple[float, float, float]:  # fmt: skip
    """Changes of F_n, F_s (N) and M (N m) over dt from the relative normal and tangential
    velocity (m/s) and relative spin omega_j - omega_i (rad/s); k_n, k_s per area (Pa/m)."""
    return k_n * area * v_n * dt, k_s * area * v_s * dt, k_n * inertia * spin * dt


@kernel
def bond_stresses(
    normal: float, shear: float, moment: float, area: float, inertia: float, width: float
) -> tuple[float, float, float]:
    """Axial stress F_n/A, largest bending stress |M| w / (2 I) and shear stress |F_s|/A (Pa)."""
    return normal / area, abs(moment) * 0.5 * width / inertia, abs(shear) / area


@kernel
def failure_index(
    axial: float, bending: float, shear: float, tensile: float, flexural: float,
    shear_strength: float,
) -> tuple[float, float]:  # fmt: skip
    """The two failure indices of a bond (failed at >= 1): tension and bending,
    max(F_n/A, 0)/sigma_t + (|M| w/2I)/sigma_f (a linear interaction: pure tension fails at
    sigma_t, pure bending at sigma_f), and shear, (|F_s|/A)/tau."""
    return max(axial, 0.0) / tensile + bending / flexural, shear / shear_strength


@kernel
def bond_energy(
    normal: float, shear: float, moment: float, k_n: float, k_s: float, area: float, inertia: float
) -> float:
    """Elastic energy stored in a bond (J)."""
    return (
        normal * normal / (2.0 * k_n * area)
        + shear * shear / (2.0 * k_s * area)
        + moment * moment / (2.0 * k_n * inertia)
    )


@kernel
def stefan_thickness(thickness: float, degrees_below: float, conductivity: float,
                     density: float, latent_heat: float, dt: float) -> float:  # fmt: skip
    """Refrozen ice thickness after dt under Stefan's law (m): t^2 grows by
    2 k_i (T_f - T_s) dt / (rho_i L_f), with the surface ``degrees_below`` (K) under freezing."""
    if degrees_below <= 0.0:
        return thickness
    return math.sqrt(
        thickness * thickness + 2.0 * conductivity * degrees_below * dt / (density * latent_heat)
    )

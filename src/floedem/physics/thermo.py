"""Column thermodynamics of one particle: a zero-layer ice (and snow) model after Semtner (1976).

Units: SI (W/m^2, K, m, kg, s, Pa); temperatures in kelvin. Fluxes are positive *into* the
surface (the ice or the water). The sources of each formula are in the docstrings and in
docs/model.md, Sec. 12, where the readings are argued.

The ice has no heat capacity: the heat conducted through ice and snow, F_c = (T_b - T_s) /
(h_i/k_i + h_s/k_s), is the same at the base (at the freezing point T_b) and the surface. The
surface temperature T_s balances the atmosphere's net flux F_atm(T_s) against F_c; where that
balance lies above melting, T_s is held at melting and the excess melts snow, then ice, from
the top. At the base, rho_i L dh/dt = F_c - F_w grows or melts ice (F_w: the ocean's heat).
"""

from __future__ import annotations

import math

from floedem._jit import kernel

STEFAN_BOLTZMANN = 5.670374419e-8
"""Stefan-Boltzmann constant sigma (W m^-2 K^-4)."""
ZERO_CELSIUS = 273.15
"""0 degrees Celsius in kelvin (the melting point of fresh ice and snow)."""
WATER_VAPOUR_RATIO = 0.622
"""Ratio of the molar masses of water vapour and dry air (-)."""
NEWTON_ITERATIONS = 50
"""Most Newton iterations for the surface temperature."""
NEWTON_TOLERANCE = 1.0e-10
"""Newton stops when the surface temperature changes by less than this (K)."""


@kernel
def saturation_vapour_pressure(temperature: float, over_ice: bool) -> float:
    """Saturation vapour pressure (Pa) over ice or water: the Magnus forms of WMO (2008),
    e_s = 611.2 exp(a t / (b + t)), t in C, a, b = 22.46, 272.62 (ice) or 17.62, 243.12 (water)."""
    t = temperature - ZERO_CELSIUS
    if over_ice:
        return 611.2 * math.exp(22.46 * t / (272.62 + t))
    return 611.2 * math.exp(17.62 * t / (243.12 + t))


@kernel
def specific_humidity(vapour_pressure: float, pressure: float) -> float:
    """Specific humidity q (kg/kg) of air with vapour pressure e at pressure p (Pa):
    q = 0.622 e / (p - 0.378 e)."""
    return (
        WATER_VAPOUR_RATIO
        * vapour_pressure
        / (pressure - (1.0 - WATER_VAPOUR_RATIO) * vapour_pressure)
    )


@kernel
def freezing_point(salinity: float) -> float:
    """Freezing point of sea water at the surface (K) from its salinity S (g/kg), UNESCO (1983)
    after Millero (1978): T_f = -0.0575 S + 1.710523e-3 S^1.5 - 2.154996e-4 S^2 (C)."""
    s = max(salinity, 0.0)
    return ZERO_CELSIUS - 0.0575 * s + 1.710523e-3 * s * math.sqrt(s) - 2.154996e-4 * s * s


@kernel
def conductive_flux(
    base_temperature, surface_temperature, ice_thickness, snow_depth, k_ice, k_snow
):
    """Heat conducted up through ice and snow (W/m^2), Semtner (1976) zero-layer:
    F_c = (T_b - T_s) / (h_i/k_i + h_s/k_s)."""
    return (base_temperature - surface_temperature) / (ice_thickness / k_ice + snow_depth / k_snow)


@kernel
def atmosphere_flux(
    surface_temperature, albedo, emissivity, shortwave, longwave, air_temperature,
    humidity, wind_speed, pressure, air_density, sensible_coefficient, latent_coefficient,
    air_heat_capacity, latent_heat, over_ice,
):  # fmt: skip
    """Net heat into a surface at T_s from the atmosphere (W/m^2), and its derivative in T_s:
    (1 - alpha) SW + eps LW - eps sigma T_s^4 + rho_a c_p C_H |U| (T_a - T_s)
    + rho_a L C_E |U| (q_a - q_s(T_s)) (bulk formulae, Parkinson & Washington 1979)."""
    bulk = air_density * wind_speed
    e_s = saturation_vapour_pressure(surface_temperature, over_ice)
    q_s = specific_humidity(e_s, pressure)
    t = surface_temperature - ZERO_CELSIUS
    a, b = (22.46, 272.62) if over_ice else (17.62, 243.12)
    dq_dt = q_s * (a * b / ((b + t) * (b + t))) * pressure / (pressure - 0.378 * e_s)
    flux = (
        (1.0 - albedo) * shortwave
        + emissivity * longwave
        - emissivity * STEFAN_BOLTZMANN * surface_temperature**4
        + bulk * air_heat_capacity * sensible_coefficient * (air_temperature - surface_temperature)
        + bulk * latent_heat * latent_coefficient * (humidity - q_s)
    )
    slope = (
        -4.0 * emissivity * STEFAN_BOLTZMANN * surface_temperature**3
        - bulk * air_heat_capacity * sensible_coefficient
        - bulk * latent_heat * latent_coefficient * dq_dt
    )
    return flux, slope


@kernel
def surface_temperature(
    base_temperature, ice_thickness, snow_depth, k_ice, k_snow, albedo, emissivity, shortwave,
    longwave, air_temperature, humidity, wind_speed, pressure, air_density, sensible_coefficient,
    latent_coefficient, air_heat_capacity, latent_heat, melting_point, first_guess,
):  # fmt: skip
    """Surface temperature T_s (K) of ice (and snow) that balances F_atm(T_s) + F_c(T_s) = 0
    (Newton's method from ``first_guess``), held at ``melting_point`` where the balance lies above
    it; returns T_s and the excess F_atm + F_c (W/m^2) that melts the top (0 below melting)."""
    resistance = ice_thickness / k_ice + snow_depth / k_snow
    ts = min(first_guess, melting_point)
    for _ in range(NEWTON_ITERATIONS):
        f, df = atmosphere_flux(
            ts, albedo, emissivity, shortwave, longwave, air_temperature, humidity, wind_speed,
            pressure, air_density, sensible_coefficient, latent_coefficient, air_heat_capacity,
            latent_heat, True,
        )  # fmt: skip
        g = f + (base_temperature - ts) / resistance
        dg = df - 1.0 / resistance
        step = g / dg
        ts -= step
        if abs(step) < NEWTON_TOLERANCE:
            break
    if ts < melting_point:
        return ts, 0.0
    f, _ = atmosphere_flux(
        melting_point, albedo, emissivity, shortwave, longwave, air_temperature, humidity,
        wind_speed, pressure, air_density, sensible_coefficient, latent_coefficient,
        air_heat_capacity, latent_heat, True,
    )  # fmt: skip
    return melting_point, f + (base_temperature - melting_point) / resistance


@kernel
def ocean_heat_flux(water_density, water_heat_capacity, transfer_coefficient, friction_velocity,
                    water_temperature, freezing_temperature):  # fmt: skip
    """Heat from the mixed layer into the ice base (W/m^2), McPhee (1992):
    F_w = rho_w c_w c_h u* (T_w - T_f), none from water at or below freezing."""
    excess = max(water_temperature - freezing_temperature, 0.0)
    return water_density * water_heat_capacity * transfer_coefficient * friction_velocity * excess


@kernel
def friction_velocity(water_drag_coefficient, du, dv, minimum):
    """Friction velocity u* = sqrt(C_w) |V_ice - V_water| (m/s) under the ice, at least
    ``minimum`` (McPhee 1992; CICE's floor)."""
    return max(math.sqrt(water_drag_coefficient) * math.sqrt(du * du + dv * dv), minimum)


@kernel
def new_ice_concentration(
    concentration, frozen_volume, collection_thickness, area, max_concentration
):
    """Concentration after ``frozen_volume`` (m^3) of new ice forms in the open part of a disk of
    ``area`` (m^2): Hibler (1979), the new ice spreads at the collection thickness h_0, so
    dN = V / (h_0 A), up to N_max."""
    return min(concentration + frozen_volume / (collection_thickness * area), max_concentration)

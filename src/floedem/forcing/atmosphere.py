"""The atmosphere and ocean the thermodynamics sees: air temperature, humidity, radiation,
pressure, snowfall, mixed-layer temperature and salinity. Units: K, kg/kg, W/m^2, Pa,
kg m^-2 s^-1 (snowfall as water equivalent), g/kg.

Each quantity is a number (uniform and steady) or a function ``f(x, y, t)`` of the plane
position (m, arrays of the particles) and the model time (s) returning the values at the
particles (or one number): an annual cycle, a cold-air outbreak, a warm inflow. The wind speed
over the ice is the model's own wind field (Eq. 1's), taken as the 10 m wind. A
:class:`AtmosphereSample` holds the values at the particles for one thermodynamic step.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, fields

import numpy as np

from floedem.errors import InputError

Value = float | Callable[[np.ndarray, np.ndarray, float], np.ndarray | float]

STANDARD_PRESSURE = 101325.0
"""Sea-level pressure (Pa) where none is given."""
DEFAULT_SALINITY = 32.0
"""Mixed-layer salinity (g/kg) where none is given (its freezing point is -1.75 C)."""

LIMITS = {
    "air_temperature": (150.0, 350.0),
    "dew_point": (150.0, 350.0),
    "specific_humidity": (0.0, 0.1),
    "shortwave": (0.0, 1500.0),
    "longwave": (0.0, 800.0),
    "pressure": (5.0e4, 1.2e5),
    "snowfall": (0.0, 0.1),
    "water_temperature": (260.0, 320.0),
    "salinity": (0.0, 45.0),
}
"""Plausible range of every quantity (SI): values outside it are refused, as they are almost
always a unit slip (degrees C for K, hPa for Pa, mm/day for kg m^-2 s^-1)."""
UNITS = {
    "air_temperature": "K",
    "dew_point": "K",
    "specific_humidity": "kg/kg",
    "shortwave": "W/m^2",
    "longwave": "W/m^2",
    "pressure": "Pa",
    "snowfall": "kg m-2 s-1",
    "water_temperature": "K",
    "salinity": "g/kg",
}


@dataclass(frozen=True)
class AtmosphereSample:
    """The atmosphere and ocean at the particles for one thermodynamic step, arrays (n,)."""

    air_temperature: np.ndarray
    humidity: np.ndarray  # specific humidity (kg/kg); from the dew point where that was given
    shortwave: np.ndarray
    longwave: np.ndarray
    pressure: np.ndarray
    snowfall: np.ndarray
    water_temperature: np.ndarray  # NaN: at its freezing point
    salinity: np.ndarray


@dataclass(frozen=True)
class Atmosphere:
    """Uniform values or functions ``f(x, y, t)`` for each quantity (see the module).

    Give the humidity as ``dew_point`` (K, as ERA5's d2m) or ``specific_humidity`` (kg/kg), not
    both. ``water_temperature`` None keeps the mixed layer at its freezing point (no ocean heat
    under the ice; open water that loses heat freezes).
    """

    air_temperature: Value
    shortwave: Value
    longwave: Value
    dew_point: Value | None = None
    specific_humidity: Value | None = None
    pressure: Value = STANDARD_PRESSURE
    snowfall: Value = 0.0
    water_temperature: Value | None = None
    salinity: Value = DEFAULT_SALINITY

    def __post_init__(self) -> None:
        if (self.dew_point is None) == (self.specific_humidity is None):
            raise InputError(
                "atmosphere: give the humidity as dew_point (K) or as specific_humidity (kg/kg), "
                "one of them"
            )
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None or callable(value):
                continue
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise InputError(
                    f"atmosphere.{f.name}: {value!r}; a number in {UNITS[f.name]} or a function "
                    "f(x, y, t)"
                )
            _check_range(f.name, np.asarray([float(value)]), None)

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> AtmosphereSample:
        """The values at the particles (plane m) at model time t (s), checked."""
        n = len(x)
        values = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is None:
                continue
            raw = value(x, y, t) if callable(value) else value
            array = np.broadcast_to(np.asarray(raw, dtype=np.float64), (n,)).copy()
            _check_range(f.name, array, t)
            values[f.name] = array
        if "dew_point" in values:
            humidity = saturation_humidity(values.pop("dew_point"), values["pressure"])
        else:
            humidity = values.pop("specific_humidity")
        water = values.pop("water_temperature", np.full(n, np.nan))
        return AtmosphereSample(humidity=humidity, water_temperature=water, **values)

    def describe(self) -> dict:
        """The quantities in words (numbers, or the function's name), for the metadata."""
        out = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if value is not None:
                out[f.name] = getattr(value, "__name__", "function") if callable(value) else value
        return out


def saturation_humidity(dew_point: np.ndarray, pressure: np.ndarray) -> np.ndarray:
    """Specific humidity (kg/kg) of air whose dew point (K) is given, at pressure (Pa): the
    saturation vapour pressure over water at the dew point (WMO 2008 Magnus form)."""
    t = np.asarray(dew_point, dtype=np.float64) - 273.15
    e = 611.2 * np.exp(17.62 * t / (243.12 + t))
    return 0.622 * e / (pressure - 0.378 * e)


def _check_range(name: str, values: np.ndarray, t: float | None) -> None:
    lo, hi = LIMITS[name]
    bad = ~np.isfinite(values) | (values < lo) | (values > hi)
    if bad.any():
        where = "" if t is None else f" at t = {t:.6g} s, particle {int(np.argmax(bad))}"
        value = float(values[np.argmax(bad)])
        hint = " (kelvin, not degrees C?)" if "temperature" in name or name == "dew_point" else ""
        raise InputError(
            f"atmosphere.{name}: {value if math.isfinite(value) else 'NaN'}{where}; expected "
            f"{lo:g} to {hi:g} {UNITS[name]}{hint}"
        )

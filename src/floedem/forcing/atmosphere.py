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
from floedem.forcing.settings import DEFAULT_LAND_FILL
from floedem.parameters import MAX_SALINITY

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
    "salinity": (0.0, MAX_SALINITY),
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


# ------------------------------------------------------------------------- from files --
QUANTITY_OF = {
    "air_temperature": "temperature",
    "dew_point": "temperature",
    "specific_humidity": "fraction",
    "pressure": "pressure",
    "shortwave": "flux",
    "longwave": "flux",
    "snowfall": "mass_flux",
    "precipitation": "mass_flux",
    "water_temperature": "temperature",
    "salinity": "salinity",
}
"""What each quantity is, as :data:`floedem.forcing.file_units.SI_UNITS` names it."""
ACCUMULATED_AS = {"flux": "energy_per_area", "mass_flux": "length"}
"""What an accumulated flux is written as: energy (J m-2, ERA5 ssrd/strd) or a depth of water
(m of water equivalent, ERA5 sf), over each record's accumulation period."""
FRESH_WATER_DENSITY = 1000.0
"""Density (kg/m^3) by which a depth of water equivalent is a mass per area."""


class GriddedValue:
    """One quantity read from NetCDF files, a function f(x, y, t) of the particles (and the
    freeze-up cells) for :class:`Atmosphere`; NaN or a point outside the grid is an InputError
    naming the file, the time and the place."""

    def __init__(self, field, quantity: str, accumulated: bool) -> None:
        self.field = field
        self.quantity = quantity
        self.accumulated = accumulated
        self.__name__ = f"{field.variables[0]} in {field.file_summary()}" + (
            " (accumulated)" if accumulated else ""
        )

    def __call__(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        x, y = np.asarray(x, float), np.asarray(y, float)
        values, status = self.field.sample_with_status(x, y, t)
        bad = np.flatnonzero(status)
        if len(bad):
            i = int(bad[0])
            raise InputError(
                self.field.problem_message(int(status[i]), t, float(x[i]), float(y[i]), len(bad))
            )
        return values[:, 0]


class SnowFromPrecipitation:
    """Snowfall from a total precipitation (ERA5 ``tp``) where the files have no snowfall:
    all of it where the 2 m air is below 0 C, none above (docs/model.md, Sec. 12)."""

    def __init__(self, precipitation: GriddedValue, air_temperature) -> None:
        self.precipitation = precipitation
        self.air_temperature = air_temperature
        self.__name__ = f"{precipitation.__name__} where the air is below 0 C"

    def __call__(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        air = self.air_temperature
        t_air = air(x, y, t) if callable(air) else np.full(len(x), float(air))
        return np.where(t_air < MELTING_POINT, self.precipitation(x, y, t), 0.0)


MELTING_POINT = 273.15
"""0 C in kelvin: precipitation in colder air falls as snow."""


def gridded_value(
    paths, quantity: str, variable: str, projection, origin, land_fill: int,
    accumulation_hours: float | None = None,
) -> GriddedValue:  # fmt: skip
    """A :class:`GriddedValue` of ``variable`` in ``paths`` for ``quantity`` (a key of
    QUANTITY_OF). A flux written as an accumulation (J m-2, m of water equivalent) is divided by
    its accumulation period (``accumulation_hours``; default the records' spacing, ERA5's hour)
    and taken at the middle of that period."""
    import xarray as xr

    from floedem.forcing.file_units import SI_UNITS, parse_units, written_units
    from floedem.forcing.gridded import GriddedField, expand_paths, to_datetime64

    kind = QUANTITY_OF[quantity]
    files = expand_paths(paths, quantity)
    with xr.open_dataset(files[0]) as ds:
        written = written_units(ds[variable].attrs)
    accumulated = False
    if kind in ACCUMULATED_AS and written is not None:
        from cf_units import Unit

        unit = parse_units(written, f"{files[0]}, variable {variable!r}")
        accumulated = unit.is_convertible(Unit(SI_UNITS[ACCUMULATED_AS[kind]]))
    options = {"names": {"value": variable}, "projection": projection, "land_fill": land_fill}
    if not accumulated:
        return GriddedValue(
            GriddedField.from_files(files, "scalar", origin=origin, quantity=kind, **options),
            quantity,
            False,
        )
    accumulation = ACCUMULATED_AS[kind]
    probe = GriddedField.from_files(
        files, "scalar", origin=origin, quantity=accumulation, **options
    )
    period = (
        3600.0 * accumulation_hours
        if accumulation_hours is not None
        else float(np.median(np.diff(probe.times)))
    )
    start = probe.origin if origin is None else to_datetime64(origin, "origin")
    probe.close()
    scale = (1.0 if kind == "flux" else FRESH_WATER_DENSITY) / period
    shifted = start + np.timedelta64(round(500.0 * period), "ms")
    field = GriddedField.from_files(
        files, "scalar", origin=shifted, quantity=accumulation, scale=scale, **options
    )
    return GriddedValue(field, quantity, True)


def atmosphere_from_files(
    air_files=None,
    ocean_files=None,
    *,
    projection,
    origin,
    defaults: dict | None = None,
    names: dict | None = None,
    land_fill: int = DEFAULT_LAND_FILL,
    accumulation_hours: float | None = None,
) -> Atmosphere:
    """An :class:`Atmosphere` whose quantities come from reanalysis (``air_files``: ERA5 t2m,
    d2m, msl, ssrd, strd, sf, ...) and ocean files (``ocean_files``: CMEMS thetao, so), found
    by their usual and CF standard names (or ``names``, quantity -> variable), the others from
    ``defaults`` (numbers). The humidity is the dew point where the files have one, else the
    specific humidity, else the defaults'. Times are model seconds after ``origin``."""
    import xarray as xr

    from floedem.forcing.gridded import expand_paths
    from floedem.forcing.names import ATMOSPHERE_NAMES, OCEAN_NAMES, find_variable

    values: dict = dict(defaults or {})
    names = dict(names or {})
    unknown = sorted(set(names) - set(QUANTITY_OF))
    if unknown:
        raise InputError(
            f"atmosphere names: unknown quantities {unknown}; allowed {list(QUANTITY_OF)}"
        )
    for paths, table in ((air_files, ATMOSPHERE_NAMES), (ocean_files, OCEAN_NAMES)):
        if paths is None:
            continue
        files = expand_paths(paths, "atmosphere" if table is ATMOSPHERE_NAMES else "ocean")
        with xr.open_dataset(files[0]) as ds:
            found = {}
            for quantity, (usual, standard) in table.items():
                try:
                    found[quantity] = find_variable(
                        ds, usual, standard, quantity, str(files[0]), given=names.get(quantity)
                    )
                except InputError:
                    if quantity in names:
                        raise
        for quantity, variable in found.items():
            values[quantity] = gridded_value(
                files, quantity, variable, projection, origin, land_fill, accumulation_hours
            )
    precipitation = values.pop("precipitation", None)
    if isinstance(precipitation, GriddedValue) and not isinstance(
        values.get("snowfall"), GriddedValue
    ):
        values["snowfall"] = SnowFromPrecipitation(precipitation, values["air_temperature"])
    if isinstance(values.get("dew_point"), GriddedValue):
        values.pop("specific_humidity", None)
    elif isinstance(values.get("specific_humidity"), GriddedValue):
        values.pop("dew_point", None)
    elif values.get("dew_point") is not None:
        values.pop("specific_humidity", None)
    return Atmosphere(**{k: v for k, v in values.items() if v is not None})

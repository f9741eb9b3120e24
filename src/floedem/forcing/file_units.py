"""Units of the variables in users' files, read from their ``units`` attributes (cf-units).

Everything floedem computes with is SI: velocities in m/s, lengths (sea-surface height, ice
thickness, projected coordinates) in m, concentrations as a fraction (-). A file says what its
numbers are in its variables' ``units`` attribute; :func:`si_units` reads it (or the units the
user declares for a file that has none), checks that it is the right kind of quantity and gives
a :class:`UnitConversion` to SI. Units are parsed by cf-units (UDUNITS-2), so "m s-1",
"m s**-1", "m/s", "km h-1", "cm s-1", "knots", "cm", "km", "1", "%" and "percent" all work.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from cf_units import Unit

from floedem.errors import InputError

SI_UNITS = {
    "velocity": "m s-1",
    "length": "m",
    "fraction": "1",
    "temperature": "K",
    "pressure": "Pa",
    "flux": "W m-2",
    "energy_per_area": "J m-2",
    "mass_flux": "kg m-2 s-1",
    "salinity": "1e-3",
}
"""The SI unit each kind of quantity is converted to (salinity in g/kg, as 1e-3)."""

ALIASES = {
    "fraction": "1",
    "dimensionless": "1",
    "(0 - 1)": "1",
    "(0-1)": "1",
    "0-1": "1",
    "percentage": "%",
    "(0 - 100)": "%",
    "m of water equivalent": "m",
    "psu": "1e-3",
    "pss-78": "1e-3",
    "degrees_c": "degC",
    "degree_c": "degC",
}
"""Units seen in sea-ice files that UDUNITS does not parse, and what they mean."""


@dataclass(frozen=True)
class UnitConversion:
    """Conversion of one variable's values from its file's units (``text``) to SI."""

    text: str
    unit: Unit
    target: Unit

    @property
    def factor(self) -> float:
        """SI value of one file unit (e.g. 0.01 for "%" or "cm", 1/3.6 for "km h-1")."""
        return float(self.unit.convert(1.0, self.target)) - self.offset

    @property
    def offset(self) -> float:
        """SI value of the file's zero (0 for every unit floedem reads)."""
        return float(self.unit.convert(0.0, self.target))

    @property
    def is_si(self) -> bool:
        """True if the values need no conversion."""
        return self.unit == self.target

    def __call__(self, values: np.ndarray) -> np.ndarray:
        """``values`` (in the file's units) in SI, as float64."""
        values = np.asarray(values, dtype=np.float64)
        if self.is_si:
            return values
        return np.asarray(self.unit.convert(values, self.target), dtype=np.float64)


def parse_units(text: str, where: str) -> Unit:
    """The cf-units Unit of ``text``; an InputError naming ``where`` if it does not parse."""
    clean = str(text).strip()
    clean = ALIASES.get(clean.lower(), clean)
    try:
        unit = Unit(clean)
    except ValueError:
        raise InputError(
            f"{where}: units {text!r} are not understood (UDUNITS syntax, e.g. 'm s-1', "
            "'km h-1', 'cm', '1' or '%')"
        ) from None
    if unit.is_unknown() or unit.is_no_unit():
        raise InputError(f"{where}: units {text!r} say nothing about what the numbers are")
    return unit


def written_units(attrs: Mapping) -> str | None:
    """The ``units`` attribute of a variable (None if absent or blank)."""
    text = attrs.get("units")
    if text is None or not str(text).strip():
        return None
    return str(text).strip()


def si_units(
    written: str | None,
    declared: str | None,
    quantity: str,
    where: str,
    declare: str,
) -> UnitConversion:
    """The conversion to SI of a variable whose file says ``written`` (None: no units).

    Args:
        written: the variable's ``units`` attribute, or None.
        declared: the units the user declared for it (used where the file has none), or None.
        quantity: "velocity", "length" or "fraction" (see :data:`SI_UNITS`).
        where: the file and variable, for messages.
        declare: how to declare the units, for the message when there are none, e.g.
            ``"units={'u': 'm s-1'}"``.

    Units that are not of ``quantity`` (e.g. "K" for a wind), that do not parse, or that
    differ from the declared ones, and a variable with neither, are InputErrors.
    """
    target = Unit(SI_UNITS[quantity])
    if written is None and declared is None:
        raise InputError(
            f"{where}: no 'units' attribute, so floedem cannot tell what the numbers are; "
            f"declare them with {declare}, or add a units attribute to the file"
        )
    if written is not None and declared is not None:
        if parse_units(written, where) != parse_units(declared, f"{where} (declared)"):
            raise InputError(
                f"{where}: the file says units {written!r} but {declared!r} were declared; "
                "declare units only for files that have none (remove the declaration, or fix "
                "the file's attribute)"
            )
    text = written if written is not None else declared
    unit = parse_units(text, where)
    if not unit.is_convertible(target):
        raise InputError(
            f"{where}: units {text!r} are not a {quantity} (they do not convert to "
            f"{SI_UNITS[quantity]!r}); is this the right variable?"
        )
    return UnitConversion(text, unit, target)


def is_length(text: str | None) -> bool:
    """True if ``text`` are units of length (m, km, ...)."""
    if text is None:
        return False
    try:
        return parse_units(text, "").is_convertible(Unit("m"))
    except InputError:
        return False

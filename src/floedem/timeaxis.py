"""The CF time axis of floedem's output files, and reading it back.

Both output files store model time as ``seconds since <origin>`` (``calendar = "standard"``),
the values being the model clock in seconds. The origin is the date of model time 0 when the
run knows one (a scenario's ``start`` metadata, or the origin of its gridded forcing), else
:data:`NOMINAL_ORIGIN`, and the global attributes ``time_origin`` (ISO 8601) and
``time_origin_nominal`` ("yes" or "no") say which. xarray decodes such a time to datetime64;
:func:`elapsed_seconds` gives the seconds since model time 0 from either a decoded or a raw
time, and :func:`time_label` the text figures and ``floedem info`` show (a date for dated runs,
elapsed days for nominal ones).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

NOMINAL_ORIGIN = "2000-01-01T00:00:00"
"""Origin written when a run knows no date: model time 0 is then this nominal date."""

DAY_SECONDS = 86400.0

ORIGIN_ATTRIBUTES = ("time_origin", "time_origin_nominal")
"""Global attributes that name the origin of the time axis; copied by derived datasets."""


def _iso(stamp: np.datetime64) -> str:
    return str(np.datetime_as_string(stamp.astype("datetime64[s]"), unit="s"))


def run_origin(metadata: Mapping[str, Any] | None, forcing: Any = None) -> tuple[str, bool]:
    """The date of model time 0 (ISO 8601, seconds) and whether it is nominal.

    Taken from the ``start`` entry of ``metadata`` (real-sea scenarios), else from the origin
    of the first gridded forcing field (``forcing.gridded()``), else :data:`NOMINAL_ORIGIN`.
    """
    start = (metadata or {}).get("start")
    if start:
        return _iso(np.datetime64(str(start))), False
    gridded = getattr(forcing, "gridded", None)
    fields = gridded() if callable(gridded) else []
    for _, field in fields:
        origin = getattr(field, "origin", None)
        if origin is not None:
            return _iso(np.datetime64(origin)), False
    return NOMINAL_ORIGIN, True


def time_attributes(origin: str, nominal: bool) -> dict[str, str]:
    """CF attributes of the ``time`` variable for model time 0 at ``origin``."""
    attrs = {
        "standard_name": "time",
        "long_name": "time",
        "units": f"seconds since {origin.replace('T', ' ')}",
        "calendar": "standard",
        "axis": "T",
    }
    if nominal:
        attrs["comment"] = (
            f"the run has no calendar date: model time 0 is the nominal date {origin}; "
            "only the elapsed time is meaningful"
        )
    else:
        attrs["comment"] = f"model time 0 is {origin}, the start of the run"
    return attrs


def origin_attributes(origin: str, nominal: bool) -> dict[str, str]:
    """Global attributes naming the origin: ``time_origin`` and ``time_origin_nominal``."""
    return {"time_origin": origin, "time_origin_nominal": "yes" if nominal else "no"}


def write_time_variable(ds: Any, origin: str, nominal: bool) -> Any:
    """Create the unlimited ``time`` dimension and variable (f8) of a netCDF4 dataset."""
    ds.createDimension("time", None)
    t = ds.createVariable("time", "f8", ("time",))
    for key, value in time_attributes(origin, nominal).items():
        t.setncattr(key, value)
    for key, value in origin_attributes(origin, nominal).items():
        ds.setncattr(key, value)
    return t


def dataset_origin(ds: Any) -> tuple[np.datetime64 | None, bool]:
    """The origin of a dataset's time (None for files from before dated output) and whether
    it is nominal."""
    attrs = getattr(ds, "attrs", {})
    origin = attrs.get("time_origin")
    if origin is None:
        time = ds["time"] if "time" in ds.variables else None
        units = "" if time is None else str(time.encoding.get("units", ""))
        if " since " not in units:
            return None, True
        origin = units.split(" since ", 1)[1].strip()
        return np.datetime64(origin.replace(" ", "T"), "ns"), False
    return np.datetime64(str(origin), "ns"), attrs.get("time_origin_nominal", "no") == "yes"


def elapsed_seconds(ds: Any, time: Any = None) -> np.ndarray:
    """Seconds since model time 0 of ``time`` (default ``ds["time"]``), decoded or raw."""
    values = np.asarray((ds["time"] if time is None else time).values)
    if not np.issubdtype(values.dtype, np.datetime64):
        return values.astype(np.float64)
    origin, _ = dataset_origin(ds)
    if origin is None:
        origin = values.ravel()[0]
    return (values - origin) / np.timedelta64(1, "s")  # exact for whole nanoseconds


def date_of(ds: Any, seconds: float) -> str | None:
    """ "YYYY-MM-DD hh:mm" of model time ``seconds`` in a dated run; None for nominal ones."""
    origin, nominal = dataset_origin(ds)
    if origin is None or nominal:
        return None
    stamp = origin + np.timedelta64(round(seconds * 1e9), "ns")
    return str(np.datetime_as_string(stamp, unit="m")).replace("T", " ")


def time_label(ds: Any, seconds: float) -> str:
    """The time shown in titles: the date of a dated run ("2021-01-15 06:00 (t = 0.25 d)"),
    the elapsed days ("t = 4.50 d") of a nominal one."""
    date = date_of(ds, seconds)
    elapsed = f"t = {seconds / DAY_SECONDS:.2f} d"
    return elapsed if date is None else f"{date} ({elapsed})"

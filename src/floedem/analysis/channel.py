"""The channel case's measures, read from its output: front times and the jam's thickness.

Units: days for times, m for lengths. The front is the leading edge of the ice, max(x + D/2)
over the particles; it *leaves the bell mouth* when it passes the start of the narrow section
(``boom_x_m - narrow_length_m``, attributes of the output) and *reaches the boom* when it comes
within 1% of the initial diameter of ``boom_x_m`` (the paper reports 2.1 d and 4.5 d,
Sec. 3.1). The jam thickness is the largest of the along-channel thickness profile at the last
output: particle means in ``PROFILE_BINS`` equal bins from the ice edge to the boom.
"""

from __future__ import annotations

import math

import numpy as np
import xarray as xr

from floedem.timeaxis import elapsed_seconds
from floedem.units import DAY

PROFILE_BINS = 10
"""Bins of the along-channel profile, from the ice edge to the boom."""
BOOM_REACH = 0.01
"""The front reaches the boom within this fraction of the initial diameter."""
CHANNEL_ATTRIBUTES = ("boom_x_m", "narrow_length_m")
"""The output attributes the channel measures need (written by the channel scenario)."""


def is_channel(ds: xr.Dataset) -> bool:
    """Whether ``ds`` is the output of a channel run (it has the channel's attributes)."""
    return all(name in ds.attrs for name in CHANNEL_ATTRIBUTES)


def crossing_time(t: np.ndarray, series: np.ndarray, level: float) -> float:
    """First time the series reaches ``level`` (linear interpolation), NaN if never."""
    above = np.flatnonzero(series >= level)
    if len(above) == 0:
        return math.nan
    k = above[0]
    if k == 0:
        return float(t[0])
    return float(
        t[k - 1] + (level - series[k - 1]) / (series[k] - series[k - 1]) * (t[k] - t[k - 1])
    )


def front_times(ds: xr.Dataset) -> tuple[float, float]:
    """(leaves the bell mouth, reaches the boom) in days since the start; NaN if not reached."""
    t = elapsed_seconds(ds) / DAY
    boom = float(ds.attrs["boom_x_m"])
    bell_end = boom - float(ds.attrs["narrow_length_m"])
    lead = (ds.x + 0.5 * ds.diameter).max("particle").values
    d0 = float(ds.diameter.isel(time=0).max())
    return crossing_time(t, lead, bell_end), crossing_time(t, lead, boom - BOOM_REACH * d0)


def thickness_profile(
    ds: xr.Dataset, bins: int = PROFILE_BINS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Bin edges (m), mean concentration and mean thickness per bin at the last output."""
    boom = float(ds.attrs["boom_x_m"])
    last = ds.isel(time=-1)
    x = np.asarray(last.x.values, dtype=float)
    ok = np.isfinite(x)
    edges = np.linspace(float(np.nanmin(x)), boom, bins + 1)
    which = np.clip(np.digitize(x[ok], edges) - 1, 0, bins - 1)
    count = np.maximum(np.bincount(which, minlength=bins), 1)
    n = np.bincount(which, np.asarray(last.concentration.values)[ok], bins) / count
    h = np.bincount(which, np.asarray(last.thickness.values)[ok], bins) / count
    return edges, n, h


def jam_thickness(ds: xr.Dataset) -> float:
    """The largest thickness of the along-channel profile at the last output (m)."""
    return float(np.nanmax(thickness_profile(ds)[2]))

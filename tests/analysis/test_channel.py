"""The channel's front times and jam thickness, on a dataset whose answers are known."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from floedem.analysis.channel import front_times, is_channel, jam_thickness, thickness_profile

DAY = 86400.0
BOOM, NARROW, DIAMETER = 100e3, 40e3, 1000.0
SPEED = 0.25
"""The front's speed (m/s): it starts with its lead edge at 0 and moves steadily."""


def _channel(times_days: np.ndarray) -> xr.Dataset:
    t = times_days * DAY
    lead = SPEED * t
    x = np.stack([lead - 0.5 * DIAMETER, lead - 3.5 * DIAMETER], axis=1)
    h = np.tile([2.0, 1.0], (t.size, 1))
    return xr.Dataset(
        {
            "x": (("time", "particle"), x),
            "diameter": (("time", "particle"), np.full(x.shape, DIAMETER)),
            "concentration": (("time", "particle"), np.full(x.shape, 0.9)),
            "thickness": (("time", "particle"), h),
        },
        coords={"time": t},
        attrs={"boom_x_m": BOOM, "narrow_length_m": NARROW},
    )


def test_front_times_and_jam_thickness() -> None:
    ds = _channel(np.linspace(0.0, 5.0, 21))
    assert is_channel(ds) and not is_channel(ds.drop_attrs())
    bell, boom = front_times(ds)
    # the lead edge is linear in time, so the interpolated crossings are exact
    assert bell == pytest.approx((BOOM - NARROW) / SPEED / DAY, rel=1e-12)
    assert boom == pytest.approx((BOOM - 0.01 * DIAMETER) / SPEED / DAY, rel=1e-12)
    jammed = _channel(np.array([0.0, (BOOM - 0.5 * DIAMETER) / SPEED / DAY]))  # at the boom
    edges, n, h = thickness_profile(jammed, bins=2)
    assert edges[0] == pytest.approx(BOOM - 4.0 * DIAMETER) and edges[-1] == BOOM
    assert list(h) == [1.0, 2.0] and list(n) == [0.9, 0.9]
    assert jam_thickness(jammed) == 2.0


def test_a_front_that_never_arrives() -> None:
    bell, boom = front_times(_channel(np.linspace(0.0, 1.0, 5)))  # 21.6 km in 1 d
    assert np.isnan(bell) and np.isnan(boom)

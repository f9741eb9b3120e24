"""Forcing files written for the tests: projected grids with fields linear in x, y and t."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from floedem.units import HOUR

START = np.datetime64("2021-01-15T00:00", "ns")


def hours(*values: float) -> np.ndarray:
    return START + (np.asarray(values) * HOUR * 1e9).astype("timedelta64[ns]")


SSH_NAMES = ("zos", "ssh")


def si_units(name: str) -> str:
    """The SI units a test file gives a variable: m for sea-surface height, else m/s."""
    return "m" if name in SSH_NAMES else "m s-1"


def write_plane(path, x, y, times, units=None, xy_units="m", **variables) -> None:
    """A projected-grid file; each variable is a function f(X, Y, t_seconds).

    Each variable gets the units ``units[name]`` (default :func:`si_units`; None: no units
    attribute), the coordinates x/y the units ``xy_units`` (the values are in them)."""
    units = units or {}
    t = (times - START) / np.timedelta64(1, "s")
    X, Y, T = np.meshgrid(x, y, t, indexing="xy")
    T = np.moveaxis(T, 2, 0)
    X = np.moveaxis(X, 2, 0)
    Y = np.moveaxis(Y, 2, 0)
    data = {}
    for name, f in variables.items():
        text = units.get(name, si_units(name))
        data[name] = (("time", "y", "x"), f(X, Y, T), {} if text is None else {"units": text})
    ds = xr.Dataset(
        data,
        coords={
            "time": times,
            "x": ("x", x, {"units": xy_units, "standard_name": "projection_x_coordinate"}),
            "y": ("y", y, {"units": xy_units, "standard_name": "projection_y_coordinate"}),
        },
    )
    ds.to_netcdf(path)


def linear_u(X, Y, T):
    return 0.3 + 2.0e-6 * X - 3.0e-6 * Y + 5.0e-5 * T


def linear_v(X, Y, T):
    return -0.2 + 1.0e-6 * X + 4.0e-6 * Y - 2.0e-5 * T


@pytest.fixture
def plane_current(tmp_path):
    x = np.linspace(-50e3, 50e3, 11)
    y = np.linspace(-40e3, 40e3, 9)
    path = tmp_path / "current.nc"
    write_plane(path, x, y, hours(0, 1, 2, 3), uo=linear_u, vo=linear_v)
    return path

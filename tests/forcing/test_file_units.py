"""Forcing read in the units its files say (cf-units): converted to SI, or refused by name."""

from __future__ import annotations

import numpy as np
import pytest
from pydantic import ValidationError

from floedem.errors import InputError
from floedem.forcing.file_units import parse_units, si_units
from floedem.forcing.gridded import GriddedField, SeaSurfaceHeightTilt
from floedem.forcing.settings import CurrentFileSettings, WindFileSettings
from floedem.units import HOUR

from .conftest import hours, linear_u, linear_v, write_plane

X = np.linspace(-50e3, 50e3, 11)
Y = np.linspace(-40e3, 40e3, 9)
KM_PER_H = 1000.0 / 3600.0  # m/s in one km/h, written out independently of cf-units


def points(rng, n=200):
    return rng.uniform(-50e3, 50e3, n), rng.uniform(-40e3, 40e3, n)


def in_units(f, factor):
    """The field f (m/s) in units of ``factor`` m/s."""
    return lambda X, Y, T: f(X, Y, T) / factor


@pytest.mark.parametrize(
    ("units", "factor"),
    [("km h-1", KM_PER_H), ("cm s-1", 0.01), ("km/h", KM_PER_H), ("knots", 1852.0 / 3600.0)],
)
def test_wind_in_other_units_is_read_in_m_per_s(tmp_path, rng, units, factor) -> None:
    path = tmp_path / "wind.nc"
    write_plane(
        path,
        X,
        Y,
        hours(0, 1, 2),
        units={"u10": units, "v10": units},
        u10=in_units(linear_u, factor),
        v10=in_units(linear_v, factor),
    )
    field = GriddedField.from_files(path, "wind")
    x, y = points(rng)
    got = field.sample(x, y, 1.5 * HOUR)
    np.testing.assert_allclose(got[:, 0], linear_u(x, y, 1.5 * HOUR), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(got[:, 1], linear_v(x, y, 1.5 * HOUR), rtol=1e-12, atol=1e-12)
    assert field.describe()["units"] == {"u10": units, "v10": units}


def test_scale_is_a_further_factor_after_the_units(tmp_path, rng) -> None:
    path = tmp_path / "wind.nc"
    units = {"u10": "km h-1", "v10": "km h-1"}
    write_plane(
        path,
        X,
        Y,
        hours(0, 1),
        units=units,
        u10=in_units(linear_u, KM_PER_H),
        v10=in_units(linear_v, KM_PER_H),
    )
    field = GriddedField.from_files(path, "wind", scale=0.5)
    x, y = points(rng)
    got = field.sample(x, y, 0.0)
    np.testing.assert_allclose(got[:, 0], 0.5 * linear_u(x, y, 0.0), rtol=1e-12)


def test_ssh_in_cm_gives_the_tilt_of_metres(tmp_path, rng) -> None:
    """xi = a x + b y in cm: grad(xi) is (a, b)/100 in m/m."""
    a, b = 2.0e-4, -1.0e-4  # cm per m
    path = tmp_path / "ssh.nc"
    write_plane(path, X, Y, hours(0, 1), units={"zos": "cm"}, zos=lambda X, Y, T: a * X + b * Y)
    tilt = SeaSurfaceHeightTilt.from_files(path)
    x, y = points(rng)
    got = tilt.field.sample(x, y, 0.0)
    np.testing.assert_allclose(got, np.tile([a / 100.0, b / 100.0], (len(x), 1)), rtol=1e-9)


def test_projected_coordinates_in_km(tmp_path, rng) -> None:
    path = tmp_path / "km.nc"
    write_plane(
        path,
        X / 1000.0,
        Y / 1000.0,
        hours(0, 1),
        xy_units="km",
        uo=lambda X, Y, T: linear_u(1000.0 * X, 1000.0 * Y, T),
        vo=lambda X, Y, T: linear_v(1000.0 * X, 1000.0 * Y, T),
    )
    field = GriddedField.from_files(path, "current")
    np.testing.assert_allclose(field.x_axis, X)
    x, y = points(rng)
    got = field.sample(x, y, 0.0)
    np.testing.assert_allclose(got[:, 0], linear_u(x, y, 0.0), rtol=1e-12, atol=1e-12)


def test_each_file_is_read_in_its_own_units(tmp_path) -> None:
    """Day one in m/s, day two in km/h: the wind is continuous across the files."""
    uniform = {"u10": lambda X, Y, T: np.full_like(X, 10.0), "v10": lambda X, Y, T: 0 * X}
    write_plane(tmp_path / "w1.nc", X, Y, hours(0, 1), **uniform)
    kmh = {"u10": lambda X, Y, T: np.full_like(X, 36.0), "v10": lambda X, Y, T: 0 * X}
    write_plane(tmp_path / "w2.nc", X, Y, hours(2, 3), units={"u10": "km h-1"}, **kmh)
    field = GriddedField.from_files(str(tmp_path / "w*.nc"), "wind")
    for t in (0.0, 1.5 * HOUR, 3 * HOUR):
        np.testing.assert_allclose(field.sample(np.zeros(1), np.zeros(1), t), [[10.0, 0.0]])


def test_units_of_another_quantity_are_refused_by_file_variable_and_units(tmp_path) -> None:
    path = tmp_path / "t.nc"
    write_plane(
        path, X, Y, hours(0, 1), units={"u10": "K"}, u10=linear_u, v10=linear_v
    )  # e.g. the 2 m temperature picked by mistake
    with pytest.raises(
        InputError, match=r"wind files: '.*t\.nc', variable 'u10': units 'K' are not a velocity"
    ):
        GriddedField.from_files(path, "wind")
    path = tmp_path / "s.nc"
    write_plane(path, X, Y, hours(0, 1), units={"zos": "m s-1"}, zos=linear_u)
    with pytest.raises(InputError, match=r"variable 'zos': units 'm s-1' are not a length"):
        SeaSurfaceHeightTilt.from_files(path)
    path = tmp_path / "c.nc"
    write_plane(path, X, Y, hours(0, 1), units={"uo": "furlongs per"}, uo=linear_u, vo=linear_v)
    with pytest.raises(InputError, match=r"variable 'uo': units 'furlongs per' are not understood"):
        GriddedField.from_files(path, "current")


def test_missing_units_are_refused_until_declared(tmp_path, rng) -> None:
    path = tmp_path / "bare.nc"
    write_plane(
        path,
        X,
        Y,
        hours(0, 1),
        units={"u10": None, "v10": None},
        u10=in_units(linear_u, KM_PER_H),
        v10=in_units(linear_v, KM_PER_H),
    )
    with pytest.raises(
        InputError, match=r"'.*bare\.nc', variable 'u10': no 'units' attribute.*units=\{'u': "
    ):
        GriddedField.from_files(path, "wind")
    field = GriddedField.from_files(path, "wind", units={"u": "km h-1", "v": "km h-1"})
    x, y = points(rng)
    np.testing.assert_allclose(field.sample(x, y, 0.0)[:, 1], linear_v(x, y, 0.0), rtol=1e-12)
    # declared units never override what a file says
    said = tmp_path / "said.nc"
    write_plane(said, X, Y, hours(0, 1), u10=linear_u, v10=linear_v)
    with pytest.raises(InputError, match=r"file says units 'm s-1' but 'km h-1' were declared"):
        GriddedField.from_files(said, "wind", units={"u": "km h-1"})
    with pytest.raises(InputError, match="unknown units key"):
        GriddedField.from_files(said, "wind", units={"speed": "m s-1"})


def test_settings_declare_units(tmp_path, rng) -> None:
    path = tmp_path / "c.nc"
    write_plane(
        path,
        X,
        Y,
        hours(0, 1),
        units={"uo": None, "vo": None, "zos": None},
        uo=in_units(linear_u, 0.01),
        vo=in_units(linear_v, 0.01),
        zos=lambda X, Y, T: 1.0e-4 * X,
    )
    settings = CurrentFileSettings(
        files=str(path), units={"u": "cm s-1", "v": "cm s-1", "ssh": "mm"}
    )
    x, y = points(rng)
    got = settings.field().sample(x, y, 0.0)
    np.testing.assert_allclose(got[:, 0], linear_u(x, y, 0.0), rtol=1e-12)
    tilt = settings.surface_tilt().field.sample(x, y, 0.0)
    np.testing.assert_allclose(tilt[:, 0], 1.0e-7, rtol=1e-9)  # 1e-4 mm per m
    with pytest.raises(ValidationError, match=r"unknown key.*ssh"):
        WindFileSettings(files="a.nc", units={"ssh": "m"})
    with pytest.raises(ValidationError, match="not understood"):
        WindFileSettings(files="a.nc", units={"u": "furlongs per"})


def test_si_units_conversions_against_written_out_factors() -> None:
    cases = [("m s**-1", "velocity", 1.0), ("km h-1", "velocity", KM_PER_H), ("cm", "length", 0.01)]
    cases += [("%", "fraction", 0.01), ("percent", "fraction", 0.01), ("1", "fraction", 1.0)]
    for text, quantity, factor in cases:
        conversion = si_units(text, None, quantity, "here", "")
        assert conversion.factor == pytest.approx(factor, rel=1e-12), text
        np.testing.assert_allclose(conversion(np.array([2.0, -3.0])), [2 * factor, -3 * factor])
    with pytest.raises(InputError, match="say nothing"):
        parse_units("unknown", "here")

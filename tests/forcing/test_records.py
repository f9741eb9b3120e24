"""Forcing records across files: gaps, duplicated times and overlapping files are refused by
name; the same record repeated is read once."""

from __future__ import annotations

import numpy as np
import pytest

from floedem.errors import InputError
from floedem.forcing.gridded import GriddedField
from floedem.forcing.records import stamp_text
from floedem.forcing.settings import WindFileSettings
from floedem.units import HOUR

from .conftest import hours, write_plane

X = np.linspace(-20e3, 20e3, 5)
Y = np.linspace(-10e3, 10e3, 3)


def hourly_wind(path, times, offset=0.0) -> None:
    """u = 5 + offset + t / 1 h (m/s), v = 0 at the given times."""
    write_plane(
        path,
        X,
        Y,
        times,
        u10=lambda X, Y, T: 5.0 + offset + T / HOUR + 0 * X,
        v10=lambda X, Y, T: 0 * X,
    )


def u_at(field: GriddedField, t: float) -> float:
    return float(field.sample(np.zeros(1), np.zeros(1), t)[0, 0])


def test_a_two_day_gap_is_refused_naming_files_and_times(tmp_path) -> None:
    hourly_wind(tmp_path / "w_a.nc", hours(*range(11)))
    hourly_wind(tmp_path / "w_b.nc", hours(*range(59, 70)))
    pattern = str(tmp_path / "w_*.nc")
    last, first = stamp_text(hours(10)[0]), stamp_text(hours(59)[0])
    assert (last, first) == ("2021-01-15T10:00:00", "2021-01-17T11:00:00")
    with pytest.raises(
        InputError,
        match=rf"wind files: 49 h without a record between {last} \('.*w_a\.nc'\) and "
        rf"{first} \('.*w_b\.nc'\), more than 3 times the median spacing of 1 h",
    ):
        GriddedField.from_files(pattern, "wind")
    # one file with a hole in it, too
    hourly_wind(tmp_path / "holey.nc", hours(0, 1, 2, 3, 7, 8))
    with pytest.raises(InputError, match=r"4 h without a record between 2021-01-15T03:00:00"):
        GriddedField.from_files(tmp_path / "holey.nc", "wind")
    # allowed when asked for, then interpolated across as before
    field = GriddedField.from_files(pattern, "wind", max_gap=49 * HOUR)
    assert u_at(field, 34.5 * HOUR) == pytest.approx(5.0 + 34.5)
    settings = WindFileSettings(files=pattern, max_gap_hours=48.0)
    with pytest.raises(InputError, match=r"more than max_gap 48 h"):
        settings.field()
    assert len(WindFileSettings(files=pattern, max_gap_hours=50.0).field().times) == 22
    with pytest.raises(InputError, match="max_gap"):
        GriddedField.from_files(pattern, "wind", max_gap=-1.0)


def test_a_gap_of_three_spacings_is_allowed(tmp_path) -> None:
    hourly_wind(tmp_path / "w.nc", hours(0, 1, 2, 5, 6, 7))
    field = GriddedField.from_files(tmp_path / "w.nc", "wind")
    assert u_at(field, 3.5 * HOUR) == pytest.approx(8.5)


def test_a_time_stamp_twice_in_one_file_with_different_data_is_refused(tmp_path) -> None:
    times = hours(0, 1, 2, 2, 3)  # the second 02:00 holds u = 5 + 3, the first 5 + 2
    write_plane(
        tmp_path / "dup.nc",
        X,
        Y,
        times,
        u10=lambda X, Y, T: 5.0 + np.arange(5)[:, None, None] + 0 * X,
        v10=lambda X, Y, T: 0 * X,
    )
    with pytest.raises(
        InputError,
        match=r"wind files: '.*dup\.nc' has two records at 2021-01-15T02:00:00 with different",
    ):
        GriddedField.from_files(tmp_path / "dup.nc", "wind")


def test_two_files_with_the_same_times_and_different_data_are_refused(tmp_path) -> None:
    hourly_wind(tmp_path / "analysis.nc", hours(0, 1, 2, 3))
    hourly_wind(tmp_path / "forecast.nc", hours(0, 1, 2, 3), offset=0.5)
    with pytest.raises(
        InputError,
        match=r"'.*analysis\.nc' and '.*forecast\.nc' both have a record at "
        r"2021-01-15T00:00:00 with different data",
    ):
        GriddedField.from_files(str(tmp_path / "*.nc"), "wind")


def test_the_same_record_in_two_files_is_read_once(tmp_path) -> None:
    """Day files that both hold the midnight between them, with the same values."""
    hourly_wind(tmp_path / "day1.nc", hours(0, 1, 2, 3))
    hourly_wind(tmp_path / "day2.nc", hours(3, 4, 5, 6))
    field = GriddedField.from_files(str(tmp_path / "day*.nc"), "wind")
    np.testing.assert_array_equal(field.times, np.arange(7) * HOUR)
    for t in (0.5, 2.9, 3.0, 3.5, 6.0):
        assert u_at(field, t * HOUR) == pytest.approx(5.0 + t)
    # and a file given twice is the same data
    twice = GriddedField.from_files([tmp_path / "day1.nc", tmp_path / "day1.nc"], "wind")
    assert len(twice.times) == 4


def test_files_whose_records_interleave_are_refused(tmp_path) -> None:
    hourly_wind(tmp_path / "even.nc", hours(0, 2, 4, 6))
    hourly_wind(tmp_path / "odd.nc", hours(1, 3, 5, 7), offset=1.0)
    with pytest.raises(
        InputError,
        match=r"'.*even\.nc' and '.*odd\.nc' both cover 2021-01-15T01:00:00 to "
        r"2021-01-15T06:00:00, with records at different times",
    ):
        GriddedField.from_files(str(tmp_path / "*.nc"), "wind")

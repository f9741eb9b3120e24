"""The thermodynamics' air and ocean from ERA5- and CMEMS-style files: units from the files,
accumulations over their hour, names found, and errors that name the file and place."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from floedem.errors import InputError
from floedem.forcing.atmosphere import atmosphere_from_files
from floedem.setup.projection import MapProjection

PROJECTION = MapProjection(lon_0=120.5, lat_0=39.5)
LON = np.arange(119.0, 122.01, 0.25)
LAT = np.arange(41.0, 37.99, -0.25)  # descending, as ERA5
TIMES = np.array("2026-01-01T00", dtype="datetime64[ns]") + np.arange(49) * np.timedelta64(1, "h")
HOURS = np.arange(49.0)


def sun(hours):
    """A shortwave flux (W/m^2) linear in time, so that an hour's mean is its mid value."""
    return 10.0 * hours


def era5(path):
    dims = ("valid_time", "latitude", "longitude")
    shape = (len(TIMES), len(LAT), len(LON))
    lon3 = LON[None, None, :] + 0 * HOURS[:, None, None]
    t_c = -10.0 + 0.5 * (lon3 - 120.0) - 0.1 * HOURS[:, None, None] + 0 * LAT[None, :, None]
    ssrd = 3600.0 * sun(HOURS - 0.5)[:, None, None] + np.zeros(shape)  # J m**-2 over the hour
    sf = np.full(shape, 3.6e-4)  # m of water equivalent per hour: 1e-4 kg m-2 s-1
    xr.Dataset(
        {
            "t2m": (dims, t_c + 273.15, {"units": "K"}),
            "d2m": (dims, t_c + 270.15, {"units": "K"}),
            "msl": (dims, np.full(shape, 1020.0), {"units": "hPa"}),
            "ssrd": (dims, ssrd, {"units": "J m**-2"}),
            "strd": (dims, np.full(shape, 3600.0 * 220.0), {"units": "J m**-2"}),
            "sf": (dims, sf, {"units": "m of water equivalent"}),
        },
        coords={"valid_time": TIMES, "latitude": LAT, "longitude": LON},
    ).to_netcdf(path)
    return path


def cmems(path, nan_east_of=None):
    lon, lat = np.arange(119.0, 122.01, 0.1), np.arange(38.0, 41.01, 0.1)
    times = TIMES[::24]
    theta = np.full((len(times), 1, len(lat), len(lon)), -1.5)
    if nan_east_of is not None:
        theta[..., lon > nan_east_of] = np.nan
    xr.Dataset(
        {
            "thetao": (("time", "depth", "latitude", "longitude"), theta, {"units": "degrees_C"}),
            "so": (("time", "depth", "latitude", "longitude"), 0 * theta + 30.0, {"units": "1e-3"}),
        },
        coords={"time": times, "depth": [0.494], "latitude": lat, "longitude": lon},
    ).to_netcdf(path)
    return path


def test_era5_and_cmems_quantities_in_si(tmp_path) -> None:
    air = atmosphere_from_files(
        era5(tmp_path / "era5.nc"), cmems(tmp_path / "cmems.nc"), projection=PROJECTION,
        origin="2026-01-01T00:00", land_fill=0,
    )  # fmt: skip
    lon, lat = np.array([120.0, 121.0]), np.array([39.5, 40.2])
    x, y = PROJECTION.to_plane(lon, lat)
    t = 10.25 * 3600.0
    s = air.sample(x, y, t)
    expected_t = 273.15 - 10.0 + 0.5 * (lon - 120.0) - 0.1 * 10.25
    np.testing.assert_allclose(s.air_temperature, expected_t, atol=2e-3)  # bilinear in lon/lat
    np.testing.assert_allclose(s.pressure, 102000.0)
    # ssrd: the record at hour k holds the mean over (k-1, k]: its value is taken at k - 0.5
    np.testing.assert_allclose(s.shortwave, sun(10.25), rtol=1e-9)
    np.testing.assert_allclose(s.longwave, 220.0, rtol=1e-12)
    np.testing.assert_allclose(s.snowfall, 1e-4, rtol=1e-9)
    np.testing.assert_allclose(s.water_temperature, 273.15 - 1.5, rtol=1e-12)
    np.testing.assert_allclose(s.salinity, 30.0)
    e = 611.2 * np.exp(17.62 * (expected_t - 3.0 - 273.15) / (243.12 + expected_t - 3.0 - 273.15))
    np.testing.assert_allclose(s.humidity, 0.622 * e / (102000.0 - 0.378 * e), rtol=2e-3)
    assert "t2m in" in air.describe()["air_temperature"]


def test_missing_quantities_come_from_the_defaults(tmp_path) -> None:
    path = tmp_path / "t2m.nc"
    xr.load_dataset(era5(tmp_path / "era5.nc"))[["t2m"]].to_netcdf(path)
    air = atmosphere_from_files(
        path, projection=PROJECTION, origin="2026-01-01T00:00",
        defaults={"shortwave": 0.0, "longwave": 210.0, "dew_point": 255.0},
    )  # fmt: skip
    s = air.sample(np.zeros(1), np.zeros(1), 3600.0)
    assert s.longwave[0] == 210.0 and np.isnan(s.water_temperature[0])
    with pytest.raises(InputError, match=r"dew_point.*or as specific_humidity"):
        atmosphere_from_files(path, projection=PROJECTION, origin="2026-01-01T00:00",
                              defaults={"shortwave": 0.0, "longwave": 210.0})  # fmt: skip


def test_nan_ocean_under_the_ice_names_the_file_and_place(tmp_path) -> None:
    air = atmosphere_from_files(
        era5(tmp_path / "era5.nc"), cmems(tmp_path / "cmems.nc", nan_east_of=120.6),
        projection=PROJECTION, origin="2026-01-01T00:00", land_fill=0,
    )  # fmt: skip
    x, y = PROJECTION.to_plane(np.array([120.0, 121.0]), np.array([39.5, 39.5]))
    with pytest.raises(InputError, match=r"NaN forcing under the ice at .*cmems\.nc"):
        air.sample(x, y, 3600.0)


def test_total_precipitation_falls_as_snow_below_freezing(tmp_path) -> None:
    ds = xr.load_dataset(era5(tmp_path / "era5.nc")).rename({"sf": "tp"})
    ds["t2m"] = ds.t2m + 10.0 * (ds.longitude - 120.0)  # warm in the east, cold in the west
    ds.to_netcdf(tmp_path / "tp.nc")
    air = atmosphere_from_files(tmp_path / "tp.nc", projection=PROJECTION,
                                origin="2026-01-01T00:00")  # fmt: skip
    x, y = PROJECTION.to_plane(np.array([119.5, 121.5]), np.array([39.5, 39.5]))
    s = air.sample(x, y, 3600.0)
    assert s.air_temperature[0] < 273.15 < s.air_temperature[1]
    np.testing.assert_allclose(s.snowfall, [1e-4, 0.0], rtol=1e-9)

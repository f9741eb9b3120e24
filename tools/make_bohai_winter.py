"""Write the input files of the ``bohai-winter`` scenario: a January in a Liaodong Bay-like sea.

    python tools/make_bohai_winter.py            # into src/floedem/scenarios/data/bohai_winter/

The files imitate what a user downloads from the Copernicus services, so that the scenario
exercises the same readers:

- ``era5_2026-01.nc``: ERA5-style hourly single levels on a 0.25 degree grid (latitude
  descending, time ``valid_time``): ``t2m``, ``d2m`` (K), ``msl`` (Pa), ``u10``/``v10``
  (m s**-1), and the accumulations over the hour ending at each time: ``ssrd``, ``strd``
  (J m**-2) and ``sf`` (m of water equivalent), as ERA5's hourly data are;
- ``cmems_sst_2026-01.nc``: CMEMS-style daily mixed-layer ``thetao`` (degrees_C) and ``so``
  (1e-3) at 0.494 m depth on a 1/10 degree grid, NaN over land;
- ``ice_2026-01-01.nc``: a thin first cover (``siconc``, ``sithick``) at the head of the bay.

The coastline is the bohai-example's. None of this is observed data. The climatology is typical
of the bay in January: mean 2 m air temperature about -9 C at the head of the bay and -3 C at
its mouth, with a diurnal cycle of 4 K; four cold-air outbreaks (days 5, 13, 21, 27) that cool
the air by 8 K for about two days under a northerly of 12 m/s, after snow (2 mm water equivalent
over 12 h); a north-westerly of 6 m/s between them; clear-sky sunshine at 40 N with 0.7
transmission and 0.8 of it reaching the surface on average; downward longwave from the air's
temperature with an emissivity of 0.72 (0.85 while it snows); a mixed layer at its freezing point
in the bay, warmer (1.5 C falling to 0.5 C) towards the open sea.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import shapely
import xarray as xr
from shapely.geometry import Polygon

HERE = Path(__file__).resolve().parents[1]
OUT = HERE / "src" / "floedem" / "scenarios" / "data" / "bohai_winter"
START = pd.Timestamp("2026-01-01T00:00")
DAYS = 30
SIGMA = 5.670374419e-8
SOLAR_CONSTANT = 1361.0
LAND = [  # the bohai-example's coast (lon, lat)
    (119.2, 39.35), (119.6, 39.85), (120.1, 40.05), (120.5, 40.35), (120.85, 40.65),
    (121.15, 40.85), (121.6, 40.95), (122.0, 40.85), (122.25, 40.65), (122.3, 40.45),
    (122.05, 40.2), (121.85, 40.0), (121.6, 39.75), (121.45, 39.55), (121.35, 39.3),
    (121.25, 39.0), (121.15, 38.75), (121.1, 38.6), (122.6, 38.6), (122.6, 41.1),
    (119.2, 41.1),
]  # fmt: skip
OUTBREAKS = (5.0, 13.0, 21.0, 27.0)  # day of the coldest air
SNOW_BEFORE = 1.0  # days between the snow and the coldest air
SNOW_WATER = 2.0e-3  # m of water equivalent per event
SNOW_HOURS = 12.0


def outbreak(days: np.ndarray) -> np.ndarray:
    """0-1: how strong the cold-air outbreaks are at these times (days)."""
    return sum(np.exp(-0.5 * ((days - d) / 0.8) ** 2) for d in OUTBREAKS)


def snowing(days: np.ndarray) -> np.ndarray:
    """True during the snow events."""
    out = np.zeros_like(days, dtype=bool)
    for d in OUTBREAKS:
        start = d - SNOW_BEFORE - 0.5 * SNOW_HOURS / 24.0
        out |= (days >= start) & (days < start + SNOW_HOURS / 24.0)
    return out


def cos_zenith(days: np.ndarray, lon: np.ndarray, lat: np.ndarray) -> np.ndarray:
    """Cosine of the solar zenith angle (0 at night) at UTC ``days`` after START."""
    day_of_year = 1.0 + days
    declination = -23.44 * np.cos(2 * math.pi * (day_of_year + 10) / 365.0)
    hour_angle = 2 * math.pi * ((days % 1.0) + lon / 360.0 - 0.5)
    lat_r, dec = np.radians(lat), np.radians(declination)
    c = np.sin(lat_r) * np.sin(dec) + np.cos(lat_r) * np.cos(dec) * np.cos(hour_angle)
    return np.maximum(c, 0.0)


def write_era5(times: pd.DatetimeIndex) -> None:
    lon = np.round(np.arange(119.0, 122.76, 0.25), 2)
    lat = np.round(np.arange(41.25, 38.49, -0.25), 2)  # descending, as ERA5
    days = ((times - START).total_seconds().to_numpy() / 86400.0)[:, None, None]
    mid = days - 0.5 / 24.0  # the middle of the hour each accumulation covers
    lon3, lat3 = lon[None, None, :], lat[None, :, None]
    cold = outbreak(days)
    mean = -9.0 + 6.0 * (41.0 - lat3) / 2.2  # C: -9 at the bay's head, -3 at its mouth
    diurnal = 2.0 * np.cos(2 * math.pi * ((days % 1.0) + lon3 / 360.0 - 15.0 / 24.0))
    t2m = 273.15 + mean + diurnal - 8.0 * cold
    d2m = t2m - 4.0 + 2.0 * snowing(days)
    msl = 103000.0 + 1000.0 * cold + 0.0 * lon3
    speed = 6.0 + 6.0 * cold
    direction = np.radians(315.0 + 45.0 * np.minimum(cold, 1.0))  # from the NW, then the N
    u10 = -speed * np.sin(direction) + 0.0 * lon3
    v10 = -speed * np.cos(direction) + 0.0 * lat3
    sun = SOLAR_CONSTANT * 0.7 * 0.8 * cos_zenith(mid, lon3, lat3)
    ssrd = 3600.0 * sun
    emissivity = np.where(snowing(mid), 0.85, 0.72)
    t_mid = 273.15 + mean - 8.0 * outbreak(mid)
    strd = 3600.0 * emissivity * SIGMA * t_mid**4
    sf = np.where(snowing(mid), SNOW_WATER / SNOW_HOURS, 0.0) + 0.0 * lon3
    dims = ("valid_time", "latitude", "longitude")
    shape = (len(times), len(lat), len(lon))
    variables = {
        "t2m": (t2m, "K", "2 metre temperature"),
        "d2m": (d2m, "K", "2 metre dewpoint temperature"),
        "msl": (msl, "Pa", "Mean sea level pressure"),
        "u10": (u10, "m s**-1", "10 metre U wind component"),
        "v10": (v10, "m s**-1", "10 metre V wind component"),
        "ssrd": (ssrd, "J m**-2", "Surface short-wave (solar) radiation downwards"),
        "strd": (strd, "J m**-2", "Surface thermal radiation downwards"),
        "sf": (sf, "m of water equivalent", "Snowfall"),
    }
    ds = xr.Dataset(
        {
            name: (dims, np.broadcast_to(values, shape).astype(np.float32),
                   {"units": units, "long_name": long_name})
            for name, (values, units, long_name) in variables.items()
        },  # fmt: skip
        coords={"valid_time": times, "latitude": lat, "longitude": lon},
    )
    for name in ("ssrd", "strd", "sf"):
        ds[name].attrs["GRIB_stepType"] = "accum"
        ds[name].attrs["comment"] = "accumulated over the hour ending at valid_time"
    ds.latitude.attrs = {"units": "degrees_north", "standard_name": "latitude"}
    ds.longitude.attrs = {"units": "degrees_east", "standard_name": "longitude"}
    ds.attrs = {"title": "ERA5-like hourly fields for the floedem bohai-winter (synthetic)"}
    encoding = {
        v: {"zlib": True, "complevel": 6, "least_significant_digit": 3 if v == "sf" else 1}
        for v in variables
    }
    encoding["sf"] = {"zlib": True, "complevel": 6}
    ds.to_netcdf(OUT / "era5_2026-01.nc", encoding=encoding)


def write_sst() -> None:
    lon = np.round(np.arange(119.1, 122.71, 0.1), 2)
    lat = np.round(np.arange(38.5, 41.21, 0.1), 2)
    times = pd.date_range(START, periods=DAYS + 1, freq="1D")  # daily, from the first hour
    lon2, lat2 = np.meshgrid(lon, lat)
    land = shapely.contains_xy(Polygon(LAND), lon2, lat2)
    salinity = 31.0
    s = salinity
    freezing = -0.0575 * s + 1.710523e-3 * s**1.5 - 2.154996e-4 * s**2
    days = (times - START).total_seconds().to_numpy() / 86400.0
    mouth = 1.5 - 1.0 * days / DAYS  # C, towards the open sea, falling over the month
    towards_sea = np.clip((39.6 - lat2) / 1.0, 0.0, 1.0)  # 0 in the bay, 1 at the mouth
    thetao = freezing + (mouth[:, None, None] - freezing) * towards_sea[None] ** 2
    thetao = np.where(land[None], np.nan, thetao)[:, None]
    so = np.where(land[None], np.nan, salinity + 0 * thetao[:, 0])[:, None]
    dims = ("time", "depth", "latitude", "longitude")
    ds = xr.Dataset(
        {
            "thetao": (dims, thetao.astype(np.float32),
                       {"units": "degrees_C", "standard_name": "sea_water_potential_temperature"}),
            "so": (dims, so.astype(np.float32),
                   {"units": "1e-3", "standard_name": "sea_water_salinity"}),
        },  # fmt: skip
        coords={
            "time": times,
            "depth": ("depth", [0.494], {"units": "m", "positive": "down"}),
            "latitude": ("latitude", lat, {"units": "degrees_north"}),
            "longitude": ("longitude", lon, {"units": "degrees_east"}),
        },
    )
    ds.attrs = {"title": "CMEMS-like daily mixed layer for the floedem bohai-winter (synthetic)"}
    encoding = {v: {"zlib": True, "complevel": 6} for v in ("thetao", "so")}
    ds.to_netcdf(OUT / "cmems_sst_2026-01.nc", encoding=encoding)


def write_ice() -> None:
    lon = np.round(np.arange(119.1, 122.71, 0.1), 2)
    lat = np.round(np.arange(38.5, 41.21, 0.1), 2)
    lon2, lat2 = np.meshgrid(lon, lat)
    head = np.clip((lat2 - 40.3) / 0.4, 0.0, 1.0)  # ice only at the head of the bay
    siconc = np.where(head > 0, 0.3 + 0.4 * head, 0.0)
    sithick = np.where(head > 0, 0.03 + 0.05 * head, 0.0)
    ds = xr.Dataset(
        {
            "siconc": (("latitude", "longitude"), siconc.astype(np.float32), {"units": "1"}),
            "sithick": (("latitude", "longitude"), sithick.astype(np.float32), {"units": "m"}),
        },
        coords={
            "latitude": ("latitude", lat, {"units": "degrees_north"}),
            "longitude": ("longitude", lon, {"units": "degrees_east"}),
        },
    )
    ds.attrs = {"title": "First thin ice for the floedem bohai-winter (synthetic)"}
    ds.to_netcdf(OUT / "ice_2026-01-01.nc")


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    times = pd.date_range(START, periods=DAYS * 24 + 1, freq="1h")
    write_era5(times)
    write_sst()
    write_ice()


if __name__ == "__main__":
    main()

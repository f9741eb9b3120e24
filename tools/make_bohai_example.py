"""Write the small input files of the ``bohai-example`` scenario (a Liaodong Bay-like sea).

    python tools/make_bohai_example.py            # into src/floedem/scenarios/data/bohai/

The files imitate what a user downloads, so that the example exercises the same readers:

- ``coast.geojson``: land around the bay (one polygon wrapping the west, north and east coasts,
  and an island), and the open sea to the south-west as a line with ``"boundary": "open"``;
- ``era5_wind.nc``: ERA5-style 10 m wind ``u10``/``v10`` on a 0.25 degree grid, latitude
  descending, time coordinate ``valid_time``, hourly: a winter northerly of 7-11 m/s that veers
  over three days;
- ``cmems_cur_YYYYMMDD.nc``: CMEMS-style surface current ``uo``/``vo`` and sea-surface height
  ``zos`` on a 1/10 degree grid with a ``depth`` axis, one file per day, hourly, NaN over land:
  an M2 tidal current along the bay's axis with the surface slope that drives it
  (d u / dt = -g d zos / ds, so zos = (U omega / g) s sin(omega t));
- ``ice.nc``: initial ice concentration ``siconc`` (0-1) and thickness ``sithick`` (m), ice in
  the northern half of the bay, thicker towards its head.

None of this is observed data: the shapes and magnitudes are typical of the bay in January.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import shapely
import xarray as xr
from shapely.geometry import Polygon, mapping

OUT = Path(__file__).resolve().parents[1] / "src" / "floedem" / "scenarios" / "data" / "bohai"

LON_MIN, LON_MAX = 119.2, 122.6
LAT_MIN, LAT_MAX = 38.6, 41.1
START = pd.Timestamp("2026-01-10T00:00")
DAYS = 4

LAND = [  # lon, lat: west coast north-east to the bay head, then the east coast south-west
    (119.2, 39.35), (119.6, 39.85), (120.1, 40.05), (120.5, 40.35), (120.85, 40.65),
    (121.15, 40.85), (121.6, 40.95), (122.0, 40.85), (122.25, 40.65), (122.3, 40.45),
    (122.05, 40.2), (121.85, 40.0), (121.6, 39.75), (121.45, 39.55), (121.35, 39.3),
    (121.25, 39.0), (121.15, 38.75), (121.1, 38.6), (LON_MAX, LAT_MIN), (LON_MAX, LAT_MAX),
    (LON_MIN, LAT_MAX),
]  # fmt: skip
ISLAND_CENTRE = (120.78, 40.30)
ISLAND_RADIUS = 0.05  # degrees of latitude
OPEN_SEA = [(LON_MIN, 39.35), (LON_MIN, LAT_MIN), (121.1, 38.6)]  # sea on the left

AXIS_DIRECTION = math.radians(45.0)  # the bay's axis points north-east
BAY_CENTRE = (120.7, 39.8)
M2_PERIOD = 12.42 * 3600.0
TIDAL_SPEED = 0.45  # m/s
GRAVITY = 9.81
METRES_PER_DEGREE = 111.2e3


def land_polygons() -> tuple[Polygon, Polygon]:
    """The land around the bay and the island (lon/lat)."""
    angles = np.linspace(0.0, 2.0 * math.pi, 13)[:-1]
    scale = 1.0 / math.cos(math.radians(ISLAND_CENTRE[1]))
    island = Polygon(
        [
            (
                ISLAND_CENTRE[0] + ISLAND_RADIUS * scale * math.cos(a),
                ISLAND_CENTRE[1] + ISLAND_RADIUS * math.sin(a),
            )
            for a in angles
        ]
    )
    return Polygon(LAND), island


def write_coast(land: Polygon, island: Polygon) -> None:
    features = [
        {"type": "Feature", "properties": {"name": "Liaodong coast"}, "geometry": mapping(land)},
        {"type": "Feature", "properties": {"name": "island"}, "geometry": mapping(island)},
        {
            "type": "Feature",
            "properties": {"name": "central Bohai", "boundary": "open"},
            "geometry": {"type": "LineString", "coordinates": OPEN_SEA},
        },
    ]
    text = json.dumps({"type": "FeatureCollection", "features": features}, indent=1)
    (OUT / "coast.geojson").write_text(text + "\n")


def land_mask(lon: np.ndarray, lat: np.ndarray, land: Polygon, island: Polygon) -> np.ndarray:
    """True at grid points on land."""
    lon2, lat2 = np.meshgrid(lon, lat)
    shape = shapely.union(land, island)
    return shapely.contains_xy(shape, lon2, lat2)


def write_wind(times: pd.DatetimeIndex) -> None:
    lon = np.round(np.arange(119.0, 122.76, 0.25), 2)
    lat = np.round(np.arange(41.25, 38.49, -0.25), 2)  # descending, as ERA5
    t = (times - START).total_seconds().to_numpy()[:, None, None]
    lon3 = lon[None, None, :]
    lat3 = lat[None, :, None]
    veer = 2.0 * math.pi * t / (3.0 * 86400.0)
    strength = 9.0 + 2.0 * np.sin(veer) + 0.5 * (lat3 - 39.8)  # stronger in the north
    u10 = -strength * (0.25 + 0.2 * np.cos(veer)) + 0.1 * (lon3 - 120.7)
    v10 = np.broadcast_to(-strength * np.sqrt(1.0 - (0.25 + 0.2 * np.cos(veer)) ** 2), u10.shape)
    ds = xr.Dataset(
        {
            "u10": (("valid_time", "latitude", "longitude"), u10.astype(np.float32)),
            "v10": (("valid_time", "latitude", "longitude"), v10.astype(np.float32)),
        },
        coords={"valid_time": times, "latitude": lat, "longitude": lon},
    )
    ds.u10.attrs = {"units": "m s**-1", "long_name": "10 metre U wind component"}
    ds.v10.attrs = {"units": "m s**-1", "long_name": "10 metre V wind component"}
    ds.latitude.attrs = {"units": "degrees_north", "standard_name": "latitude"}
    ds.longitude.attrs = {"units": "degrees_east", "standard_name": "longitude"}
    ds.attrs = {"title": "ERA5-like 10 m wind for the floedem bohai-example (synthetic)"}
    encoding = {v: {"zlib": True, "complevel": 5} for v in ("u10", "v10")}
    ds.to_netcdf(OUT / "era5_wind.nc", encoding=encoding)


def write_currents(times: pd.DatetimeIndex, land: Polygon, island: Polygon) -> None:
    lon = np.round(np.arange(119.1, 122.71, 0.1), 2)
    lat = np.round(np.arange(38.5, 41.21, 0.1), 2)
    mask = land_mask(lon, lat, land, island)
    lon2, lat2 = np.meshgrid(lon, lat)
    # along-axis distance s from the bay centre (m)
    east = (lon2 - BAY_CENTRE[0]) * METRES_PER_DEGREE * math.cos(math.radians(BAY_CENTRE[1]))
    north = (lat2 - BAY_CENTRE[1]) * METRES_PER_DEGREE
    s = east * math.cos(AXIS_DIRECTION) + north * math.sin(AXIS_DIRECTION)
    omega = 2.0 * math.pi / M2_PERIOD
    for day in range(DAYS):
        day_times = times[(times >= START + pd.Timedelta(days=day))]
        day_times = day_times[day_times < START + pd.Timedelta(days=day + 1)]
        t = (day_times - START).total_seconds().to_numpy()[:, None, None]
        speed = TIDAL_SPEED * np.cos(omega * t) * (1.0 - 0.3 * np.tanh(s / 150e3))
        uo = speed * math.cos(AXIS_DIRECTION)
        vo = speed * math.sin(AXIS_DIRECTION)
        zos = (TIDAL_SPEED * omega / GRAVITY) * s * np.sin(omega * t)
        fields = {}
        for name, value in (("uo", uo), ("vo", vo), ("zos", zos)):
            value = np.where(mask[None], np.nan, value).astype(np.float32)
            if name == "zos":
                fields[name] = (("time", "latitude", "longitude"), value)
            else:
                fields[name] = (("time", "depth", "latitude", "longitude"), value[:, None])
        ds = xr.Dataset(
            fields,
            coords={
                "time": day_times,
                "depth": ("depth", np.array([0.494], dtype=np.float32)),
                "latitude": lat,
                "longitude": lon,
            },
        )
        ds.uo.attrs = {"standard_name": "eastward_sea_water_velocity", "units": "m s-1"}
        ds.vo.attrs = {"standard_name": "northward_sea_water_velocity", "units": "m s-1"}
        ds.zos.attrs = {"standard_name": "sea_surface_height_above_geoid", "units": "m"}
        ds.depth.attrs = {"units": "m", "positive": "down", "standard_name": "depth"}
        ds.latitude.attrs = {"units": "degrees_north", "standard_name": "latitude"}
        ds.longitude.attrs = {"units": "degrees_east", "standard_name": "longitude"}
        ds.attrs = {"title": "CMEMS-like surface current and SSH for the bohai-example (synthetic)"}
        stamp = (START + pd.Timedelta(days=day)).strftime("%Y%m%d")
        encoding = {v: {"zlib": True, "complevel": 5} for v in ("uo", "vo", "zos")}
        ds.to_netcdf(OUT / f"cmems_cur_{stamp}.nc", encoding=encoding)


def write_ice(land: Polygon, island: Polygon) -> None:
    lon = np.round(np.arange(119.1, 122.71, 0.1), 2)
    lat = np.round(np.arange(38.5, 41.21, 0.1), 2)
    mask = land_mask(lon, lat, land, island)
    _, lat2 = np.meshgrid(lon, lat)
    cover = np.clip((lat2 - 39.9) / 0.5, 0.0, 1.0)
    siconc = np.where(mask, np.nan, 0.9 * cover)
    sithick = np.where(mask | (cover == 0), np.nan, 0.1 + 0.25 * cover)
    ds = xr.Dataset(
        {
            "siconc": (("latitude", "longitude"), siconc.astype(np.float32)),
            "sithick": (("latitude", "longitude"), sithick.astype(np.float32)),
        },
        coords={"latitude": lat, "longitude": lon},
    )
    ds.siconc.attrs = {"standard_name": "sea_ice_area_fraction", "units": "1"}
    ds.sithick.attrs = {"standard_name": "sea_ice_thickness", "units": "m"}
    ds.latitude.attrs = {"units": "degrees_north", "standard_name": "latitude"}
    ds.longitude.attrs = {"units": "degrees_east", "standard_name": "longitude"}
    ds.attrs = {"title": "Initial ice for the floedem bohai-example (synthetic)"}
    ds.to_netcdf(OUT / "ice.nc")


def main() -> None:
    OUT.mkdir(parents=True, exist_ok=True)
    land, island = land_polygons()
    write_coast(land, island)
    times = pd.date_range(START, periods=DAYS * 24, freq="h")
    write_wind(pd.date_range(START, periods=DAYS * 24 + 1, freq="h"))
    write_currents(times, land, island)
    write_ice(land, island)
    for path in sorted(OUT.iterdir()):
        print(f"{path.relative_to(OUT.parents[3])}: {path.stat().st_size / 1024:.0f} KiB")


if __name__ == "__main__":
    main()

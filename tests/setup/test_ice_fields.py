"""Ice fields as CICE, SIMIP and satellite charts write them: what a thickness variable holds,
concentration-only charts, the record nearest a time, and polar-stereographic grids."""

from __future__ import annotations

import numpy as np
import pyproj
import pytest
import xarray as xr
from shapely.geometry import Polygon

from floedem.errors import InputError
from floedem.setup.initial_ice import ThicknessSource, ice_from_field, read_ice_field
from floedem.setup.projection import MapProjection

D = 2000.0
RHO = 917.0
PROJECTION = MapProjection(lon_0=120.0, lat_0=39.0)
LON = np.linspace(119.5, 120.5, 11)
LAT = np.linspace(38.7, 39.3, 7)


def aice_of(lon, lat):
    return 0.3 + 0.5 * (lon - 119.5) + 0.3 * (lat - 38.7)


def hi_of(lon, lat):
    return 0.2 + 0.3 * (lon - 119.5) - 0.2 * (lat - 38.7)


def model_file(path, thickness_name="hi", thickness_attrs=None, conc_name="aice"):
    """A CICE-like history file: aice (fraction) and a volume per area, linear in lon/lat."""
    glon, glat = np.meshgrid(LON, LAT)
    attrs = {"units": "m"} if thickness_attrs is None else thickness_attrs
    xr.Dataset(
        {
            conc_name: (("lat", "lon"), aice_of(glon, glat), {"units": "1"}),
            thickness_name: (("lat", "lon"), hi_of(glon, glat), attrs),
        },
        coords={"lat": LAT, "lon": LON},
    ).to_netcdf(path)
    return path


def at_particles(state):
    lon, lat = PROJECTION.to_lonlat(*state.position.T)
    return aice_of(lon, lat), hi_of(lon, lat)


PHI = np.pi / 4  # the sea area a square lattice's disks cover


def per_area(state):
    """Ice volume per unit area of each particle's disk: m / (rho pi D^2 / 4)."""
    return state.mass / (RHO * np.pi / 4 * state.diameter**2)


def per_sea_area(state):
    """Ice volume per unit sea area on a square lattice of spacing D: m / (rho D^2)."""
    return state.mass / (RHO * state.diameter**2)


def test_cice_hi_is_read_as_volume_per_sea_area(tmp_path) -> None:
    """aice is a fraction of the sea: N = aice / (pi/4) up to 1, and the ice volume per sea area
    is hi everywhere, also where aice > pi/4 (N capped at 1, thicker floes)."""
    state = ice_from_field(model_file(tmp_path / "cice.nc"), D, projection=PROJECTION, threshold=0)
    aice, hi = at_particles(state)
    capped = aice > PHI
    assert state.size > 100 and 0 < capped.sum() < state.size
    np.testing.assert_allclose(per_sea_area(state), hi, rtol=1e-9)
    np.testing.assert_allclose(state.concentration, np.minimum(aice / PHI, 1.0), rtol=1e-9)
    np.testing.assert_allclose(state.thickness[~capped], (hi / aice)[~capped], rtol=1e-9)
    assert (state.thickness[capped] > (hi / aice)[capped]).all()


def test_cice_hi_read_per_disk(tmp_path) -> None:
    """concentration_of="disk": aice is each particle's N, and N h = hi per disk."""
    path = model_file(tmp_path / "cice.nc")
    state = ice_from_field(path, D, projection=PROJECTION, threshold=0, concentration_of="disk")
    aice, hi = at_particles(state)
    np.testing.assert_allclose(per_area(state), hi, rtol=1e-9)
    np.testing.assert_allclose(state.thickness, hi / aice, rtol=1e-9)
    np.testing.assert_allclose(state.concentration, aice, rtol=1e-9)


def test_half_ice_half_a_metre_of_hi_is_one_metre_floes(tmp_path) -> None:
    xr.Dataset(
        {
            "aice": (("lat", "lon"), np.full((7, 11), 0.5), {"units": "1"}),
            "hi": (("lat", "lon"), np.full((7, 11), 0.5), {"units": "m"}),
        },
        coords={"lat": LAT, "lon": LON},
    ).to_netcdf(tmp_path / "half.nc")
    state = ice_from_field(tmp_path / "half.nc", D, projection=PROJECTION)
    np.testing.assert_allclose(state.thickness, 1.0)
    np.testing.assert_allclose(per_sea_area(state), 0.5)
    np.testing.assert_allclose(state.concentration * PHI, 0.5)


def test_simip_sivol_is_volume_per_area_and_sithick_is_thickness(tmp_path) -> None:
    sivol = model_file(tmp_path / "sivol.nc", "sivol", conc_name="siconc")
    state = ice_from_field(sivol, D, projection=PROJECTION, threshold=0)
    np.testing.assert_allclose(per_sea_area(state), at_particles(state)[1], rtol=1e-9)
    sithick = model_file(tmp_path / "sithick.nc", "sithick", conc_name="siconc")
    state = ice_from_field(sithick, D, projection=PROJECTION, threshold=0)
    siconc, thick = at_particles(state)
    free = siconc <= PHI
    np.testing.assert_allclose(state.thickness[free], thick[free], rtol=1e-9)
    np.testing.assert_allclose(per_sea_area(state), siconc * thick, rtol=1e-9)


def test_a_ratio_hi_over_aice_is_a_thickness(tmp_path) -> None:
    path = model_file(tmp_path / "cice.nc")
    state = ice_from_field(path, D, projection=PROJECTION, threshold=0, thickness_name="hi/aice")
    aice, hi = at_particles(state)
    free = aice <= PHI
    np.testing.assert_allclose(state.thickness[free], (hi / aice)[free], rtol=1e-9)
    np.testing.assert_allclose(per_sea_area(state), hi, rtol=1e-9)


def test_an_ambiguous_name_needs_the_user_to_say(tmp_path) -> None:
    path = model_file(tmp_path / "amb.nc", "thickness")
    with pytest.raises(InputError, match=r"variable 'thickness'.*domain\.ice_thickness_kind"):
        ice_from_field(path, D, projection=PROJECTION)
    per_disk = {"threshold": 0, "concentration_of": "disk"}
    state = ice_from_field(path, D, projection=PROJECTION, thickness_kind="volume_per_area",
                           **per_disk)  # fmt: skip
    np.testing.assert_allclose(per_area(state), at_particles(state)[1], rtol=1e-9)
    state = ice_from_field(path, D, projection=PROJECTION, thickness_kind="thickness", **per_disk)
    np.testing.assert_allclose(state.thickness, at_particles(state)[1], rtol=1e-9)
    # CF cell_methods decide: "where sea_ice" is the floes' thickness
    attrs = {"units": "m", "cell_methods": "area: time: mean where sea_ice"}
    path = model_file(tmp_path / "cm.nc", "hice_mean", attrs)
    state = ice_from_field(path, D, projection=PROJECTION, thickness_name="hice_mean", **per_disk)
    np.testing.assert_allclose(state.thickness, at_particles(state)[1], rtol=1e-9)


# ------------------------------------------------------ an OSI-SAF-like polar stereographic chart
OSI_PROJ = "+proj=stere +a=6378273 +b=6356889.44891 +lat_0=90 +lat_ts=70 +lon_0=-45 +units=m"
GRID_MAPPING = {
    "grid_mapping_name": "polar_stereographic",
    "straight_vertical_longitude_from_pole": -45.0,
    "latitude_of_projection_origin": 90.0,
    "standard_parallel": 70.0,
    "false_easting": 0.0,
    "false_northing": 0.0,
    "semi_major_axis": 6378273.0,
    "semi_minor_axis": 6356889.44891,
}
XC = np.arange(-2000.0, -1499.0, 25.0)  # km
YC = np.arange(500.0, 1001.0, 25.0)[::-1]  # km, north first as OSI-SAF writes it
TIMES = np.array(["2021-01-14T12", "2021-01-15T12", "2021-01-16T12"], dtype="datetime64[ns]")


def conc_percent(x_m, y_m, k):
    """Concentration (%) of record k, linear in the grid's x, y (m)."""
    return 40.0 + 40.0 * (x_m + 2.0e6) / 5.0e5 + 10.0 * (y_m - 5.0e5) / 5.0e5 + 2.0 * k


def osisaf_file(path, xy_units="km"):
    X, Y = np.meshgrid(1e3 * XC, 1e3 * YC)
    lon, lat = pyproj.Transformer.from_crs(OSI_PROJ, "EPSG:4326", always_xy=True).transform(X, Y)
    conc = np.stack([conc_percent(X, Y, k) for k in range(len(TIMES))])
    ds = xr.Dataset(
        {
            "ice_conc": (("time", "yc", "xc"), conc, {
                "units": "%", "standard_name": "sea_ice_area_fraction",
                "grid_mapping": "Polar_Stereographic_Grid", "coordinates": "lat lon"}),
            "Polar_Stereographic_Grid": ((), 0, GRID_MAPPING),
        },
        coords={
            "time": ("time", TIMES),
            "xc": ("xc", XC, {"units": xy_units, "standard_name": "projection_x_coordinate"}),
            "yc": ("yc", YC, {"units": xy_units, "standard_name": "projection_y_coordinate"}),
            "lat": (("yc", "xc"), lat, {"units": "degrees_north", "standard_name": "latitude"}),
            "lon": (("yc", "xc"), lon, {"units": "degrees_east", "standard_name": "longitude"}),
        },
    )  # fmt: skip
    ds.to_netcdf(path)
    return path, lon, lat


def chart_projection(lon, lat) -> MapProjection:
    j, i = (s // 2 for s in lon.shape)
    return MapProjection(lon_0=float(lon[j, i]), lat_0=float(lat[j, i]))


def grid_xy(projection, state):
    """The particles' positions in the chart's own grid (m), by pyproj from the PROJ text."""
    lon, lat = projection.to_lonlat(*state.position.T)
    return pyproj.Transformer.from_crs("EPSG:4326", OSI_PROJ, always_xy=True).transform(lon, lat)


def square_area(projection, half: float) -> Polygon:
    return Polygon([(-half, -half), (half, -half), (half, half), (-half, half)])


def test_osisaf_chart_gives_the_concentration_at_the_particles(tmp_path) -> None:
    path, lon, lat = osisaf_file(tmp_path / "osisaf.nc")
    projection = chart_projection(lon, lat)
    area = square_area(projection, 150e3)
    reading = read_ice_field(
        path, 5000.0, area=area, projection=projection, threshold=0.0, thickness=0.4,
        time="2021-01-15T06:00", concentration_of="disk",
    )  # fmt: skip
    state = reading.state
    assert state.size == pytest.approx(area.area / 5000.0**2, rel=0.02)
    gx, gy = grid_xy(projection, state)
    np.testing.assert_allclose(state.concentration, conc_percent(gx, gy, 1) / 100.0, atol=1e-6)
    np.testing.assert_allclose(state.thickness, 0.4)
    assert reading.record.startswith("2021-01-15T12:00:00, record 2 of 3")
    assert "Polar_Stereographic_Grid (polar_stereographic)" in reading.grid


def test_the_record_nearest_the_start_and_the_concentration_law(tmp_path) -> None:
    path, lon, lat = osisaf_file(tmp_path / "osisaf.nc")
    projection = chart_projection(lon, lat)
    law = ThicknessSource(value=0.5, law="concentration")
    reading = read_ice_field(
        path, 5000.0, area=square_area(projection, 100e3), projection=projection,
        threshold=0.0, thickness=law, time="2021-01-17T00:00", concentration_of="disk",
    )  # fmt: skip
    gx, gy = grid_xy(projection, reading.state)
    expected = conc_percent(gx, gy, 2) / 100.0
    np.testing.assert_allclose(reading.state.concentration, expected, atol=1e-6)
    np.testing.assert_allclose(reading.state.thickness, 0.5 * expected, atol=1e-6)
    assert reading.metadata()["ice_record"].startswith("2021-01-16T12:00:00, record 3 of 3")


def test_coverage_of_a_stereographic_chart_is_judged_in_its_own_grid(tmp_path) -> None:
    path, lon, lat = osisaf_file(tmp_path / "osisaf.nc")
    projection = chart_projection(lon, lat)
    # the grid spans 500 km: a 300 km square in the middle is covered (in km, not metres) ...
    ice_from_field(path, 10e3, area=square_area(projection, 150e3), projection=projection,
                   thickness=0.3)  # fmt: skip
    # ... a 700 km one is not, and the message names the grid
    with pytest.raises(InputError, match=r"projected grid.*does not cover the whole ice area"):
        ice_from_field(path, 10e3, area=square_area(projection, 350e3), projection=projection,
                       thickness=0.3)  # fmt: skip


def test_axes_in_km_labelled_metres_are_caught_by_the_lat_lon(tmp_path) -> None:
    path, lon, lat = osisaf_file(tmp_path / "wrong.nc", xy_units="m")
    projection = chart_projection(lon, lat)
    with pytest.raises(InputError, match=r"grid mapping 'Polar_Stereographic_Grid'.*units of xc"):
        ice_from_field(path, 5000.0, projection=projection, thickness=0.3)


def test_concentration_only_chart_without_a_thickness_is_refused(tmp_path) -> None:
    path, lon, lat = osisaf_file(tmp_path / "osisaf.nc")
    with pytest.raises(InputError, match="no thickness variable"):
        ice_from_field(path, 5000.0, projection=chart_projection(lon, lat))


M = {"units": "m"}


def test_a_separate_thickness_file(tmp_path) -> None:
    path, lon, lat = osisaf_file(tmp_path / "osisaf.nc")
    projection = chart_projection(lon, lat)
    lon1 = np.linspace(lon.min() - 1, lon.max() + 1, 60)
    lat1 = np.linspace(lat.min() - 1, lat.max() + 1, 40)
    xr.Dataset(
        {"sithick": (("lat", "lon"), np.add.outer(0.01 * lat1, 0.002 * (lon1 + 180)), M)},
        coords={"lat": lat1, "lon": lon1},
    ).to_netcdf(tmp_path / "sit.nc")
    state = ice_from_field(
        path, 5000.0, area=square_area(projection, 100e3), projection=projection, threshold=0,
        thickness=ThicknessSource(file=tmp_path / "sit.nc"), concentration_of="disk",
    )  # fmt: skip
    plon, plat = projection.to_lonlat(*state.position.T)
    np.testing.assert_allclose(state.thickness, 0.01 * plat + 0.002 * (plon + 180), rtol=1e-9)


def test_a_curvilinear_grid_without_grid_mapping(tmp_path) -> None:
    """2-D lat/lon only (as a model's own grid): sampled on the triangulated points."""
    path, lon, lat = osisaf_file(tmp_path / "osisaf.nc")
    ds = xr.load_dataset(path).drop_vars(["Polar_Stereographic_Grid", "xc", "yc"])
    del ds["ice_conc"].attrs["grid_mapping"]
    ds.to_netcdf(tmp_path / "curv.nc")
    projection = chart_projection(lon, lat)
    state = ice_from_field(
        tmp_path / "curv.nc", 5000.0, area=square_area(projection, 100e3), projection=projection,
        threshold=0, thickness=0.3, time_index=0, concentration_of="disk",
    )  # fmt: skip
    gx, gy = grid_xy(projection, state)
    # linear in the stereographic plane, triangles in the model plane: close, not exact
    np.testing.assert_allclose(state.concentration, conc_percent(gx, gy, 0) / 100.0, atol=2e-3)


def test_a_cice_file_on_its_own_curvilinear_grid(tmp_path) -> None:
    """CICE history: aice and hi on (nj, ni) with 2-D TLON/TLAT (degrees_east/_north, no
    standard names), a grid rotated by 30 degrees to the plane; fields linear in the plane, so
    the triangulated sampling is exact and N h equals hi at every particle."""
    i, j = np.meshgrid(np.arange(25.0), np.arange(20.0))
    angle = np.radians(30.0)
    px = -60e3 + 5e3 * (i * np.cos(angle) - j * np.sin(angle))
    py = -40e3 + 5e3 * (i * np.sin(angle) + j * np.cos(angle))
    tlon, tlat = PROJECTION.to_lonlat(px, py)

    def aice(x, y):
        return 0.6 + 2e-6 * x + 1e-6 * y

    def hi(x, y):
        return 0.4 + 1e-6 * x - 2e-6 * y

    xr.Dataset(
        {
            "aice": (("nj", "ni"), aice(px, py), {"units": "1"}),
            "hi": (("nj", "ni"), hi(px, py), {"units": "m"}),
        },
        coords={
            "TLON": (("nj", "ni"), tlon, {"units": "degrees_east"}),
            "TLAT": (("nj", "ni"), tlat, {"units": "degrees_north"}),
        },
    ).to_netcdf(tmp_path / "iceh.nc")
    area = Polygon([(-52e3, 11e3), (-12e3, 11e3), (-12e3, 51e3), (-52e3, 51e3)])  # mid-grid
    reading = read_ice_field(
        tmp_path / "iceh.nc", D, area=area, projection=PROJECTION, concentration_of="disk"
    )
    state = reading.state
    x, y = state.position.T
    assert state.size > 300 and reading.grid.startswith("curvilinear grid (TLON, TLAT)")
    np.testing.assert_allclose(state.concentration, aice(x, y), rtol=1e-9)
    np.testing.assert_allclose(per_area(state), hi(x, y), rtol=1e-9)
    outside = Polygon([(-52e3, 11e3), (90e3, 11e3), (90e3, 51e3), (-52e3, 51e3)])
    with pytest.raises(InputError, match=r"curvilinear grid.*does not cover the whole ice area"):
        read_ice_field(tmp_path / "iceh.nc", D, area=outside, projection=PROJECTION)


# ------------------------------------------- a chart's ice comes back in the gridded output
def uniform_chart(path, aice: float, hi: float):
    shape = (len(LAT), len(LON))
    xr.Dataset(
        {
            "aice": (("lat", "lon"), np.full(shape, aice), {"units": "1"}),
            "hi": (("lat", "lon"), np.full(shape, hi), {"units": "m"}),
        },
        coords={"lat": LAT, "lon": LON},
    ).to_netcdf(path)
    return path


@pytest.mark.parametrize(
    ("aice", "hi", "lattice", "area_back", "volume_back"),
    [
        (0.5, 0.5, "square", 0.5, 0.5),  # below pi/4: area and volume both kept
        (0.5, 0.5, "hexagonal", 0.5, 0.5),
        (0.95, 1.14, "square", np.pi / 4, 1.14),  # above pi/4: area capped, volume kept
    ],
)
def test_a_chart_read_as_sea_fractions_grids_back_to_itself(
    tmp_path, aice, hi, lattice, area_back, volume_back
) -> None:
    """The gridded siconc and sivol of the particles (disk-cell overlaps, an independent
    computation) equal the chart's aice and hi in cells well inside the ice; per disk, the
    particles hold the packing fraction of both."""
    from floedem.analysis.gridding import RegularGrid, ice_area_fraction, ice_volume_per_area

    path = uniform_chart(tmp_path / "chart.nc", aice, hi)
    area = Polygon([(-30e3, -20e3), (30e3, -20e3), (30e3, 20e3), (-30e3, 20e3)])
    # well inside, each cell a whole number of lattice rows (10 km; 20 hexagonal rows)
    dy = 10e3 if lattice == "square" else 20 * 1000.0 * np.sqrt(3) / 2
    grid = RegularGrid(x0=-10e3, y0=-0.5 * dy, dx=10e3, dy=dy, nx=3, ny=2)
    for reading, scale in (("sea", 1.0), ("disk", np.pi / 4 if lattice == "square" else None)):
        state = ice_from_field(
            path, 1000.0, area=area, projection=PROJECTION, lattice=lattice,
            concentration_of=reading,
        )  # fmt: skip
        x, y = state.position.T
        a = ice_area_fraction(x, y, state.diameter, state.concentration, grid)
        v = ice_volume_per_area(x, y, state.diameter, state.concentration, state.thickness, grid)
        # per cell to the disk sampling of the gridding (cells cut disks), over all cells to 0.5%
        if reading == "sea":
            np.testing.assert_allclose(a, area_back, rtol=0.03)
            np.testing.assert_allclose(v, volume_back, rtol=0.03)
            np.testing.assert_allclose([a.mean(), v.mean()], [area_back, volume_back], rtol=5e-3)
        elif scale is not None and aice < np.pi / 4:
            np.testing.assert_allclose([a.mean(), v.mean()], [scale * aice, scale * hi], rtol=5e-3)

"""Initial ice from a polygon and from a concentration/thickness field."""

from __future__ import annotations

import numpy as np
import pytest
import shapely
import xarray as xr
from shapely.geometry import Point, Polygon, box

from floedem.errors import InputError
from floedem.neighbours import wall_features_by_direct_search
from floedem.setup.geography import Coastline
from floedem.setup.initial_ice import ice_from_field, ice_in_polygon
from floedem.setup.projection import MapProjection

D = 1000.0
RHO = 917.0
PROJECTION = MapProjection(lon_0=120.0, lat_0=39.0)


def min_wall_distance(position: np.ndarray, coast_walls) -> np.ndarray:
    lines = shapely.MultiLineString([[(r[0], r[1]), (r[2], r[3])] for r in coast_walls.segments])
    return shapely.distance(shapely.points(position), lines)


def test_polygon_ice_is_inside_at_sea_and_fills_the_area() -> None:
    """A 40 x 30 km ice area, a round island (r = 5 km) in it, a coast cutting its east side."""
    land = shapely.union(Point(20e3, 15e3).buffer(5e3), box(35e3, -10e3, 60e3, 50e3))
    coast = Coastline(land)
    walls = coast.walls()
    area = box(0.0, 0.0, 40e3, 30e3)
    state = ice_in_polygon(area, D, 0.8, 0.3, coastline=coast, walls=walls)
    x, y = state.position.T
    assert shapely.contains_xy(area, x, y).all()
    assert not coast.on_land(x, y).any()
    assert (min_wall_distance(state.position, walls) >= 0.5 * D).all()
    # count ~ sea area / D^2 (square lattice), give or take one particle per D of shore
    sea = area.difference(land)
    expected = sea.area / D**2
    boundary_cells = sea.boundary.length / D
    assert abs(state.size - expected) < boundary_cells
    np.testing.assert_allclose(state.mass, RHO * 0.3 * 0.8 * np.pi / 4 * D**2)


def linear_field(lon: np.ndarray, lat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Concentration (percent, 30-98) and thickness (m), both linear in lon and lat."""
    conc = 30.0 + 50.0 * (lon - 119.5) + 30.0 * (lat - 38.7)
    thick = 0.1 + 0.2 * (lon - 119.5) - 0.1 * (lat - 38.7)
    return conc, thick


def field_file(tmp_path, descending_lat: bool = True):
    lon = np.linspace(119.5, 120.5, 11)
    lat = np.linspace(38.7, 39.3, 7)[:: -1 if descending_lat else 1]
    glon, glat = np.meshgrid(lon, lat)
    conc, thick = linear_field(glon, glat)
    ds = xr.Dataset(
        {
            "ice_fraction_odd_name": (("time", "latitude", "longitude"), conc[None], {
                "standard_name": "sea_ice_area_fraction", "units": "%"}),
            "sithick": (("time", "latitude", "longitude"), thick[None], {"units": "m"}),
        },
        coords={"time": [0.0], "latitude": lat, "longitude": lon},
    )  # fmt: skip
    path = tmp_path / "ice.nc"
    ds.to_netcdf(path)
    return path


def test_field_ice_samples_the_linear_field_at_the_particles(tmp_path) -> None:
    path = field_file(tmp_path)
    x, y = PROJECTION.to_plane(
        np.array([119.7, 120.3, 120.3, 119.7]), np.array([38.8, 38.8, 39.2, 39.2])
    )
    area = Polygon(np.column_stack([x, y]))
    state = ice_from_field(
        path, 2000.0, area=area, projection=PROJECTION, threshold=0.0, concentration_of="disk"
    )
    lon, lat = PROJECTION.to_lonlat(*state.position.T)
    conc, thick = linear_field(lon, lat)
    assert state.size > 100
    np.testing.assert_allclose(state.concentration, conc / 100.0, atol=1e-9)
    np.testing.assert_allclose(state.thickness, thick, atol=1e-9)
    assert shapely.contains_xy(area, *state.position.T).all()
    np.testing.assert_allclose(
        state.mass, RHO * state.thickness * state.concentration * np.pi / 4 * 2000.0**2
    )


def test_threshold_leaves_low_concentration_cells_empty(tmp_path) -> None:
    path = field_file(tmp_path, descending_lat=False)
    state = ice_from_field(path, 2000.0, projection=PROJECTION, threshold=0.6)
    lon, lat = PROJECTION.to_lonlat(*state.position.T)
    conc, _ = linear_field(lon, lat)
    assert (conc >= 60.0 - 1e-9).all()
    everything = ice_from_field(path, 2000.0, projection=PROJECTION, threshold=0.0)
    lon, lat = PROJECTION.to_lonlat(*everything.position.T)
    assert (linear_field(lon, lat)[0] < 60.0).sum() == everything.size - state.size > 0


def test_field_errors(tmp_path) -> None:
    with pytest.raises(InputError, match="does not exist"):
        ice_from_field(tmp_path / "none.nc", D, projection=PROJECTION)
    (tmp_path / "junk.nc").write_text("not netcdf")
    with pytest.raises(InputError, match="not readable"):
        ice_from_field(tmp_path / "junk.nc", D, projection=PROJECTION)
    xr.Dataset(
        {"sst": (("lat", "lon"), np.zeros((2, 2)))}, coords={"lat": [0, 1], "lon": [0, 1]}
    ).to_netcdf(tmp_path / "sst.nc")
    with pytest.raises(InputError, match=r"no concentration variable.*variables are: sst"):
        ice_from_field(tmp_path / "sst.nc", D, projection=PROJECTION)
    path = field_file(tmp_path)
    far = box(1e6, 1e6, 1.1e6, 1.1e6)
    with pytest.raises(InputError, match="does not cover"):
        ice_from_field(path, D, area=far, projection=PROJECTION)
    with pytest.raises(InputError, match="give a projection"):
        ice_from_field(path, D)
    land = Coastline(box(-1e6, -1e6, 1e6, 1e6))
    with pytest.raises(InputError, match="no particle fits"):
        ice_in_polygon(box(0, 0, 10e3, 10e3), D, 0.8, 0.2, coastline=land)
    with pytest.raises(InputError, match="empty"):
        ice_in_polygon(Polygon(), D, 0.8, 0.2)


def test_no_wall_within_half_a_diameter_matches_exact_distance(rng) -> None:
    """The wall filter (the model's own wall search) against shapely's distances."""
    theta = np.linspace(0, 2 * np.pi, 300, endpoint=False)
    r = 15e3 + rng.uniform(-800.0, 800.0, theta.size)
    coast = Coastline(
        box(-30e3, -30e3, 30e3, 30e3).difference(
            Polygon(np.column_stack([r * np.cos(theta), r * np.sin(theta)]))
        )
    )
    walls = coast.walls()
    state = ice_in_polygon(box(-20e3, -20e3, 20e3, 20e3), D, 1.0, 0.2, coastline=coast, walls=walls)
    assert (min_wall_distance(state.position, walls) >= 0.5 * D).all()
    features = np.full((state.size, 4), -1)
    counts = np.zeros(state.size, dtype=np.int64)
    wall_features_by_direct_search(
        state.position,
        state.diameter,
        state.active,
        1e-9,
        walls.segments,
        walls.vertices(),
        features,
        counts,
    )
    assert counts.sum() == 0
    assert state.size > 0.8 * np.pi * (15e3 - 1.3e3) ** 2 / D**2


# ------------------------------------------------------------------- units of the ice file --
LON = np.linspace(119.5, 120.5, 11)
LAT = np.linspace(38.7, 39.3, 7)


def write_ice(path, conc, thick, conc_units="%", thick_units="m"):
    """An ice file on (LAT, LON); units None: no units attribute."""
    ds = xr.Dataset(
        {
            "siconc": (("latitude", "longitude"), conc, {} if conc_units is None else {
                "units": conc_units}),
            "sithick": (("latitude", "longitude"), thick, {} if thick_units is None else {
                "units": thick_units}),
        },
        coords={"latitude": LAT, "longitude": LON},
    )  # fmt: skip
    ds.to_netcdf(path)
    return path


def linear_ice():
    return linear_field(*np.meshgrid(LON, LAT))


def sampled(path, **kwargs):
    """The ice of a file (no threshold) and the linear field's values at its particles."""
    state = ice_from_field(
        path, 2000.0, projection=PROJECTION, threshold=0.0, **kwargs, concentration_of="disk"
    )
    lon, lat = PROJECTION.to_lonlat(*state.position.T)
    conc, thick = linear_field(lon, lat)
    return state, conc / 100.0, thick


def test_thickness_in_cm_is_read_in_metres(tmp_path) -> None:
    conc, thick = linear_ice()
    state, _, expected = sampled(write_ice(tmp_path / "cm.nc", conc, 100.0 * thick, "%", "cm"))
    assert state.size > 50
    np.testing.assert_allclose(state.thickness, expected, atol=1e-9)


def test_thickness_without_units_is_refused_until_declared(tmp_path) -> None:
    conc, thick = linear_ice()
    path = write_ice(tmp_path / "bare.nc", conc, 100.0 * thick, "%", None)
    with pytest.raises(
        InputError,
        match=r"ice field '.*bare\.nc', variable 'sithick': no 'units' attribute.*"
        r"units=\{'thickness': 'm'\}.*domain\.ice_units",
    ):
        ice_from_field(path, 2000.0, projection=PROJECTION)
    state, _, expected = sampled(path, units={"thickness": "cm"})
    np.testing.assert_allclose(state.thickness, expected, atol=1e-9)
    with pytest.raises(InputError, match="unknown units key"):
        ice_from_field(path, 2000.0, projection=PROJECTION, units={"depth": "m"})


def test_units_that_are_not_what_the_variable_is_are_refused(tmp_path) -> None:
    conc, thick = linear_ice()
    with pytest.raises(InputError, match=r"variable 'siconc': units 'm' are not a fraction"):
        ice_from_field(write_ice(tmp_path / "a.nc", conc, thick, "m"), D, projection=PROJECTION)
    with pytest.raises(InputError, match=r"variable 'sithick': units 'm s-1' are not a length"):
        ice_from_field(
            write_ice(tmp_path / "b.nc", conc, thick, "%", "m s-1"), D, projection=PROJECTION
        )


def test_concentration_without_units_is_percent_only_if_its_values_say_so(tmp_path) -> None:
    conc, thick = linear_ice()  # 30-98 (%)
    state, expected, _ = sampled(write_ice(tmp_path / "p.nc", conc, thick, None))
    np.testing.assert_allclose(state.concentration, expected, atol=1e-9)
    state, expected, _ = sampled(write_ice(tmp_path / "f.nc", conc / 100.0, thick, None))
    np.testing.assert_allclose(state.concentration, expected, atol=1e-9)
    state, expected, _ = sampled(write_ice(tmp_path / "pc.nc", conc, thick, "percent"))
    np.testing.assert_allclose(state.concentration, expected, atol=1e-9)


def test_one_value_of_1_05_in_a_fraction_field_is_refused(tmp_path) -> None:
    """Not the whole field divided by 100 (today's reading), and not capped either."""
    conc, thick = linear_ice()
    fraction = conc / 100.0
    fraction[2, 4] = 1.05
    for units in (None, "1"):
        path = write_ice(tmp_path / f"f{units}.nc", fraction, thick, units)
        with pytest.raises(
            InputError,
            match=r"variable 'siconc' \(.*\): 1 value\(s\) above 100% .*first at latitude index "
            r"2, longitude index 4 \(latitude = 38\.9, longitude = 119\.9\)",
        ):
            ice_from_field(
                path, 2000.0, projection=PROJECTION, threshold=0.0, concentration_of="disk"
            )


def test_one_value_above_1_5_does_not_decide_percent(tmp_path) -> None:
    conc, thick = linear_ice()
    fraction = conc / 100.0
    fraction[5, 1] = 2.0
    path = write_ice(tmp_path / "one.nc", fraction, thick, None)
    with pytest.raises(InputError, match=r"one value alone \(2\).*units=\{'concentration': '%'\}"):
        ice_from_field(path, 2000.0, projection=PROJECTION, threshold=0.0, concentration_of="disk")


def test_concentration_above_100_percent_is_refused_with_count_and_place(tmp_path) -> None:
    conc, thick = linear_ice()
    high = 1.38 * conc  # 41-135 %
    assert high.max() > 130.0
    # in percent by its units: the values above 100; without units (values past 100 are no
    # percentage) a fraction: every value above 1
    for units, limit in (("%", 100.0), (None, 1.0)):
        above = high > limit
        j, i = np.argwhere(above)[0]
        path = write_ice(tmp_path / f"high{units}.nc", high, thick, units)
        with pytest.raises(
            InputError,
            match=rf"{above.sum()} value\(s\) above 100% \(above 1 as a fraction\), first at "
            rf"latitude index {j}, longitude index {i} \(latitude = {LAT[j]:.6g}, "
            rf"longitude = {LON[i]:.6g}\)",
        ):
            ice_from_field(path, 2000.0, projection=PROJECTION)


def test_negative_concentration_is_refused(tmp_path) -> None:
    conc, thick = linear_ice()
    conc[6, 10] = -5.0
    path = write_ice(tmp_path / "neg.nc", conc, thick, "%")
    with pytest.raises(InputError, match=r"1 value\(s\) below 0, first at latitude index 6"):
        ice_from_field(path, 2000.0, projection=PROJECTION)


def test_projected_ice_axes_in_km(tmp_path) -> None:
    x_km = np.linspace(-30.0, 30.0, 13)
    y_km = np.linspace(-20.0, 20.0, 9)
    X, Y = np.meshgrid(x_km, y_km)

    def conc(x_m, y_m):
        return 0.6 + 4e-6 * x_m - 3e-6 * y_m

    x_attrs = {"units": "km", "standard_name": "projection_x_coordinate"}
    y_attrs = {"units": "km", "standard_name": "projection_y_coordinate"}
    ds = xr.Dataset(
        {
            "siconc": (("y", "x"), conc(1e3 * X, 1e3 * Y), {"units": "1"}),
            "sithick": (("y", "x"), np.full(X.shape, 0.3), {"units": "m"}),
        },
        coords={"x": ("x", x_km, x_attrs), "y": ("y", y_km, y_attrs)},
    )
    ds.to_netcdf(tmp_path / "km.nc")
    state = ice_from_field(tmp_path / "km.nc", 2000.0, threshold=0.0, concentration_of="disk")
    assert np.ptp(state.position[:, 0]) > 50e3  # in metres, over the 60 km of the grid
    np.testing.assert_allclose(state.concentration, conc(*state.position.T), atol=1e-9)
    ds["x"].attrs = {}
    ds.to_netcdf(tmp_path / "bare.nc")
    with pytest.raises(InputError, match=r"projected coordinate 'x': no 'units'.*'x': 'm'"):
        ice_from_field(tmp_path / "bare.nc", 2000.0)

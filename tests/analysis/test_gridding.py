"""Particles to a regular grid: conservation, lattice values, kernel means, validation."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
import xarray as xr

from floedem import InputError, ParticleState
from floedem.analysis.gridding import (
    SAMPLE_POINTS,
    RegularGrid,
    concentration_and_thickness,
    disk_pattern,
    grid_snapshot,
    ice_area_fraction,
    ice_volume_per_area,
    velocity_field,
)
from floedem.setup.initial_ice import lattice_positions

D = 1000.0


def random_particles(rng: np.random.Generator, n: int, box: tuple[float, float, float, float]):
    x0, x1, y0, y1 = box
    return {
        "x": rng.uniform(x0, x1, n),
        "y": rng.uniform(y0, y1, n),
        "diameter": rng.uniform(100.0, 3000.0, n),
        "concentration": rng.uniform(0.3, 1.0, n),
        "thickness": rng.uniform(0.05, 3.0, n),
    }


def volume(p: dict[str, np.ndarray]) -> np.ndarray:
    return p["thickness"] * p["concentration"] * math.pi / 4.0 * p["diameter"] ** 2


def lattice(n_side: int = 60, spacing: float = D) -> np.ndarray:
    return lattice_positions(0.0, n_side * spacing, 0.0, n_side * spacing, spacing)


# --- RegularGrid -------------------------------------------------------------------------------


def test_grid_coordinates_and_area() -> None:
    g = RegularGrid(x0=500.0, y0=-250.0, dx=1000.0, dy=500.0, nx=4, ny=3)
    np.testing.assert_allclose(g.x, [500.0, 1500.0, 2500.0, 3500.0])
    np.testing.assert_allclose(g.y, [-250.0, 250.0, 750.0])
    assert g.cell_area == 5e5
    assert g.shape == (3, 4)
    assert g.extent == (0.0, 4000.0, -500.0, 1000.0)
    np.testing.assert_allclose(g.x_edges, [0.0, 1000.0, 2000.0, 3000.0, 4000.0])


def test_covering_grid_covers_the_box() -> None:
    g = RegularGrid.covering(-1e3, 10.5e3, 2e3, 4e3, 1000.0)
    x_lo, x_hi, y_lo, y_hi = g.extent
    assert (g.nx, g.ny) == (12, 2)
    assert x_lo <= -1e3 and x_hi >= 10.5e3 and y_lo <= 2e3 and y_hi >= 4e3
    assert (x_lo + x_hi) / 2 == pytest.approx(4.75e3) and g.dx == g.dy == 1000.0
    one = RegularGrid.covering(0.0, 0.0, 0.0, 0.0, 10.0)
    assert (one.nx, one.ny) == (1, 1)


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"dx": 0.0}, "dx"),
        ({"dy": -1.0}, "dy"),
        ({"dx": math.inf}, "dx"),
        ({"nx": 0}, "nx"),
        ({"ny": 2.5}, "ny"),
        ({"nx": True}, "nx"),
        ({"x0": math.nan}, "x0"),
        ({"y0": "a"}, "y0"),
        ({"nx": 20_000, "ny": 20_000}, "nx \\* ny"),
    ],
)
def test_bad_grid_raises_input_error_naming_the_field(kwargs, field) -> None:
    args = {"x0": 0.0, "y0": 0.0, "dx": 1.0, "dy": 1.0, "nx": 2, "ny": 2, **kwargs}
    with pytest.raises(InputError, match=f"^{field}:"):
        RegularGrid(**args)


def test_bad_covering_and_inputs_raise_input_error() -> None:
    with pytest.raises(InputError, match=r"^spacing:.*> 0"):
        RegularGrid.covering(0, 1, 0, 1, -5.0)
    with pytest.raises(InputError, match=r"^x_max:"):
        RegularGrid.covering(1, 0, 0, 1, 1.0)
    with pytest.raises(InputError, match=r"^y_max:"):
        RegularGrid.covering(0, 1, 1, 0, 1.0)
    g = RegularGrid(0.0, 0.0, 1.0, 1.0, 2, 2)
    with pytest.raises(InputError, match=r"^diameter:"):
        ice_volume_per_area([0.0, 1.0], [0.0, 1.0], [1.0, 1.0, 1.0], 0.8, 0.2, g)
    with pytest.raises(InputError, match=r"^kernel_radius:"):
        concentration_and_thickness([0.0], [0.0], 1.0, 0.8, 0.2, g, kernel_radius=0.0)
    with pytest.raises(InputError, match=r"^grid:"):
        ice_area_fraction([0.0], [0.0], 1.0, 0.8, grid=(0, 0, 1, 1, 2, 2))


def test_grid_is_frozen() -> None:
    g = RegularGrid(0.0, 0.0, 1.0, 1.0, 2, 2)
    with pytest.raises(AttributeError):
        g.dx = 2.0


# --- conservative fields -----------------------------------------------------------------------


def test_disk_pattern_is_equal_area_and_centred() -> None:
    px, py = disk_pattern()
    assert px.size == SAMPLE_POINTS and (px[0], py[0]) == (0.0, 0.0)
    r2 = px**2 + py**2
    assert r2.max() < 1.0
    # equal-area rings: the mean of r^2 over the disk is 1/2
    assert r2.mean() == pytest.approx(0.5, abs=0.01)


def test_volume_conserved_for_random_polydisperse_particles(rng) -> None:
    p = random_particles(rng, 3000, (0.0, 40e3, 0.0, 25e3))
    # cells smaller than the largest particles, so particles spread over many cells
    g = RegularGrid.covering(0.0, 40e3, 0.0, 25e3, 700.0)
    field = ice_volume_per_area(**p, grid=g)
    assert field.shape == g.shape and (field >= 0).all()
    total = (field * g.cell_area).sum()
    assert total == pytest.approx(volume(p).sum(), rel=1e-9)
    # ... and the ice area likewise
    area = ice_area_fraction(p["x"], p["y"], p["diameter"], p["concentration"], g)
    expected = (p["concentration"] * math.pi / 4 * p["diameter"] ** 2).sum()
    assert (area * g.cell_area).sum() == pytest.approx(expected, rel=1e-9)


def test_volume_conserved_for_particles_straddling_the_grid_edge(rng) -> None:
    g = RegularGrid(x0=250.0, y0=250.0, dx=500.0, dy=500.0, nx=20, ny=10)  # [0,10k] x [0,5k]
    n = 400
    side = rng.integers(0, 4, n)
    along = rng.uniform(0.0, 1.0, n)
    inset = rng.uniform(0.0, 400.0, n)  # centres just inside, disks (D up to 3 km) sticking out
    x = np.select([side == 0, side == 1], [inset, 10e3 - inset], along * 10e3)
    y = np.select([side == 2, side == 3], [inset, 5e3 - inset], along * 5e3)
    p = random_particles(rng, n, (0, 1, 0, 1)) | {"x": x, "y": y}
    field = ice_volume_per_area(**p, grid=g)
    assert (field * g.cell_area).sum() == pytest.approx(volume(p).sum(), rel=1e-9)
    # the part outside went to the edge cells: they hold more than the interior on average
    edge = np.ones(g.shape, bool)
    edge[1:-1, 1:-1] = False
    assert field[edge].sum() > 0.5 * field.sum()


def test_particle_with_centre_outside_the_grid_is_left_out() -> None:
    g = RegularGrid(x0=500.0, y0=500.0, dx=1000.0, dy=1000.0, nx=3, ny=3)
    inside = ice_volume_per_area([1500.0], [1500.0], [800.0], [1.0], [1.0], g)
    both = ice_volume_per_area([1500.0, 3100.0], [1500.0, 1500.0], 800.0, 1.0, 1.0, g)
    np.testing.assert_array_equal(inside, both)


def test_particle_in_one_cell_fills_only_that_cell() -> None:
    g = RegularGrid(x0=500.0, y0=500.0, dx=1000.0, dy=1000.0, nx=3, ny=3)
    field = ice_volume_per_area([1400.0], [1600.0], [600.0], [0.8], [0.5], g)
    expected = np.zeros(g.shape)
    expected[1, 1] = 0.5 * 0.8 * math.pi / 4 * 600.0**2 / 1e6
    np.testing.assert_allclose(field, expected, rtol=1e-12, atol=0)


@pytest.mark.parametrize("offset", [-0.9, -0.5, -0.2, 0.0, 0.3, 0.6, 0.85])
@pytest.mark.parametrize("axis", [0, 1])
def test_overlap_with_a_cell_edge_matches_the_circular_segment(offset, axis) -> None:
    """A disk cut by a cell edge at distance offset * R from its centre.

    Tolerance 0.05 of the disk's area: each of the 65 sample points carries 1/65 = 0.015 of
    it, and a straight cut misplaces at most about three of them.
    """
    g = RegularGrid(x0=500.0, y0=500.0, dx=1000.0, dy=1000.0, nx=2, ny=2)
    r = 300.0
    centre = [1000.0 - offset * r, 500.0]
    if axis:
        centre.reverse()
    field = ice_volume_per_area([centre[0]], [centre[1]], [2 * r], [1.0], [1.0], g)
    share = field * g.cell_area / (math.pi * r * r)
    beyond = share[:, 1].sum() if axis == 0 else share[1, :].sum()
    exact = (math.acos(offset) - offset * math.sqrt(1 - offset**2)) / math.pi
    assert beyond == pytest.approx(exact, abs=0.05)


def test_lattice_area_fraction_on_commensurate_cells() -> None:
    """Cells 5 D wide whose edges cut through the particles: each cell holds one whole period
    of the lattice, so the sampled overlaps add up to exactly N pi / 4 (to round-off)."""
    p = lattice()
    g = RegularGrid(x0=2800.0, y0=2800.0, dx=5 * D, dy=5 * D, nx=11, ny=11)
    area = ice_area_fraction(p[:, 0], p[:, 1], D, 0.8, g)
    np.testing.assert_allclose(area[1:-1, 1:-1], 0.8 * math.pi / 4, rtol=1e-9)
    vol = ice_volume_per_area(p[:, 0], p[:, 1], D, 0.8, 0.25, g)
    np.testing.assert_allclose(vol[1:-1, 1:-1], 0.25 * 0.8 * math.pi / 4, rtol=1e-9)


def test_lattice_area_fraction_on_incommensurate_cells() -> None:
    """Cells 10.4 D wide: a cell holds 10 columns and a part of the 11th, whose ice depends on
    where the edge cuts it, so even exact overlaps scatter by about +-2.5% from N pi / 4 (one
    partial row and column out of about ten); the disk sampling adds up to 0.5%. Tolerance 5%
    per cell; over the interior cells the mean is within 0.5%."""
    p = lattice(120)
    g = RegularGrid.covering(0.0, 120 * D, 0.0, 120 * D, 10.4 * D)
    area = ice_area_fraction(p[:, 0], p[:, 1], D, 0.8, g)[1:-1, 1:-1]
    target = 0.8 * math.pi / 4
    np.testing.assert_allclose(area, target, rtol=0.05)
    assert area.mean() == pytest.approx(target, rel=0.005)


# --- kernel fields -----------------------------------------------------------------------------


def test_lattice_kernel_concentration_is_the_particle_concentration() -> None:
    p = lattice()
    g = RegularGrid.covering(-5 * D, 65 * D, -5 * D, 65 * D, 2.5 * D)
    conc, thick = concentration_and_thickness(p[:, 0], p[:, 1], D, 0.8, 0.2, g)
    gx, gy = np.meshgrid(g.x, g.y)
    inside = (gx > 0) & (gx < 60 * D) & (gy > 0) & (gy < 60 * D)
    np.testing.assert_allclose(conc[inside], 0.8, rtol=1e-12)
    np.testing.assert_allclose(thick[inside], 0.2, rtol=1e-12)
    # cells beyond the kernel's reach (one diameter from the outermost centres) are open water
    far = (gx < -0.5 * D - D) | (gx > 60 * D + 0.5 * D) | (gy < -1.5 * D) | (gy > 61.5 * D)
    assert far.any()
    assert (conc[far] == 0).all() and np.isnan(thick[far]).all()


def test_thickness_of_uniform_particles_is_their_thickness(rng) -> None:
    p = random_particles(rng, 2000, (0.0, 30e3, 0.0, 30e3))
    g = RegularGrid.covering(0.0, 30e3, 0.0, 30e3, 1000.0)
    conc, thick = concentration_and_thickness(
        p["x"], p["y"], p["diameter"], p["concentration"], 0.7, g
    )
    covered = np.isfinite(thick)
    assert covered.mean() > 0.9
    np.testing.assert_allclose(thick[covered], 0.7, rtol=1e-12)
    # concentration is a weighted mean of the particles' values, so stays in their range
    lo, hi = p["concentration"].min(), p["concentration"].max()
    assert conc[covered].min() >= lo - 1e-12 and conc[covered].max() <= hi + 1e-12
    # mixed thicknesses: a weighted mean stays within their range too
    _, mixed = concentration_and_thickness(**p, grid=g)
    assert np.nanmin(mixed) >= p["thickness"].min() - 1e-12
    assert np.nanmax(mixed) <= p["thickness"].max() + 1e-12


def test_kernel_concentration_weights_particles_by_disk_area() -> None:
    # two particles at the same place: a big one with N = 0.5, a small one with N = 1
    g = RegularGrid(0.0, 0.0, 100.0, 100.0, 1, 1)
    conc, _ = concentration_and_thickness(
        [0.0, 0.0], [0.0, 0.0], [2000.0, 1000.0], [0.5, 1.0], [0.2, 0.2], g
    )
    assert conc[0, 0] == pytest.approx((0.5 * 4 + 1.0 * 1) / 5, rel=1e-12)


def test_velocity_of_a_uniform_flow_is_that_flow(rng) -> None:
    p = random_particles(rng, 1500, (0.0, 20e3, 0.0, 20e3))
    g = RegularGrid.covering(-5e3, 25e3, -5e3, 25e3, 800.0)
    mass = 917.0 * volume(p)
    n = p["x"].size
    u, v = velocity_field(
        p["x"], p["y"], np.full(n, 0.31), np.full(n, -0.12), mass, g, kernel_radius=3000.0
    )
    covered = np.isfinite(u)
    assert covered.any() and (~covered).any()
    np.testing.assert_allclose(u[covered], 0.31, rtol=1e-12)
    np.testing.assert_allclose(v[covered], -0.12, rtol=1e-12)
    assert np.array_equal(np.isnan(v), ~covered)


def test_velocity_is_mass_weighted() -> None:
    g = RegularGrid(0.0, 0.0, 100.0, 100.0, 1, 1)
    u, v = velocity_field([0.0, 0.0], [0.0, 0.0], [1.0, 0.0], [0.0, 2.0], [3.0, 1.0], g, 500.0)
    assert (u[0, 0], v[0, 0]) == pytest.approx((0.75, 0.5))


def test_nan_particles_are_ignored(rng) -> None:
    p = random_particles(rng, 500, (0.0, 10e3, 0.0, 10e3))
    g = RegularGrid.covering(0.0, 10e3, 0.0, 10e3, 700.0)
    q = {k: np.concatenate([v, np.full(50, np.nan)]) for k, v in p.items()}
    # NaN particles interleaved with the real ones
    where = rng.integers(0, 500, 50)
    mixed = {k: np.insert(v, where, np.nan) for k, v in p.items()}
    for variant in (q, mixed):
        np.testing.assert_array_equal(
            ice_volume_per_area(**variant, grid=g), ice_volume_per_area(**p, grid=g)
        )
        for a, b in zip(
            concentration_and_thickness(**variant, grid=g, kernel_radius=1500.0),
            concentration_and_thickness(**p, grid=g, kernel_radius=1500.0),
            strict=True,
        ):
            np.testing.assert_array_equal(a, b)
    only_nan = {k: np.full(5, np.nan) for k in p}
    assert (ice_volume_per_area(**only_nan, grid=g) == 0).all()
    conc, thick = concentration_and_thickness(**only_nan, grid=g)
    assert (conc == 0).all() and np.isnan(thick).all()


def test_many_particles() -> None:
    # 320k particles on a 1 km grid: compiled loops, a result well within a second or so
    rng = np.random.default_rng(7)
    p = random_particles(rng, 320_000, (0.0, 500e3, 0.0, 200e3))
    g = RegularGrid.covering(0.0, 500e3, 0.0, 200e3, 1000.0)
    vol = ice_volume_per_area(**p, grid=g)
    assert (vol * g.cell_area).sum() == pytest.approx(volume(p).sum(), rel=1e-9)
    conc, _ = concentration_and_thickness(**p, grid=g)
    assert conc.shape == g.shape and np.isfinite(conc).all()


# --- datasets ----------------------------------------------------------------------------------


def output_dataset(times: int = 3) -> xr.Dataset:
    """A dataset shaped like floedem's NetCDF output: a drifting lattice, one particle leaves."""
    p = lattice(10)
    n = len(p)
    t = 600.0 * np.arange(times)
    x = p[:, 0][None, :] + 0.3 * t[:, None]
    y = np.broadcast_to(p[:, 1], (times, n)).copy()
    full = np.ones((times, n))
    data = {
        "x": x,
        "y": y,
        "u": 0.3 * full,
        "v": 0.0 * full,
        "diameter": D * full,
        "concentration": 0.8 * full,
        "thickness": 0.2 * full,
        "mass": 917.0 * 0.2 * 0.8 * math.pi / 4 * D**2 * full,
    }
    for values in data.values():
        values[-1, 0] = np.nan  # particle 0 has left at the last time
    ds = xr.Dataset(
        {k: (("time", "particle"), v, {"units": "m"}) for k, v in data.items()},
        coords={"time": ("time", t, {"units": "s"}), "particle": np.arange(n)},
    )
    ds.attrs["parameters"] = json.dumps({"ice": {"ice_density": 917.0}})
    return ds


def test_grid_snapshot_of_a_time_series() -> None:
    ds = output_dataset()
    g = RegularGrid.covering(-2e3, 14e3, -2e3, 12e3, 1000.0)
    out = grid_snapshot(ds, g)
    names = ("concentration", "siconc", "thickness", "sithick", "sivol", "u", "v", "sidivvel")
    for name in (*names, "sishevel"):
        assert out[name].dims == ("time", "y", "x"), name
        assert out[name].shape == (3, g.ny, g.nx)
        assert "units" in out[name].attrs and "long_name" in out[name].attrs
    np.testing.assert_array_equal(out.x.values, g.x)
    assert out.x.attrs["units"] == "m" and out.y.attrs["units"] == "m"
    np.testing.assert_array_equal(out.time.values, ds.time.values)
    assert out.siconc.attrs["standard_name"] == "sea_ice_area_fraction"
    assert out.sithick.attrs["standard_name"] == "sea_ice_thickness"
    assert out.sithick.attrs["cell_methods"] == "area: mean where sea_ice"
    assert "standard_name" not in out.concentration.attrs  # a floe coverage, not an area fraction
    assert "siu" not in out  # no projection, no east/north
    assert out.u.attrs["standard_name"] == "sea_ice_x_velocity"
    assert out.v.attrs["standard_name"] == "sea_ice_y_velocity"
    assert out.sivol.attrs["units"] == "m"
    assert out.sivol.attrs["cell_methods"] == "area: mean"
    assert out.attrs["kernel_radius"] == D
    # the volume on the grid is the volume of the particles still in the model
    vol = (out.sivol * g.cell_area).sum(("y", "x")).values
    per_particle = 0.2 * 0.8 * math.pi / 4 * D**2
    np.testing.assert_allclose(vol, per_particle * np.array([100, 100, 99]), rtol=1e-12)
    covered = np.isfinite(out.u.values)
    np.testing.assert_allclose(out.u.values[covered], 0.3, rtol=1e-12)
    # one time selected from the dataset: dims (y, x), time kept as a scalar coordinate
    one = grid_snapshot(ds.isel(time=1), g)
    assert one.thickness.dims == ("y", "x") and float(one.time) == 600.0
    np.testing.assert_array_equal(one.concentration.values, out.concentration.values[1])


def test_grid_snapshot_round_trips_to_netcdf(tmp_path) -> None:
    g = RegularGrid.covering(-2e3, 14e3, -2e3, 12e3, 1000.0)
    out = grid_snapshot(output_dataset(), g)
    out.to_netcdf(tmp_path / "grid.nc")
    with xr.open_dataset(tmp_path / "grid.nc") as back:
        xr.testing.assert_allclose(back.thickness, out.thickness)


def test_grid_snapshot_of_a_particle_state_and_a_mapping() -> None:
    p = lattice(5)
    state = ParticleState.from_floes(p, D, 0.8, 0.2, velocity=np.tile([0.1, 0.2], (len(p), 1)))
    state.active[3] = False
    g = RegularGrid.covering(0.0, 5e3, 0.0, 5e3, 1000.0)
    out = grid_snapshot(state, g)
    per_particle = 0.2 * 0.8 * math.pi / 4 * D**2
    total = float((out.sivol * g.cell_area).sum())
    ice = out.siconc.values > 0  # sithick is the volume over the ice area: h = 0.2 everywhere
    np.testing.assert_allclose(out.sithick.values[ice], 0.2, rtol=1e-12)
    assert np.isnan(out.sithick.values[~ice]).all()
    assert total == pytest.approx(24 * per_particle, rel=1e-12)
    # the cell centred on the missing particle has its neighbours exactly one kernel radius
    # away, where the kernel is zero: no ice in reach, no velocity
    assert np.isnan(out.v.values).sum() == 1 and np.isnan(out.v.values[0, 3])
    np.testing.assert_allclose(out.v.values[np.isfinite(out.v.values)], 0.2, rtol=1e-12)
    mapping = {"x": p[:, 0], "y": p[:, 1], "diameter": D, "concentration": 0.8, "thickness": 0.2}
    mapped = grid_snapshot({k: np.broadcast_to(v, (len(p),)) for k, v in mapping.items()}, g)
    assert "u" not in mapped and mapped.thickness.dims == ("y", "x")
    with pytest.raises(InputError, match="lacks thickness"):
        grid_snapshot({k: v for k, v in mapping.items() if k != "thickness"}, g)
    with pytest.raises(InputError, match="grid_snapshot"):
        grid_snapshot([1, 2, 3], g)

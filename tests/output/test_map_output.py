"""lon/lat in the particle and gridded output of a model with a map projection; map plots."""

from __future__ import annotations

from pathlib import Path

import click
import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from floedem import Model, ParticleState, UniformField, Walls
from floedem.cli.figures import plot
from floedem.output.gridded import GriddedWriter
from floedem.output.netcdf import NetCDFWriter
from floedem.plotting import map_projection_of, snapshot_figure
from floedem.setup.initial_ice import lattice_positions
from floedem.setup.projection import MapProjection
from floedem.simulation import Simulation, TimeInterval

PROJECTION = MapProjection(lon_0=121.0, lat_0=39.5)


def run(tmp_path: Path, projection: MapProjection | None) -> tuple[Path, Path]:
    pos = lattice_positions(0, 8e3, 0, 4e3, 1000.0)
    model = Model(
        ParticleState.from_floes(pos, 1000.0, 0.8, 0.2),
        walls=Walls.box(-1e3, -1e3, 12e3, 6e3),
        wind=UniformField(10.0, 4.0),
        projection=projection,
    )
    particles, gridded = tmp_path / "run.nc", tmp_path / "grid.nc"
    sim = Simulation(model, stop_time=1200.0)
    sim.add_writer(NetCDFWriter(particles), TimeInterval(600.0))
    sim.add_writer(GriddedWriter(gridded, 1000.0), TimeInterval(600.0))
    sim.run()
    return particles, gridded


@pytest.fixture(scope="module")
def map_run(tmp_path_factory) -> tuple[Path, Path]:
    return run(tmp_path_factory.mktemp("map"), PROJECTION)


def test_particle_lonlat_is_the_projection_of_x_y(map_run) -> None:
    with xr.open_dataset(map_run[0]) as ds:
        assert ds.sizes["time"] == 3
        x, y = ds["x"].values, ds["y"].values
        lon, lat = PROJECTION.to_lonlat(x, y)
        assert np.ptp(x[-1]) > 0 and not np.array_equal(x[0], x[-1])  # the ice moved
        np.testing.assert_allclose(ds["lon"].values, lon, rtol=0, atol=1e-12)
        np.testing.assert_allclose(ds["lat"].values, lat, rtol=0, atol=1e-12)
        assert ds["lon"].attrs["standard_name"] == "longitude"
        assert ds["lat"].attrs["units"] == "degrees_north"
        assert ds["x"].attrs["grid_mapping"] == "crs"
        assert ds["crs"].attrs["grid_mapping_name"] == "transverse_mercator"
        assert ds["crs"].attrs["longitude_of_central_meridian"] == pytest.approx(121.0)
        # near the plane's origin the map is the projection centre
        assert abs(lon.min() - 121.0) < 0.2 and abs(lat.min() - 39.5) < 0.1
        assert map_projection_of(ds) is not None


def test_gridded_lonlat_is_the_projection_of_the_cell_centres(map_run) -> None:
    with xr.open_dataset(map_run[1]) as ds:
        gx, gy = np.meshgrid(ds["x"].values, ds["y"].values)
        lon, lat = PROJECTION.to_lonlat(gx, gy)
        assert ds["lon"].dims == ("y", "x")
        np.testing.assert_allclose(ds["lon"].values, lon, atol=1e-12)
        np.testing.assert_allclose(ds["lat"].values, lat, atol=1e-12)
        assert ds["concentration"].attrs["grid_mapping"] == "crs"
        assert "crs_wkt" in ds["crs"].attrs


def test_output_without_projection_has_no_map_variables(tmp_path) -> None:
    particles, gridded = run(tmp_path, None)
    for path in (particles, gridded):
        with xr.open_dataset(path) as ds:
            assert not {"lon", "lat", "crs"} & set(ds.variables)
            assert "grid_mapping" not in ds["x"].attrs


def test_map_plot_has_degree_axes_and_plot_command_writes_png(map_run, tmp_path) -> None:
    fig = snapshot_figure(map_run[0], "20min")
    ax = fig.axes[0]
    assert ax.get_xlabel() == "longitude" and ax.get_ylabel() == "latitude"
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert labels and all(label.endswith("°E") for label in labels)
    # a tick at lon L sits where the bottom edge has longitude L
    bottom = ax.get_ylim()[0] * 1e3
    for tick, label in zip(ax.get_xticks(), labels, strict=True):
        lon, _ = PROJECTION.to_lonlat(tick * 1e3, bottom)
        assert float(lon) == pytest.approx(float(label[:-2]), abs=1e-3)
    group = click.Group("floedem")
    group.add_command(plot)
    out = tmp_path / "map.png"
    r = CliRunner().invoke(group, ["plot", str(map_run[0]), "--out", str(out), "--dpi", "40"])
    assert r.exit_code == 0, r.output
    assert out.read_bytes().startswith(b"\x89PNG")

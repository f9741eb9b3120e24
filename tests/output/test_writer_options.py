"""Writers take a variable list and a precision."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from floedem import Model, ParticleState, UniformField, Walls
from floedem.output.gridded import GriddedWriter
from floedem.output.netcdf import NetCDFWriter
from floedem.setup.initial_ice import lattice_positions
from floedem.simulation import Simulation, TimeInterval


def run(tmp_path, **options) -> tuple:
    model = Model(
        ParticleState.from_floes(lattice_positions(0, 4e3, 0, 2e3, 1000.0), 1000.0, 0.8, 0.2),
        walls=Walls.box(-1e3, -1e3, 6e3, 4e3),
        wind=UniformField(10.0, 4.0),
    )
    sim = Simulation(model, stop_time=600.0)
    particles, grid = tmp_path / "p.nc", tmp_path / "g.nc"
    sim.add_writer(NetCDFWriter(particles, **options.get("particles", {})), TimeInterval(300.0))
    sim.add_writer(GriddedWriter(grid, 1000.0, **options.get("grid", {})), TimeInterval(300.0))
    sim.run()
    return particles, grid


def test_variable_subset_and_float32(tmp_path) -> None:
    full = run(tmp_path / "a")
    small = run(
        tmp_path / "b",
        particles={"variables": ["x", "y", "thickness"], "dtype": "float32"},
        grid={"variables": ["siconc", "sidivvel"], "dtype": "float32"},
    )
    with xr.open_dataset(full[0]) as a, xr.open_dataset(small[0]) as b:
        assert {"x", "y", "thickness"} <= set(b.variables)
        assert "u" not in b and "mass" not in b and "kinetic_energy" in b
        assert b.x.dtype == np.float32 and a.x.dtype == np.float64
        np.testing.assert_array_equal(b.x.values, a.x.values.astype(np.float32))
        np.testing.assert_array_equal(b.time.values, a.time.values)
    with xr.open_dataset(full[1]) as a, xr.open_dataset(small[1]) as b:
        assert set(b.data_vars) == {"siconc", "sidivvel"}
        assert {"sithick", "sistressave", "sistressmax"} <= set(a.data_vars)
        assert b.siconc.dtype == np.float32
        np.testing.assert_array_equal(b.siconc.values, a.siconc.values.astype(np.float32))


def test_unknown_variables_and_dtypes_are_refused(tmp_path) -> None:
    with pytest.raises(ValueError, match="'speed' unknown"):
        NetCDFWriter(tmp_path / "p.nc", variables=["x", "speed"])
    with pytest.raises(ValueError, match="'area_fraction' unknown"):
        GriddedWriter(tmp_path / "g.nc", 1000.0, variables=["area_fraction"])
    with pytest.raises(ValueError, match="dtype: 'float16'"):
        NetCDFWriter(tmp_path / "p.nc", dtype="float16")

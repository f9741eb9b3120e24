"""Simulation clock, schedules, stop conditions, output and open boundaries."""

from __future__ import annotations

import json

import netCDF4
import numpy as np
import pytest
import xarray as xr

import floedem
from floedem import (
    Model,
    OpenBoundary,
    ParticleState,
    SimulationError,
    UniformField,
    Walls,
)
from floedem.output.netcdf import NetCDFWriter
from floedem.setup.initial_ice import lattice_positions
from floedem.simulation import IterationInterval, Simulation, TimeInterval
from floedem.timeaxis import elapsed_seconds


def drifting_model(**kwargs) -> Model:
    pos = lattice_positions(0, 10e3, 0, 5e3, 1000.0)
    state = ParticleState.from_floes(pos, 1000.0, 0.8, 0.2)
    return Model(state, wind=UniformField(10.0, 0.0), **kwargs)


def test_output_lands_on_scheduled_times(tmp_path) -> None:
    model = drifting_model()
    sim = Simulation(model, stop_time=1000.0)
    sim.add_writer(NetCDFWriter(tmp_path / "out.nc"), TimeInterval(300.0))
    calls = []
    sim.add_callback(lambda s: calls.append(s.clock.iteration), IterationInterval(50))
    stats = sim.run()
    assert sim.clock.time == 1000.0
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        # 0, 300, 600, 900 on schedule, plus the final state at 1000
        assert list(elapsed_seconds(ds)) == [0.0, 300.0, 600.0, 900.0, 1000.0]
        assert ds.attrs["number_of_steps"] == stats.steps == sim.clock.iteration
        assert int(ds.step[-1]) == stats.steps
    assert calls[0] == 0 and all(c % 50 == 0 for c in calls)
    assert len(calls) == stats.steps // 50 + 1
    assert stats.dt_max <= model.time_step_limits().automatic * (1 + 1e-12)


def test_netcdf_contents_and_attributes(tmp_path) -> None:
    model = drifting_model()
    sim = Simulation(model, stop_time=600.0)
    sim.add_writer(NetCDFWriter(tmp_path / "out.nc", {"scenario": "test"}), TimeInterval(200.0))
    sim.run()
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        for name in ("x", "y", "u", "v", "diameter", "concentration", "thickness", "mass"):
            assert ds[name].dims == ("time", "particle")
            assert "units" in ds[name].attrs
        assert "standard_name" not in ds.concentration.attrs  # floe coverage, not area fraction
        assert ds.thickness.attrs["standard_name"] == "sea_ice_thickness"
        assert ds.attrs["floedem_version"] == floedem.__version__
        assert ds.attrs["scenario"] == "test"
        params = json.loads(ds.attrs["parameters"])
        assert params["contact"]["elastic_modulus"] == 1.0e7
        assert ds.attrs["time_step"] > 0
        np.testing.assert_array_equal(ds.x.values[-1], model.state.position[:, 0])
        np.testing.assert_array_equal(ds.mass.values[0], model.state.mass)


def test_nan_stops_run_and_keeps_finished_snapshots(tmp_path) -> None:
    model = drifting_model()
    sim = Simulation(model, stop_time=2000.0)
    sim.add_writer(NetCDFWriter(tmp_path / "out.nc"), TimeInterval(100.0))

    def poison(s: Simulation) -> None:
        if s.clock.time >= 500.0:
            s.model.state.velocity[3, 0] = np.nan

    sim.add_callback(poison, TimeInterval(100.0))
    with pytest.raises(SimulationError, match="NaN"):
        sim.run()
    with netCDF4.Dataset(tmp_path / "out.nc") as ds:
        times = ds["time"][:]
        assert list(times[:6]) == [0.0, 100.0, 200.0, 300.0, 400.0, 500.0]


def test_open_boundary_counts_mass_that_left(tmp_path) -> None:
    walls = Walls().add_polyline([(-1e5, -10.0), (20e3, -10.0)])
    walls.add_polyline([(-1e5, 5010.0), (20e3, 5010.0)])
    exit_ = OpenBoundary(start=(12e3, -10.0), end=(12e3, 5010.0), outward=(1.0, 0.0))
    model = drifting_model(walls=walls, open_boundaries=[exit_])
    total = model.total_mass()
    sim = Simulation(model, stop_time=4 * 3600.0)
    sim.add_writer(NetCDFWriter(tmp_path / "out.nc"), TimeInterval(3600.0))
    sim.run()
    left = model.mass_left()
    assert 0 < left < total
    assert model.total_mass() + left == pytest.approx(total, rel=1e-15)
    assert np.all(model.state.position[model.state.active, 0] <= 12e3)
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        assert float(ds.mass_left[-1]) == pytest.approx(left, rel=1e-15)
        gone = ~model.state.active
        assert np.isnan(ds.x.values[-1][gone]).all()
        mass_in = np.nansum(ds.mass.values, axis=1) + ds.mass_left.values
        assert np.allclose(mass_in, total, rtol=1e-14)


def test_box_walls_confine_particles() -> None:
    pos = lattice_positions(0, 10e3, 0, 10e3, 1000.0)
    state = ParticleState.from_floes(pos, 1000.0, 0.8, 0.2)
    model = Model(state, walls=Walls.box(0, 0, 10e3, 10e3), wind=UniformField(15.0, 5.0))
    mass = model.total_mass()
    Simulation(model, stop_time=3 * 3600.0).run()
    a = model.state.active
    p = model.state.position[a]
    r = 0.5 * model.state.diameter[a]
    assert np.all(p - r[:, None] >= -1.0) and np.all(p + r[:, None] <= 10e3 + 1.0)
    # nothing leaves a closed box: a particle that is no longer active was crushed into another
    assert np.all(model.state.mass[~a] == 0.0)
    assert model.total_mass() == pytest.approx(mass, rel=1e-12)


def test_run_needs_a_stop_condition() -> None:
    with pytest.raises(floedem.InputError, match="stop_time"):
        Simulation(drifting_model()).run()


def test_file_records_why_a_run_stopped(tmp_path) -> None:
    model = drifting_model()
    sim = Simulation(model, stop_time=1000.0)
    sim.add_writer(NetCDFWriter(tmp_path / "a.nc"), TimeInterval(100.0))

    def fail(s: Simulation) -> None:
        if s.clock.time >= 300.0:
            raise RuntimeError("disk on fire")

    sim.add_callback(fail, TimeInterval(100.0))
    with pytest.raises(RuntimeError):
        sim.run()
    with xr.open_dataset(tmp_path / "a.nc") as ds:
        assert ds.attrs["run_status"] == "stopped early: RuntimeError: disk on fire"
        assert float(elapsed_seconds(ds)[-1]) == 300.0
    ok = Simulation(drifting_model(), stop_time=200.0)
    ok.add_writer(NetCDFWriter(tmp_path / "b.nc"), TimeInterval(100.0))
    ok.run()
    with xr.open_dataset(tmp_path / "b.nc") as ds:
        assert ds.attrs["run_status"] == "finished"


def test_a_writer_that_fails_to_close_does_not_keep_the_others_open(tmp_path) -> None:
    """A full disk makes a file's close fail too: every other writer is still closed (its
    file complete, its locks released) and the first failure is what the run raises."""
    import errno

    from floedem.output.files import RunFiles, lock_file
    from floedem.simulation import Never

    class FullDisk:
        def open(self, sim: Simulation) -> None:
            pass

        def write(self, sim: Simulation) -> None:
            if sim.clock.time >= 300.0:
                raise OSError(errno.ENOSPC, "No space left on device")

        def close(self, sim: Simulation) -> None:
            raise OSError(errno.ENOSPC, "No space left on device")

    files = RunFiles({"output": tmp_path / "a.nc"})
    files.acquire()
    sim = Simulation(drifting_model(), stop_time=1000.0)
    sim.add_writer(FullDisk(), TimeInterval(100.0))
    sim.add_writer(NetCDFWriter(tmp_path / "a.nc"), TimeInterval(100.0))
    sim.add_writer(files, Never())
    with pytest.raises(OSError, match="No space left"):
        sim.run()
    with xr.open_dataset(tmp_path / "a.nc") as ds:
        assert float(elapsed_seconds(ds)[-1]) == 300.0
        assert ds.attrs["run_status"].startswith("stopped early")
    assert not lock_file(tmp_path / "a.nc").exists()


def test_wall_time_limit_stops_cleanly_with_a_checkpoint(tmp_path) -> None:
    """The wall-time limit ends the run at the end of a batch, without an exception: the
    state says so, the output file is complete and readable, and the checkpoint holds the last
    step, so the run can be resumed."""
    from floedem.output.checkpoint import CheckpointWriter, read_checkpoint
    from floedem.simulation import RunState

    model = drifting_model()
    sim = Simulation(model, stop_time=1e9, batch_steps=5, wall_time_limit=1e-9)
    sim.add_writer(NetCDFWriter(tmp_path / "out.nc"), TimeInterval(1e8))
    sim.add_writer(CheckpointWriter(tmp_path / "ck.npz"), TimeInterval(1e8))
    sim.run()
    assert sim.state is RunState.WALL_TIME
    assert 0 < sim.clock.iteration <= 5  # one batch
    assert sim.clock.time < 1e9
    data = read_checkpoint(tmp_path / "ck.npz")
    assert int(data["clock_iteration"]) == sim.clock.iteration
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        assert ds.attrs["run_status"].startswith("stopped at the wall-time limit")
        assert float(elapsed_seconds(ds)[-1]) == pytest.approx(sim.clock.time)


def test_a_stop_condition_of_ones_own() -> None:
    """add_stop: a condition on the state ends the run after the batch where it holds."""
    from floedem.simulation import RunState

    class PastX:
        state = RunState.FINISHED

        def reached(self, simulation) -> bool:
            return simulation.model.state.position[:, 0].min() > 600.0

        def next_time(self, time: float) -> float:
            return float("inf")

        def next_iteration(self, iteration: int) -> int | None:
            return None

    model = drifting_model()
    sim = Simulation(model, stop_time=1e7, batch_steps=10)
    sim.add_stop(PastX())
    sim.run()
    assert sim.state is RunState.FINISHED
    assert model.state.position[:, 0].min() > 600.0
    assert sim.clock.time < 1e7

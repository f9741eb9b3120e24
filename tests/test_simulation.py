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


# ------------------------------------------------------------- schedules and the time step --
def test_a_schedule_shorter_than_the_time_step_is_refused_before_anything_is_written(
    tmp_path,
) -> None:
    """Every scheduled time ends a step there, so an interval below dt would cut every step to
    it (the issue's 1e-9 h checkpoint interval: 3.6e-6 s steps, days of running). A fresh run
    refuses it, naming the schedule, before a step or a file."""
    model = drifting_model()
    sim = Simulation(model, stop_time=1000.0)
    dt = sim.current_time_step()
    sim.add_writer(NetCDFWriter(tmp_path / "out.nc"), TimeInterval(300.0))
    sim.add_writer(
        NetCDFWriter(tmp_path / "often.nc"),
        TimeInterval(dt / 10, name="output.checkpoint_interval_hours"),
    )
    with pytest.raises(floedem.InputError) as refused:
        sim.run()
    text = str(refused.value)
    assert "output.checkpoint_interval_hours" in text and "shorter than the time step" in text
    assert f"{dt:.4g} s" in text  # the shortest interval it takes
    assert "output.interval_hours" not in text  # only the bad one is named
    assert sim.clock.iteration == 0
    assert not (tmp_path / "out.nc").exists() and not (tmp_path / "often.nc").exists()


def test_an_interval_of_at_least_dt_still_lands_exactly_and_halves_no_step_further(
    tmp_path,
) -> None:
    """The bound is dt itself: an interval of 1.01 dt runs, lands on every scheduled time, and
    no step is cut below half of dt (two steps per interval)."""
    model = drifting_model()
    sim = Simulation(model, stop_time=1000.0)
    dt = sim.current_time_step()
    every = 1.01 * dt
    sim.add_writer(NetCDFWriter(tmp_path / "out.nc"), TimeInterval(every))
    stop = 20 * every
    sim.stop_time = stop
    stats = sim.run()
    assert stats.dt_min >= 0.5 * dt * (1 - 1e-9)
    assert stats.steps <= 2 * 20
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        times = elapsed_seconds(ds)
    np.testing.assert_allclose(times, every * np.arange(21), rtol=1e-12, atol=1e-9)


def test_particles_gone_are_counted_by_how(tmp_path) -> None:
    """Particles that leave through an open boundary, are crushed into a neighbour or are
    removed by an operation (as the thermodynamics removes melted ones) are counted apart, in
    the statistics and in every record of the output."""
    walls = Walls().add_polyline([(-1e5, -10.0), (20e3, -10.0)])
    walls.add_polyline([(-1e5, 5010.0), (20e3, 5010.0)])
    exit_ = OpenBoundary(start=(12e3, -10.0), end=(12e3, 5010.0), outward=(1.0, 0.0))
    model = drifting_model(walls=walls, open_boundaries=[exit_])
    melted = 0  # the particle farthest from the exit, so it cannot leave first

    class Melt:
        name = "melt"

        def apply(self, sim: Simulation) -> None:
            if sim.clock.time >= 3600.0 and sim.model.state.active[melted]:
                sim.model.state.mass[melted] = 0.0
                sim.model.state.active[melted] = False

    sim = Simulation(model, stop_time=4 * 3600.0)
    sim.add_operation(Melt(), TimeInterval(1800.0))
    sim.add_writer(NetCDFWriter(tmp_path / "out.nc"), TimeInterval(1800.0))
    sim.run()
    s = model.state
    past_exit = int(np.count_nonzero(s.position[:, 0] > 12e3))  # where the leavers stopped
    assert past_exit > 0
    assert sim.statistics.particles_left == past_exit
    assert sim.statistics.particles_removed == 1
    assert sim.statistics.particles_merged == 0
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        assert int(ds.particles_left[-1]) == past_exit
        assert int(ds.particles_removed[-1]) == 1
        assert int(ds.particles_merged[-1]) == 0
        gone = (~np.isfinite(ds.x.values)).sum(axis=1)
        counted = ds.particles_left + ds.particles_removed + ds.particles_merged
        np.testing.assert_array_equal(counted.values, gone)  # at every record


def test_particles_crushed_in_a_box_are_counted_as_merged_not_left(tmp_path) -> None:
    """In a closed box nothing can leave: every particle that is gone was crushed into a
    neighbour, and the output counts it so."""
    pos = lattice_positions(0, 10e3, 0, 10e3, 1000.0)
    state = ParticleState.from_floes(pos, 1000.0, 0.8, 0.2)
    model = Model(state, walls=Walls.box(0, 0, 10e3, 10e3), wind=UniformField(15.0, 5.0))
    sim = Simulation(model, stop_time=3 * 3600.0)
    sim.add_writer(NetCDFWriter(tmp_path / "out.nc"), TimeInterval(3600.0))
    sim.run()
    gone = int(np.count_nonzero(~model.state.active))
    assert gone > 0  # the wind crushes some
    assert sim.statistics.particles_merged == gone and sim.statistics.particles_left == 0
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        assert int(ds.particles_merged[-1]) == gone and int(ds.particles_left[-1]) == 0

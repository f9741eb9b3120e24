"""Bad starts and blow-ups are caught (floedem.safety): refused starts, stopped runs, files."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner

from floedem import InputError, Model, ParticleState, SimulationError, UniformField, Walls
from floedem.cli.commands import EXIT_INPUT, main
from floedem.config import load_config
from floedem.output.netcdf import NetCDFWriter
from floedem.safety import (
    MIN_SPEED_LIMIT,
    PAIR_OVERLAP_TOLERANCE,
    WALL_OVERLAP_TOLERANCE,
    check_initial_overlaps,
    clear_initial_overlaps,
    pair_overlaps,
    speed_limit,
    wall_overlaps,
)
from floedem.setup.initial_ice import lattice_positions
from floedem.simulation import Simulation, TimeInterval
from floedem.timeaxis import elapsed_seconds

from .conftest import parameters

D = 1000.0
WALL_THROUGH_THE_ICE = (
    'domain.extra_walls=[{kind="polyline", points=[[50500.0,-20000.0],[50500.0,20000.0]]}]'
)


def one_particle_by_a_wall(y: float) -> Model:
    """A particle at (0, y) beside a wall along the x axis from -5 km to 5 km."""
    state = ParticleState.from_floes([[0.0, y]], D, 0.8, 0.2)
    walls = Walls().add_polyline([(-5e3, 0.0), (5e3, 0.0)])
    return Model(state, parameters(), walls=walls)


def free_pack(**kwargs) -> Model:
    """Touching particles at rest on a 10 km x 5 km lattice, no drag: speeds are kept."""
    state = ParticleState.from_floes(lattice_positions(0, 10e3, 0, 5e3, D), D, 0.8, 0.2)
    return Model(state, parameters(), **kwargs)


def test_centre_on_a_wall_line_is_refused() -> None:
    sim = Simulation(one_particle_by_a_wall(0.0), stop_time=100.0)
    with pytest.raises(InputError) as caught:
        sim.run()
    message = str(caught.value)
    assert "particle 0 at (0, 0) m" in message
    assert "has its centre on wall segment 0 from (-5000, 0) m to (5000, 0) m" in message
    assert "--clear-overlaps" in message and "domain.extra_walls" in message
    assert sim.clock.iteration == 0


def test_particle_one_metre_from_a_wall_is_refused() -> None:
    with pytest.raises(InputError, match=r"particle 0 .* overlap 499 m = 99.8% of its radius"):
        Simulation(one_particle_by_a_wall(1.0), stop_time=100.0).run()
    # within the tolerance it runs
    inside = 0.5 * D * (1 - 0.5 * WALL_OVERLAP_TOLERANCE)
    Simulation(one_particle_by_a_wall(inside), stop_time=100.0).run()


def test_initial_pair_overlap_is_refused() -> None:
    state = ParticleState.from_floes([[0.0, 0.0], [800.0, 0.0]], D, 0.8, 0.2)
    with pytest.raises(InputError, match=r"particle 0 .* overlaps particle 1 .* overlap 200 m"):
        Simulation(Model(state, parameters()), stop_time=100.0).run()
    gap = D - 0.5 * PAIR_OVERLAP_TOLERANCE * 0.5 * D  # half the tolerance: accepted
    state = ParticleState.from_floes([[0.0, 0.0], [gap, 0.0]], D, 0.8, 0.2)
    Simulation(Model(state, parameters()), stop_time=100.0).run()


def test_push_clear_leaves_no_overlap_beyond_tolerance() -> None:
    # a wall through the centres of one column (x = 2500) and another 100 m from the next one
    walls = Walls.box(-10.0, -10.0, 10e3 + 10.0, 5e3 + 10.0)
    walls.add_polyline([(2500.0, -10.0), (2500.0, 5010.0)])
    walls.add_polyline([(6600.0, -10.0), (6600.0, 5010.0)])
    model = free_pack(walls=walls)
    on_the_line = np.flatnonzero(model.state.position[:, 0] == 2500.0)
    with pytest.raises(InputError):
        check_initial_overlaps(model)
    cleared = clear_initial_overlaps(model)
    assert list(cleared.removed) == list(on_the_line) and on_the_line.size == 5
    assert cleared.moved.size > 0 and cleared.largest_shift >= 350.0  # to within 10% of r
    assert wall_overlaps(model).particle.size == 0
    assert pair_overlaps(model).first.size == 0
    check_initial_overlaps(model)
    assert not model.state.active[cleared.removed].any()
    Simulation(model, stop_time=600.0).run()


def test_non_finite_value_stops_the_run_naming_the_particle() -> None:
    sim = Simulation(free_pack(), dt=0.5, stop_time=1000.0)

    def poison(s: Simulation) -> None:
        if s.clock.time >= 200.0:
            s.model.state.thickness[7] = np.nan

    sim.add_callback(poison, TimeInterval(100.0))
    with pytest.raises(SimulationError, match=r"particle 7 has a NaN or infinite value") as caught:
        sim.run()
    assert "t = 300 s" in str(caught.value) and "neighbours" in str(caught.value)
    assert sim.state_failed


def test_speed_above_the_bound_stops_the_run() -> None:
    model = free_pack()
    assert speed_limit(model) == MIN_SPEED_LIMIT  # no forcing: the floor
    sim = Simulation(model, stop_time=100.0)
    sim.run()
    model.state.velocity[4] = (0.0, -1.0e3)  # a bottom-row particle, away from the pack
    sim.stop_time = 200.0
    with pytest.raises(SimulationError, match=r"particle 4 moves at 1000 m/s, above the bound"):
        sim.run()


def test_speed_bound_follows_the_free_drift() -> None:
    wind, current = UniformField(40.0, 0.0), UniformField(0.0, 2.0)
    assert speed_limit(free_pack(wind=wind, current=current)) == MIN_SPEED_LIMIT  # no drag
    state = ParticleState.from_floes([[0.0, 0.0]], D, 0.8, 0.2)
    model = Model(state, wind=wind, current=current)  # Table 1 drag
    a, b = np.sqrt(1.3 * 0.015), np.sqrt(1017.0 * 0.0045)
    assert speed_limit(model) == pytest.approx(10 * (40 * a + 2 * b) / (a + b))


def test_particle_outside_the_box_stops_the_run() -> None:
    sim = Simulation(free_pack(walls=Walls.box(-10.0, -10.0, 10e3 + 10, 5e3 + 10)), stop_time=1e3)

    def teleport(s: Simulation) -> None:
        if s.clock.time >= 200.0:
            s.model.state.position[12] = (60e3, 2500.0)

    sim.add_callback(teleport, TimeInterval(100.0))
    with pytest.raises(SimulationError, match=r"particle 12 has left the domain's box"):
        sim.run()


def test_stopped_run_keeps_its_snapshots_and_says_why(tmp_path) -> None:
    sim = Simulation(free_pack(), stop_time=1000.0)
    sim.add_writer(NetCDFWriter(tmp_path / "out.nc"), TimeInterval(100.0))

    def kick(s: Simulation) -> None:
        if s.clock.time >= 300.0:
            s.model.state.velocity[4] = (0.0, -1.0e3)  # bottom row, away from the pack

    sim.add_callback(kick, TimeInterval(100.0))
    with pytest.raises(SimulationError):
        sim.run()
    with xr.open_dataset(tmp_path / "out.nc") as ds:
        assert list(elapsed_seconds(ds)) == [0.0, 100.0, 200.0, 300.0]  # not the broken state
        assert np.isfinite(ds.x.values).all() and float(np.abs(ds.u).max()) == 0.0
        status = ds.attrs["run_status"]
    assert status.startswith("stopped early: SimulationError: run stopped at t = 400 s")
    assert "particle 4 moves at" in status


def test_cli_refuses_a_wall_through_the_ice(tmp_path) -> None:
    out = tmp_path / "wall.nc"
    args = ["run", "channel", "--days", "0.002", "--out", str(out), "--set", WALL_THROUGH_THE_ICE]
    result = CliRunner().invoke(main, args)
    assert result.exit_code == EXIT_INPUT, result.output
    assert "has its centre on wall segment 7 from (50500, -20000) m" in result.output
    assert "particles overlapping walls: 30, particle pairs overlapping: 0" in result.output
    assert "Traceback" not in result.output and not out.exists()
    cleared = CliRunner().invoke(main, [*args, "--clear-overlaps", "--quiet"])
    assert cleared.exit_code == 0, cleared.output
    assert "30 removed (centre on a wall line)" in cleared.output
    with xr.open_dataset(out) as ds:
        assert "30 removed" in ds.attrs["initial_overlaps_cleared"]
        assert float(ds.thickness.max()) == pytest.approx(0.2)
        assert ds.attrs["run_status"] == "finished"


@pytest.mark.parametrize("scenario", ["channel", "vortex", "jam", "bohai-example"])
def test_shipped_scenarios_start_clear(scenario: str) -> None:
    model = load_config({"run": {"scenario": scenario}}).build().model
    check_initial_overlaps(model)
    # the ice of every shipped scenario at most touches the walls and its neighbours
    assert wall_overlaps(model, 0.0).particle.size == 0
    assert pair_overlaps(model, 1e-9).first.size == 0

"""Progress and start-up: the ETA follows recent speed, compiling is timed apart, warmup."""

from __future__ import annotations

import io
from types import SimpleNamespace

import numpy as np
from click.testing import CliRunner
from rich.console import Console

import floedem
from floedem.progress import SPEED_WINDOW, ProgressBar


def _fake_sim(time: float) -> SimpleNamespace:
    return SimpleNamespace(
        clock=SimpleNamespace(time=time),
        statistics=SimpleNamespace(steps=100, wall_seconds=1.0),
        model=SimpleNamespace(state=SimpleNamespace(active=np.ones(3, bool))),
    )


def test_eta_follows_the_recent_speed_not_the_average() -> None:
    """1 s of simulated time per second for 100 s, then 0.1 per second for 100 s: of 1000 s,
    890 are left; at the recent speed that is 8900 s, at the average speed (0.55/s) 1618 s."""
    now = [0.0]
    quiet = Console(file=io.StringIO())
    bar = ProgressBar(1000.0, 0.0, enabled=True, console=quiet, get_time=lambda: now[0])
    with bar:
        simulated = 0.0
        for second in range(1, 201):
            now[0] = float(second)
            simulated += 1.0 if second <= 100 else 0.1
            bar(_fake_sim(simulated))
        eta = bar.time_remaining
    assert SPEED_WINDOW < 100
    assert eta is not None and abs(eta - 8900.0) < 0.05 * 8900.0


def test_kernels_are_compiled_without_advancing_anything() -> None:
    state = floedem.ParticleState.from_floes(
        floedem.lattice_positions(0, 5e3, 0, 2e3, 1000.0), 1000.0, 0.8, 0.2
    )
    state.velocity[:] = 0.3
    model = floedem.Model(state, walls=floedem.Walls.box(0, 0, 6e3, 2e3))
    before = {k: v.copy() for k, v in state.output_fields().items()}
    model.compile_kernels()
    after = state.output_fields()
    for name, values in before.items():
        assert np.array_equal(values, after[name], equal_nan=True), name
    sim = floedem.Simulation(model, stop_time=600.0)
    stats = sim.run(handle_interrupt=False)
    assert stats.compile_seconds > 0.0 and stats.steps > 0
    assert stats.ns_per_particle_step == 1e9 * stats.wall_seconds / stats.particle_steps


def test_warmup_compiles_and_then_finds_the_cache() -> None:
    from floedem.cli import main
    from floedem.warmup import kernels_cached

    result = CliRunner().invoke(main, ["warmup"])
    assert result.exit_code == 0, result.output
    assert "kernels" in result.output
    assert kernels_cached() is True

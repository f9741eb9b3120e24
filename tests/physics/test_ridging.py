"""Ridging against a wall: floedem's jam against a Mohr-Coulomb continuum (default parameters).

The setups and references are those of ``validation/ridging.py`` at test length: ice driven by
a uniform current (or wind) into a wall across a channel with frictionless walls, run to a
steady jam. The continuum carries a force per unit width P = K_p gamma_e h^2 (N = 1), so the
ice at the wall should be h_c = sqrt(F_wall / (B K_p gamma_e)) thick, and nowhere much thicker
than h_c(x) = sqrt(P(x) / (K_p gamma_e)) with P(x) the drag upstream of x per width.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numba
import pytest

HARNESS = Path(__file__).resolve().parents[2] / "validation" / "ridging.py"


def _load_harness():
    name = "floedem_validation_ridging"
    if name in sys.modules:
        return sys.modules[name]
    spec = importlib.util.spec_from_file_location(name, HARNESS)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module  # dataclasses look their module up while the file runs
    spec.loader.exec_module(module)
    return module


ridging = _load_harness()

WALL_ROW_TOLERANCE = 0.15
"""Wall-row mean thickness within this fraction of h_c at the wall (from the wall force)."""
LOCAL_EXCESS = 1.5
"""No particle thicker than this times its continuum thickness max(h_0, h_c(x_i))."""
FORCE_BALANCE = 0.03
"""At steady state the end wall holds the total drag to this fraction."""

_RUNS: dict[str, dict] = {}


def run(name: str) -> dict:
    """The test-length run of one setup with the default parameters (once per session).

    One numba thread: these models have 2 to 100 particles, where a parallel loop costs more
    than it saves (the results do not depend on the thread count).
    """
    if name not in _RUNS:
        threads = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            _RUNS[name] = ridging.run_setup(name, ridging.ridging_parameters(), quick=True)
        finally:
            numba.set_num_threads(threads)
    return _RUNS[name]


@pytest.mark.parametrize("name", ["pack-aligned", "pack-jittered"])
def test_uniform_pack_wall_row_matches_continuum(name: str) -> None:
    """(i) A uniform pack's wall row is as thick as the continuum that holds the wall force."""
    r = run(name)
    assert r["steady"], f"{name}: no steady jam by {r['simulated_hours']:.1f} h"
    h, h_c = r["wall_row_h_mean"], r["h_c_wall_force"]
    assert h_c > 0.5  # the jam is loaded well beyond the initial 0.2 m: a real check
    assert abs(h / h_c - 1) < WALL_ROW_TOLERANCE, (
        f"{name}: wall-row mean h = {h:.3f} m, continuum h_c = {h_c:.3f} m "
        f"({100 * (h / h_c - 1):+.0f}%; allowed +-{100 * WALL_ROW_TOLERANCE:.0f}%)"
    )


@pytest.mark.parametrize("name", ["small-big", "polydisperse"])
def test_no_particle_much_thicker_than_continuum(name: str) -> None:
    """(ii) Load is not concentrated into one particle: h_i <= 1.5 max(h_0, h_c(x_i))."""
    r = run(name)
    assert r["steady"], f"{name}: no steady jam by {r['simulated_hours']:.1f} h"
    assert r["ratio_max"] <= LOCAL_EXCESS, (
        f"{name}: particle {r['ratio_max_index']} is {r['ratio_max']:.2f} times its continuum "
        f"thickness (allowed {LOCAL_EXCESS}); thickest h = {r['h_max']:.2f} m at D = "
        f"{r['h_max_d']:.1f} m where h_c = {r['h_max_h_c']:.2f} m"
    )


SETUPS = list(ridging.SETUPS)


@pytest.mark.parametrize("name", SETUPS)
def test_no_centre_inside_a_wall(name: str) -> None:
    """(iii) After every batch of steps no particle centre is on or beyond a wall."""
    r = run(name)
    assert r["run"].batches > 10
    assert r["wrong_side"] == 0


@pytest.mark.parametrize("name", SETUPS)
def test_mass_is_constant(name: str) -> None:
    """(iv) Total mass, recomputed from h, N and D after every batch, is constant."""
    r = run(name)
    assert r["mass_drift"] < 1e-12
    assert r["mass_total_drift"] < 1e-12


@pytest.mark.parametrize("name", SETUPS)
def test_wall_holds_the_drag(name: str) -> None:
    """(v) At steady state the measured end-wall force equals the total drag (the harness)."""
    r = run(name)
    assert r["steady"], f"{name}: no steady jam by {r['simulated_hours']:.1f} h"
    assert r["total_drag"] > 0
    assert abs(r["force_balance"] - 1) < FORCE_BALANCE
    assert abs(r["h_c_wall_force"] / r["h_c_wall_drag"] - 1) < 0.5 * FORCE_BALANCE

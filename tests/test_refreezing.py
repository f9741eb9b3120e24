"""Refreezing (floedem.refreezing): bonds form where the water between particles freezes,
thicken by Stefan's law, re-form after breaking; in a whole run they are written, checkpointed
and resumed bit for bit."""

from __future__ import annotations

import math

import numpy as np
import pytest
import xarray as xr

from floedem import InputError, Model, ModelParameters, ParticleState, Walls
from floedem.bonds import B_THICK, BROKEN_TENSION, INTACT
from floedem.refreezing import Refreezing, RefreezingSettings
from floedem.simulation import Simulation

from .cli.conftest import invoke, tiny

D = 1000.0
K_ICE = 2.03
RHO = 917.0
L_F = 3.34e5


def freezing_point(s=32.0):
    """UNESCO (1983) freezing point of sea water (K), written out here."""
    return 273.15 - 0.0575 * s + 1.710523e-3 * s**1.5 - 2.154996e-4 * s**2


def row(gaps, h=0.5, walls=False):
    """Particles along x separated by ``gaps`` (m); with ``walls`` a coast at x = -D/2 - 5 m."""
    x = [0.0]
    for g in gaps:
        x.append(x[-1] + D + g)
    state = ParticleState.from_floes(np.column_stack([x, np.zeros(len(x))]), D, 1.0, h)
    w = Walls(np.array([[-0.5 * D - 5.0, -D, -0.5 * D - 5.0, D]])) if walls else None
    return Model(state, ModelParameters(), walls=w)


def run_refreezing(model, settings, hours):
    sim = Simulation(model, dt=1.5, stop_time=hours * 3600.0)
    op = Refreezing(settings)
    sim.add_operation(op, _every(settings.interval))
    sim.run()
    return op


def _every(seconds):
    from floedem.simulation import TimeInterval

    return TimeInterval(seconds)


def test_bonds_form_only_across_small_gaps_in_freezing_air():
    gaps = [5.0, 15.0, 30.0]  # 0.5%, 1.5%, 3% of D; the formation gap is 2%
    cold = RefreezingSettings(enabled=True, air_temperature=263.15, grow=False)
    model = row(gaps, walls=True)
    run_refreezing(model, cold, 1.0)
    pairs = {tuple(e) for e in model.bonds.ends.tolist()}
    assert pairs == {(0, 1), (1, 2), (0, -1)}  # the 30 m gap stays open; the coast 5 m away bonds
    assert (model.bonds.values[:, B_THICK] == cold.new_thickness).all()
    warm = RefreezingSettings(enabled=True, air_temperature=freezing_point() + 0.5)
    model = row(gaps, walls=True)
    run_refreezing(model, warm, 1.0)
    assert len(model.bonds) == 0
    off = RefreezingSettings(enabled=True, air_temperature=263.15, coasts=False, grow=False)
    model = row(gaps, walls=True)
    run_refreezing(model, off, 1.0)
    assert {tuple(e) for e in model.bonds.ends.tolist()} == {(0, 1), (1, 2)}


@pytest.mark.parametrize("air", [263.15, 248.15])
def test_bond_thickness_follows_stefan(air):
    """t_b^2 = t_0^2 + 2 k_i (T_f - T_a) t / (rho_i L_f) after formation (hourly steps, each
    exact), capped at the particles' h."""
    settings = RefreezingSettings(enabled=True, air_temperature=air, new_thickness=0.02)
    model = row([5.0], h=2.0)
    run_refreezing(model, settings, 49.0)
    # formed at the first call (1 h), then grown over 48 h
    grown = math.sqrt(0.02**2 + 2 * K_ICE * (freezing_point() - air) * 48 * 3600 / (RHO * L_F))
    assert model.bonds.values[0, B_THICK] == pytest.approx(grown, rel=1e-9)
    thin = row([5.0], h=0.05)
    run_refreezing(thin, settings, 49.0)
    assert thin.bonds.values[0, B_THICK] == pytest.approx(0.05, rel=1e-12)


def test_a_broken_bond_refreezes():
    settings = RefreezingSettings(enabled=True, air_temperature=263.15, grow=False)
    model = row([5.0])
    sim = Simulation(model, dt=1.5, stop_time=3600.0)
    op = Refreezing(settings)
    sim.add_operation(op, _every(settings.interval))
    sim.run()
    assert len(model.bonds) == 1 and model.bonds.formed == 1
    model.bonds.status[0] = BROKEN_TENSION  # as the step would mark it
    sim.clock.time = 2 * 3600.0  # an hour later, still cold and still close
    op.apply(sim)
    assert model.bonds.broken["tension"] == 1
    assert model.bonds.formed == 2 and len(model.bonds) == 1
    assert model.bonds.status[0] == INTACT


def test_initial_cover_is_bonded_to_its_neighbours_and_coast():
    settings = RefreezingSettings(enabled=True, initial=True, form=False, grow=False)
    model = row([0.0, 0.0, 0.0], h=0.3, walls=True)
    sim = Simulation(model, dt=1.5, stop_time=60.0)
    sim.add_operation(Refreezing(settings), _every(settings.interval))
    sim.run()
    assert len(model.bonds) == 4
    assert (model.bonds.values[:, B_THICK] == 0.3).all()  # the thinner particle's h


BONDED = """[refreezing]
enabled = true
initial = true
floe_ids = true
interval_hours = 0.25
[bonds]
flexural_strength = 2.0e5
"""


def test_a_bonded_run_writes_its_bonds_and_resumes_bit_for_bit(tmp_path):
    full = tiny(tmp_path, "full", days=0.1, sections=BONDED)
    assert invoke("run", full, "--quiet").exit_code == 0
    part = tiny(tmp_path, "part", days=0.1, sections=BONDED)
    assert invoke("run", part, "--quiet", "--days", str(1.0 / 24)).exit_code == 0
    result = invoke("resume", str(tmp_path / "part.checkpoint.npz"), "--days", "0.1", "--quiet")
    assert result.exit_code == 0, result.output
    with xr.open_dataset(tmp_path / "full.nc") as a, xr.open_dataset(tmp_path / "part.nc") as b:
        for name in ("x", "u", "bond_count", "bond_stress", "floe_id", "bonds_broken",
                     "bonds_intact", "floe_count", "fsd_exponent"):  # fmt: skip
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name
        assert a.bonds_formed.values[0] > 0
        # intact + broken since the start never exceeds what formed
        assert (a.bonds_intact + a.bonds_broken <= a.bonds_formed).all()
        n = a.bond_count.isel(time=-1).values
        assert np.nansum(n) >= 2 * a.bonds_intact.values[-1] - 2 * a.sizes["particle"]
        assert a.floe_count.values[-1] >= 1
        assert a.bonds_broken.attrs["units"] == "1"
    with xr.open_dataset(tmp_path / "full_grid.nc") as g:
        assert "bond_damage" in g
        d = g.bond_damage.values
        assert np.nanmin(d) >= 0.0 and np.nanmax(d) <= 1.0


def test_the_floe_size_distribution_is_drawn_or_refused_clearly(tmp_path):
    bonded = tiny(tmp_path, "bonded", days=0.02, sections=BONDED)
    assert invoke("run", bonded, "--quiet").exit_code == 0
    png = tmp_path / "fsd.png"
    result = invoke("plot", str(tmp_path / "bonded.nc"), "--fsd", "--out", str(png))
    assert result.exit_code == 0, result.output
    assert png.stat().st_size > 1000
    plain = tiny(tmp_path, "plain", days=0.02)
    assert invoke("run", plain, "--quiet").exit_code == 0
    result = invoke("plot", str(tmp_path / "plain.nc"), "--fsd")
    assert result.exit_code != 0
    assert "floe_id" in result.output and "Traceback" not in result.output


def test_a_formation_gap_beyond_the_rows_is_refused_by_name():
    model = row([5.0])
    settings = RefreezingSettings(enabled=True, formation_gap=0.5, initial=True)
    with pytest.raises(InputError, match=r"refreezing\.formation_gap"):
        Refreezing(settings).bond_cover(model)

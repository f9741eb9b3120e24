"""Jam against a boom: the steady thickness profile against jam theory (fast version)."""

from __future__ import annotations

import numpy as np
import pytest

from floedem.analysis.jam_theory import jam_thickness, measure_jam
from floedem.parameters import PlasticityParameters
from floedem.scenarios.jam import jam, jam_parameters
from floedem.simulation import Simulation

WIDTH = 6.0e3
EDGE_THICKNESS = 0.5


@pytest.fixture(scope="module", params=["continuum", "paper-literal"])
def jammed(request):
    parameters = jam_parameters(0.0, 0.0)
    parameters = parameters.model_copy(
        update={"plasticity": PlasticityParameters(reading=request.param)}
    )
    case = jam(
        width=WIDTH,
        loose_length=40e3,
        days=2.0,
        lattice="hexagonal",
        jitter=20.0,
        parameters=parameters,
    )
    mass0 = case.model.state.mass.copy()
    peak = []
    sim = Simulation(case.model, stop_time=case.stop_time)
    sim.add_callback(lambda s: peak.append(s.model.kinetic_energy()), _every_hour())
    sim.run()
    return case.model, mass0, max(peak), request.param


def _every_hour():
    from floedem.simulation import TimeInterval

    return TimeInterval(3600.0)


def test_jam_reaches_steady_state(jammed) -> None:
    model, _, peak, _ = jammed
    assert model.kinetic_energy() < 1e-2 * peak


def test_profile_follows_wide_channel_theory(jammed) -> None:
    model, _, _, reading = jammed
    m = measure_jam(model, WIDTH)
    theory = jam_thickness(m["x"] - m["edge"], EDGE_THICKNESS, m["surface_stress"])
    if reading == "paper-literal":
        # the bin touching the boom feels the boom itself; compare all others. The profile as
        # a whole is within 10% of theory; single bins scatter more with the packing (the jam
        # is thicker than theory near the boom, where ice ridged as it arrived, by 5-20%
        # depending on the realisation: see validation/REPORT.md)
        inner = slice(0, -1)
        error = m["thickness"][inner] / theory[inner] - 1
        assert len(error) >= 6
        assert np.mean(np.abs(error)) < 0.10
        assert np.all(np.abs(error) < 0.25)
    else:
        # every bin, the boom's included: no excess at the boom any more, but the ridged
        # particles slip into each other's gaps and the jam is thinner than theory, by 5-22%
        # on 2026-12-15 (the target of 10% in every bin is not met yet: docs/model.md Sec. 4.1)
        error = m["thickness"] / theory - 1
        assert len(error) >= 7
        assert error[-1] < 0.0
        assert np.mean(np.abs(error)) < 0.15
        assert np.all(np.abs(error) < 0.25)
    # the jam thickens several-fold downstream: the check is not trivially met by a flat profile
    assert m["thickness"].max() > (2.5 if reading == "paper-literal" else 2.2) * EDGE_THICKNESS
    # the drag per channel area is less than on one particle: open water between disks
    assert 0.5 < m["surface_stress"] / (1017 * 0.0045 * 0.3**2) < 1.0


def test_plasticity_invariants(jammed) -> None:
    model, mass0, _, _ = jammed
    s = model.state
    assert np.all(s.concentration <= 1.0)
    thickened = s.thickness > EDGE_THICKNESS
    assert thickened.sum() > 50
    assert np.all(s.concentration[thickened] == 1.0)
    volume = 917.0 * s.thickness * s.concentration * np.pi / 4 * s.diameter**2
    assert np.max(np.abs(volume / mass0 - 1)) < 1e-12
    assert model.mass_left() == 0.0

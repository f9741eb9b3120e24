"""A run with thermodynamics from a configuration: the budget in the output to round-off, the
new fields, and a resumed run equal to an uninterrupted one bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

from .conftest import invoke, tiny

THERMO = """[thermodynamics]
enabled = true
interval_hours = 0.4
air_temperature = 250.0
dew_point = 247.0
longwave = 180.0
snowfall = 2e-5
"""

FIELDS = ("x", "y", "u", "v", "thickness", "concentration", "mass", "snow_depth",
          "surface_temperature", "ice_grown", "heat_into_ice")  # fmt: skip


def cold(tmp_path, name: str, days: float = 0.1) -> str:
    return tiny(tmp_path, name, days, sections=THERMO)


def test_a_cold_run_grows_ice_and_closes_its_budget(tmp_path) -> None:
    result = invoke("run", cold(tmp_path, "cold"), "--quiet")
    assert result.exit_code == 0, result.output
    with xr.open_dataset(tmp_path / "cold.nc") as ds:
        grown = ds.ice_grown.values  # records every 0.5 h and at the end (2.4 h)
        assert grown[0] == 0 and (np.diff(grown) > 0).all()
        mass = np.nansum(ds.mass.values, axis=1) + ds.mass_left.values
        # the ice in the file plus what left equals the start plus what grew, melted, removed
        balance = mass + ds.ice_melted.values + ds.ice_removed.values - mass[0] - grown
        assert np.abs(balance).max() < 1e-12 * mass[0]
        assert np.abs(ds.mass_budget_error.values).max() < 1e-12 * mass[0]
        heat = ds.heat_budget_error.values
        assert np.abs(heat).max() < 1e-9 * 3.34e5 * grown[-1]
        assert (ds.heat_into_ice.values[1:] < 0).all()  # the ice loses heat to cold air
        t_s = ds.surface_temperature.values[-1]
        assert np.nanmax(t_s) < 271.0 and np.nanmin(t_s) > 250.0
        assert np.nanmin(ds.snow_depth.values[-1]) > 0
        assert ds.snow_depth.attrs["standard_name"] == "surface_snow_thickness"
        assert "thermodynamics" in ds.attrs


def test_a_resumed_thermodynamic_run_equals_the_uninterrupted_one(tmp_path) -> None:
    assert invoke("run", cold(tmp_path, "full"), "--quiet").exit_code == 0
    assert invoke("run", cold(tmp_path, "part"), "--quiet", "--days", str(1 / 24)).exit_code == 0
    result = invoke("resume", str(tmp_path / "part.checkpoint.npz"), "--days", "0.1", "--quiet")
    assert result.exit_code == 0, result.output
    with xr.open_dataset(tmp_path / "full.nc") as a, xr.open_dataset(tmp_path / "part.nc") as b:
        assert np.array_equal(a.time.values, b.time.values)
        for name in FIELDS:
            assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name


def test_freeze_up_needs_a_closed_sea(tmp_path) -> None:
    path = cold(tmp_path, "open")
    text = (
        open(path).read().replace("snowfall = 2e-5", "snowfall = 2e-5\nfreeze_up_spacing = 1000.0")
    )
    open(path, "w").write(text)
    result = invoke("run", path, "--quiet")
    assert result.exit_code != 0
    assert "walls do not close a sea around the ice" in result.output


def test_the_grid_file_has_snow_and_surface_temperature(tmp_path) -> None:
    path = cold(tmp_path, "grid", days=0.05)  # with the tiny run's grid output
    assert invoke("run", path, "--quiet").exit_code == 0
    with (
        xr.open_dataset(tmp_path / "grid.nc") as p,
        xr.open_dataset(tmp_path / "grid_grid.nc") as g,
    ):
        assert g.sisnthick.attrs["standard_name"] == "surface_snow_thickness"
        snow = p.snow_depth.values[-1]
        inner = g.sisnthick.values[-1][np.isfinite(g.sisnthick.values[-1])]
        assert inner.size and np.nanmin(snow) - 1e-12 <= inner.min()
        assert inner.max() <= np.nanmax(snow) + 1e-12  # a weighted mean of the particles'
        t_s, grid_t = p.surface_temperature.values[-1], g.sitemptop.values[-1]
        grid_t = grid_t[np.isfinite(grid_t)]
        assert np.nanmin(t_s) - 1e-9 <= grid_t.min() and grid_t.max() <= np.nanmax(t_s) + 1e-9
        # mass tendencies: signs as SIMIP's, and the cells hold the particles' total
        assert (g.sidmassgrowthbot.values >= 0).all() and (g.sidmassmelttop.values <= 0).all()
        assert (g.sidmassmeltbot.values <= 0).all() and g.sidmassgrowthbot.values[-1].max() > 0
        cell = float(g.x[1] - g.x[0]) * float(g.y[1] - g.y[0])
        n, d = p.concentration.values[-1], p.diameter.values[-1]
        floes = 917.0 * p.basal_growth_rate.values[-1] * n * np.pi / 4 * d**2
        assert np.nansum(g.sidmassgrowthbot.values[-1] + g.sidmassmeltbot.values[-1]) * cell == (
            pytest.approx(np.nansum(floes), rel=1e-9)
        )

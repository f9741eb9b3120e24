"""The winter case: thermodynamics from ERA5/CMEMS-style files over a real-sea setup, short."""

from __future__ import annotations

import numpy as np
import xarray as xr
from click.testing import CliRunner

from floedem.cli import main


def test_a_winter_day_grows_ice_forms_particles_and_closes_its_budget(tmp_path) -> None:
    out = tmp_path / "winter.nc"
    result = CliRunner().invoke(
        main,
        ["run", "bohai-winter", "--days", "1.0", "--out", str(out), "--quiet",
         "--set", "thermodynamics.freeze_up_spacing=6000.0", "--set", "domain.diameter=6000.0",
         "--set", "output.interval_hours=3.0"],
    )  # fmt: skip
    assert result.exit_code == 0, result.output
    with xr.open_dataset(out) as ds:
        assert "t2m in" in ds.attrs["thermodynamics"]
        first, last = ds.isel(time=0), ds.isel(time=-1)
        alive = np.isfinite(first.mass.values)
        n0 = int(alive.sum())  # the first cover; the slots after it fill as open water freezes
        assert not alive[n0:].any() and np.isfinite(last.mass.values[n0:]).sum() > 10
        kept = alive & np.isfinite(last.mass.values)
        grew = last.thickness.values[kept] > first.thickness.values[kept]
        assert grew.mean() > 0.9  # the cold air thickens the first cover
        mass = np.nansum(first.mass.values)
        assert np.abs(ds.mass_budget_error.values).max() < 1e-12 * mass
        assert np.abs(ds.heat_budget_error.values).max() < 1e-9 * 3.34e5 * ds.ice_grown[-1]
        t_s = last.surface_temperature.values
        assert 240 < np.nanmin(t_s) and np.nanmax(t_s) < 273.15

"""The command line end to end on short runs."""

from __future__ import annotations

import numpy as np
import xarray as xr
from click.testing import CliRunner

from floedem.cli import main


def test_list_names_the_scenarios() -> None:
    result = CliRunner().invoke(main, ["list"])
    assert result.exit_code == 0
    assert "channel" in result.output and "vortex" in result.output


def test_run_channel_writes_netcdf(tmp_path) -> None:
    out = tmp_path / "channel.nc"
    result = CliRunner().invoke(
        main, ["run", "channel", "--days", "0.02", "--out", str(out), "--output-interval", "0.24"]
    )
    assert result.exit_code == 0, result.output
    with xr.open_dataset(out) as ds:
        assert ds.sizes["particle"] == 30 * 190
        assert ds.sizes["time"] == 3  # 0, 0.01 d, 0.02 d
        assert ds.attrs["preset"] == "table1"
        assert ds.attrs["number_of_steps"] > 0
        assert ds.attrs["time_step"] > 0
        # the ice drifts downstream at close to the free-drift speed
        u = ds.u.isel(time=-1).values
        assert np.median(u) > 0.7


def test_bad_dt_is_a_clear_error(tmp_path) -> None:
    result = CliRunner().invoke(
        main, ["run", "channel", "--days", "0.01", "--dt", "50", "--out", str(tmp_path / "x.nc")]
    )
    assert result.exit_code == 2
    assert "unstable" in result.output
    assert "Traceback" not in result.output


def test_bad_option_values(tmp_path) -> None:
    runner = CliRunner()
    r = runner.invoke(main, ["run", "channel", "--dt", "fast"])
    assert r.exit_code == 2 and "time.time_step" in r.output
    r = runner.invoke(main, ["run", "vortex", "--preset", "table1"])
    assert r.exit_code == 2 and "presets" in r.output
    r = runner.invoke(main, ["run", "channel", "--preset", "nope", "--out", str(tmp_path / "y.nc")])
    assert r.exit_code == 2 and "nope" in r.output

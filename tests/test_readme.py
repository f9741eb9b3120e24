"""The README's Python examples run as written, in order, in one namespace."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from floedem.cli import main

README = Path(__file__).resolve().parents[1] / "README.md"
BLOCK = re.compile(r"```python\n(.*?)```", re.S)


def _era5_and_cmems(folder: Path) -> None:
    """Small ERA5- and CMEMS-like files over the example's ice (lon/lat, with units)."""
    lon = np.linspace(119.5, 122.0, 11)
    lat = np.linspace(38.5, 39.8, 7)
    times = np.array(["2021-01-15T00", "2021-01-15T12", "2021-01-16T00"], dtype="datetime64[ns]")
    shape = (len(times), len(lat), len(lon))
    coords = {
        "time": times,
        "latitude": ("latitude", lat, {"units": "degrees_north"}),
        "longitude": ("longitude", lon, {"units": "degrees_east"}),
    }
    dims = ("time", "latitude", "longitude")
    fields = {
        "era5": {"u10": 8.0, "v10": 2.0, "units": "m s-1"},
        "cmems": {"uo": 0.1, "vo": 0.05, "zos": 0.0, "units": "m s-1"},
    }
    for name, variables in fields.items():
        (folder / name).mkdir()
        units = variables.pop("units")
        data = {
            k: (dims, np.full(shape, v), {"units": "m" if k == "zos" else units})
            for k, v in variables.items()
        }
        xr.Dataset(data, coords=coords).to_netcdf(folder / name / f"{name}.nc")


@pytest.mark.scenario
def test_readme_python_examples_run(tmp_path, monkeypatch) -> None:
    from click.testing import CliRunner

    blocks = BLOCK.findall(README.read_text())
    assert len(blocks) >= 3
    monkeypatch.chdir(tmp_path)
    # what the quick start leaves behind (one step's worth of the channel, not a day)
    run = CliRunner().invoke(main, ["run", "channel", "--days", "0.01", "--out", "channel.nc"])
    assert run.exit_code == 0, run.output
    _era5_and_cmems(tmp_path)
    namespace: dict = {}
    for code in blocks:
        exec(compile(code, str(README), "exec"), namespace)
    assert (tmp_path / "box.nc").is_file()
    with xr.open_dataset(tmp_path / "box.nc") as ds:
        assert ds.sizes["time"] == 7  # 0 to 6 h, hourly
    assert namespace["model"].wind.describe()["type"] != "uniform"  # the gridded example ran
    times = [t for t, _ in namespace["peaks"]]  # the callback example: every 10 min
    sim = namespace["drift"]
    assert times[0] == 0.0 and np.allclose(np.diff(times), 600.0)
    assert 2 * 3600.0 - times[-1] < 600.0 or namespace["at_rest"](sim)  # to 2 h, or at rest
    assert times[-1] <= sim.clock.time < times[-1] + 600.0

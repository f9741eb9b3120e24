"""Calibration against buoy tracks: a twin test (tracks from a run with known C_a and C_w, plus
noise, fitted back), the track readers, and clear errors for bad input."""

from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
import xarray as xr

from floedem.config import ConfigError, load_config
from floedem.ensemble import calibrate
from floedem.ensemble.calibration import RESULT, read_observations
from floedem.errors import InputError
from floedem.runner import build_simulation
from floedem.timeaxis import elapsed_seconds

from .conftest import invoke

TRUE_AIR, TRUE_WATER = 0.0015, 0.0045
NOISE = 10.0
"""Standard deviation of the position noise added to the true tracks (m)."""
BUOYS = 8
TOLERANCE = 0.05
TWIN = """
[run]
scenario = "vortex"
[time]
days = 0.2
[drag]
air_drag_coefficient = {air}
water_drag_coefficient = {water}
[forcing]
coriolis_parameter = 1.4e-4
current_speed = 0.1
x_centre = 30000.0
y_centre = 40000.0
[domain]
diameter = 4000.0
thickness = 1.0
box_size = 60000.0
[output]
path = "{out}"
interval_hours = 0.5
checkpoint_interval_hours = 1.0
"""


def _twin(tmp_path, air: float, water: float, name: str) -> str:
    """The twin configuration: ~100 particles in a small vortex box with Coriolis and a current,
    so that the drift depends on C_a and C_w apart, not only on their ratio."""
    path = tmp_path / f"{name}.toml"
    path.write_text(TWIN.format(air=air, water=water, out=tmp_path / f"{name}.nc"))
    return str(path)


def _tracks(tmp_path, rng) -> tuple[pd.DataFrame, str]:
    truth = _twin(tmp_path, TRUE_AIR, TRUE_WATER, "truth")
    sim, _ = build_simulation(load_config(truth))
    sim.run()
    rows = []
    with xr.open_dataset(tmp_path / "truth.nc") as ds:
        t = elapsed_seconds(ds)
        for k in np.linspace(0, ds.sizes["particle"] - 1, BUOYS).astype(int):
            for j in range(t.size):
                x, y = float(ds.x[j, k]), float(ds.y[j, k])
                rows.append((f"buoy-{k}", t[j], x + rng.normal(0, NOISE), y + rng.normal(0, NOISE)))
    frame = pd.DataFrame(rows, columns=["id", "time", "x", "y"])
    path = tmp_path / "tracks.csv"
    frame.to_csv(path, index=False)
    return frame, str(path)


def test_twin_drag_coefficients_are_fitted_back(tmp_path, rng, client) -> None:
    _, tracks = _tracks(tmp_path, rng)
    start = _twin(tmp_path, 1.2 * TRUE_AIR, 0.85 * TRUE_WATER, "start")
    seen = []
    result = calibrate(
        start,
        tracks,
        ["drag.air_drag_coefficient", "drag.water_drag_coefficient"],
        tmp_path / "cal",
        client=client,
        on_iteration=seen.append,
    )
    assert result.best["drag.air_drag_coefficient"] == pytest.approx(TRUE_AIR, rel=TOLERANCE)
    assert result.best["drag.water_drag_coefficient"] == pytest.approx(TRUE_WATER, rel=TOLERANCE)
    for key, true in (
        ("drag.air_drag_coefficient", TRUE_AIR),
        ("drag.water_drag_coefficient", TRUE_WATER),
    ):
        error = result.standard_error[key]
        assert 0 < error < TOLERANCE * true
    # the misfit falls from the start to about the noise (RMS of a 2-D error: sqrt(2) sigma)
    assert seen[0]["rms_misfit_m"] > 10 * NOISE
    assert result.rms_misfit == pytest.approx(np.sqrt(2) * NOISE, rel=0.3)
    saved = json.loads((tmp_path / "cal" / RESULT).read_text())
    assert saved["best"] == result.best and len(saved["iterations"]) == len(seen)
    assert len(result.picks) == BUOYS


def test_tracks_from_csv_and_netcdf_agree(tmp_path) -> None:
    config = load_config(_twin(tmp_path, TRUE_AIR, TRUE_WATER, "c"))
    frame = pd.DataFrame(
        {
            "id": ["a", "a", "b"],
            "time": [0.0, 1800.0, 0.0],
            "x": [1.0, 2.0, 3.0],
            "y": [4.0, 5.0, 6.0],
        }
    )
    frame.to_csv(tmp_path / "t.csv", index=False)
    xr.Dataset({k: ("obs", frame[k].to_numpy()) for k in frame}).to_netcdf(tmp_path / "t.nc")
    a = read_observations(tmp_path / "t.csv", config)
    b = read_observations(tmp_path / "t.nc", config)
    for name in ("ids", "time", "x", "y"):
        assert np.array_equal(getattr(a, name), getattr(b, name))
    assert a.buoys() == ["a", "b"]
    dated = frame.assign(time=["2000-01-01T00:00", "2000-01-01T00:30", "2000-01-01T00:00"])
    dated.to_csv(tmp_path / "d.csv", index=False)  # dates against the run's (nominal) origin
    assert np.array_equal(read_observations(tmp_path / "d.csv", config).time, a.time)


def test_bad_tracks_and_keys_are_named(tmp_path) -> None:
    cfg = _twin(tmp_path, TRUE_AIR, TRUE_WATER, "c")
    config = load_config(cfg)
    pd.DataFrame({"id": ["a"], "time": [0.0], "east": [1.0]}).to_csv(
        tmp_path / "bad.csv", index=False
    )
    with pytest.raises(InputError, match="lacks x and y, or lon and lat"):
        read_observations(tmp_path / "bad.csv", config)
    pd.DataFrame({"id": ["a"], "time": [1e6], "x": [1.0], "y": [1.0]}).to_csv(
        tmp_path / "late.csv", index=False
    )
    with pytest.raises(InputError, match="the run covers 0 to 17280 s"):
        read_observations(tmp_path / "late.csv", config)
    pd.DataFrame({"id": ["a"], "time": [0.0], "lon": [1.0], "lat": [1.0]}).to_csv(
        tmp_path / "ll.csv", index=False
    )
    with pytest.raises(InputError, match="no map projection"):
        read_observations(tmp_path / "ll.csv", config)
    tracks, out = str(tmp_path / "late.csv"), str(tmp_path / "o")
    keys = ("drag.air_drag_coefficient", "drag.water_drag_coeficient")  # --fit A B, as typed
    r = invoke("calibrate", cfg, "--observations", tracks, "--fit", *keys, "--out", out)
    assert r.exit_code == 2 and "did you mean drag.water_drag_coefficient" in r.output
    with pytest.raises(ConfigError, match="start value is 0"):
        calibrate(
            cfg,
            tmp_path / "late.csv",
            ["forcing.coriolis_parameter"],
            tmp_path / "o",
            settings=["forcing.coriolis_parameter=0"],
        )
    assert not (tmp_path / "o").exists()


def test_tracks_in_lon_lat_go_onto_the_plane(tmp_path, monkeypatch) -> None:
    """lon/lat tracks are put on the model plane with the scenario's map projection."""
    from floedem.config import Config
    from floedem.setup.projection import MapProjection

    config = load_config(_twin(tmp_path, TRUE_AIR, TRUE_WATER, "c"))
    case = config.build()
    case.model.projection = MapProjection(lon_0=120.9, lat_0=39.85)  # as a real sea has
    monkeypatch.setattr(Config, "build", lambda self: case)
    x, y = np.array([1000.0, -25000.0]), np.array([500.0, 40000.0])
    lon, lat = case.model.projection.to_lonlat(x, y)
    frame = pd.DataFrame(
        {"buoy": ["a", "a"], "time": [0.0, 60.0], "longitude": lon, "latitude": lat}
    )
    frame.to_csv(tmp_path / "ll.csv", index=False)
    obs = read_observations(tmp_path / "ll.csv", config)
    assert np.allclose(obs.x, x, atol=1e-6) and np.allclose(obs.y, y, atol=1e-6)

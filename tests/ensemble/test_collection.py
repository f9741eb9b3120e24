"""Collecting a real-sea ensemble: particles and grids, each with its own lon/lat; a member's
missing grid is said; a collection is never replaced by one with fewer members."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest
import xarray as xr

import floedem.ensemble
from floedem.ensemble import define
from floedem.ensemble.collection import (
    COLLECTED,
    CollectionWarning,
    collect,
    grid_path,
    open_ensemble,
)
from floedem.ensemble.definition import MEMBER_OUTPUT
from floedem.ensemble.members import RESULT_FILE
from floedem.errors import InputError

from .conftest import invoke

MAP_SETTINGS = [
    "time.days=0.01",  # 14.4 min of the Bohai example: start and end, with two snapshots between
    "output.interval_hours=0.08",
    "output.grid_spacing=20000.0",  # coarse cells: the grid's dimensions, not its detail
]
VARY = "drag.air_drag_coefficient=0.010,0.015"
MEMBERS = ("member-000", "member-001")


@pytest.fixture(scope="module")
def map_ensemble(tmp_path_factory):
    """A two-member ensemble of the bohai-example map scenario with gridded output, run once
    on an in-process Dask worker (collecting it is what the tests here look at)."""
    from distributed import Client, LocalCluster

    folder = tmp_path_factory.mktemp("map") / "e"
    e = define("bohai-example", folder, vary=[VARY], settings=MAP_SETTINGS)
    cluster = LocalCluster(
        n_workers=1, threads_per_worker=1, processes=False, dashboard_address=":0"
    )
    with Client(cluster) as client:
        try:
            floedem.ensemble.run(e, client=client, progress=False).close()
        finally:
            cluster.close()
    return folder


def _copy(folder, tmp_path):
    out = tmp_path / "e"
    shutil.copytree(folder, out)
    return out


def test_map_ensemble_with_grids_is_collected(map_ensemble, tmp_path) -> None:
    folder = _copy(map_ensemble, tmp_path)
    (folder / COLLECTED).unlink()
    r = invoke("ensemble-collect", str(folder))
    assert r.exit_code == 0, r.output
    assert "warning" not in r.output
    with xr.open_dataset(folder / COLLECTED) as ds:
        assert list(ds.member.values) == list(MEMBERS)
        assert json.loads(ds.attrs["members_without_grid"]) == []
        # the particles' lon/lat per member and time, the grid's per cell
        assert ds.lon.dims == ("member", "time", "particle")
        assert ds.grid_lon.dims == ("grid_y", "grid_x")
        assert ds.grid_siconc.dims == ("member", "time", "grid_y", "grid_x")
        assert ds.grid_siconc.attrs["grid_mapping"] in ds.variables
        siconc = []
        for k, name in enumerate(MEMBERS):
            with xr.open_dataset(folder / name / MEMBER_OUTPUT) as p:
                assert np.array_equal(ds.lon.values[k], p.lon.values, equal_nan=True)
                assert np.array_equal(ds.lat.values[k], p.lat.values, equal_nan=True)
            with xr.open_dataset(grid_path(folder / name)) as g:
                assert np.array_equal(ds.grid_lon.values, g.lon.values)
                assert np.array_equal(ds.grid_lat.values, g.lat.values)
                assert np.array_equal(ds.grid_siconc.values[k], g.siconc.values, equal_nan=True)
                siconc.append(g.siconc.values)
        assert np.isfinite(siconc).any()
        assert np.allclose(ds.grid_siconc_mean.values, np.mean(siconc, axis=0), equal_nan=True)


def test_a_missing_grid_is_said(map_ensemble, tmp_path) -> None:
    folder = _copy(map_ensemble, tmp_path)
    missing = grid_path(folder / "member-001")
    missing.unlink()
    out = tmp_path / "other.nc"
    r = invoke("ensemble-collect", str(folder), "--out", str(out))
    assert r.exit_code == 0, r.output
    assert "warning:" in r.output and "member-001" in " ".join(r.output.split())
    with xr.open_dataset(out) as ds:
        assert json.loads(ds.attrs["members_without_grid"]) == ["member-001"]
        assert np.isnan(ds.grid_siconc.sel(member="member-001").values).all()
        assert np.isfinite(ds.grid_siconc.sel(member="member-000").values).any()
    with pytest.warns(CollectionWarning, match="member-001"):  # the Python API says it too
        open_ensemble(folder).close()


def test_a_collection_is_not_replaced_by_one_with_fewer_members(map_ensemble, tmp_path) -> None:
    folder = _copy(map_ensemble, tmp_path)
    collected = folder / COLLECTED
    before = collected.read_bytes()
    (folder / "member-001" / RESULT_FILE).unlink()  # member-001 no longer counts as finished
    r = invoke("ensemble-collect", str(folder))
    assert r.exit_code == 2, r.output
    text = " ".join(r.output.split())
    assert "member-001" in text and "--overwrite" in text and "Traceback" not in text
    assert collected.read_bytes() == before  # left as it was
    with pytest.raises(InputError, match="member-001 would be lost"):
        collect(folder)
    r = invoke("ensemble-collect", str(folder), "--overwrite")
    assert r.exit_code == 0, r.output
    with xr.open_dataset(collected) as ds:
        assert list(ds.member.values) == ["member-000"]

"""One dataset for an ensemble: its members' outputs along a ``member`` dimension, with
summaries.

:func:`open_ensemble` opens every finished member's particle output (and gridded output, if
the members wrote one) lazily with xarray and dask, and puts them along ``member``, with each
varied key as a coordinate on it (``drag.air_drag_coefficient`` is the coordinate
``drag_air_drag_coefficient``; its attribute ``config_key`` names the key). Every variable of
the gridded output is renamed ``grid_NAME`` on the dimensions ``grid_y``, ``grid_x`` (the
particle output has its own ``x``, ``y``, and on a map its own ``lon``, ``lat`` per particle,
so the grid's cell-centre ``lon``, ``lat`` are the coordinates ``grid_lon``, ``grid_lat`` and
its grid mapping ``grid_crs``). A member whose configuration asks for a grid
(``output.grid_spacing``) but whose grid file is missing is named in the attribute
``members_without_grid`` and in a :class:`CollectionWarning`. It adds per member:

- time series ``mean_thickness``, ``max_thickness`` (m), ``ice_area`` (the floes' area,
  sum of N pi D^2 / 4, m^2) and ``ice_extent`` (the area of the particles whose
  concentration is at least ``EXTENT_CONCENTRATION``, sum of pi D^2 / 4, m^2);
- their values at the last output (``final_...``);
- for the channel case, the front times ``front_bell_time``, ``front_boom_time`` (d) and
  ``jam_thickness`` (m) of :mod:`floedem.analysis.channel`;

and the summaries over the members of every gridded field and of those diagnostics:
``NAME_mean``, ``NAME_std`` (the spread) and ``NAME_quantile`` on a ``quantile`` dimension
(``QUANTILES``). :func:`collect` writes it all to ``ensemble.nc`` in the ensemble's folder;
it never replaces a collection of this ensemble with one that lacks some of its members
(unless told to).
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tomllib
import warnings
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import xarray as xr
from filelock import FileLock, Timeout

from floedem.config import section_models
from floedem.ensemble.definition import MANIFEST, MEMBER_CONFIG, MEMBER_OUTPUT, read_manifest
from floedem.ensemble.members import is_finished, read_result
from floedem.errors import InputError

COLLECTED = "ensemble.nc"
"""The collected dataset's file name in the ensemble's folder."""
QUANTILES = (0.05, 0.25, 0.5, 0.75, 0.95)
EXTENT_CONCENTRATION = 0.15
"""A particle counts towards the ice extent at this concentration or more (the usual 15%)."""
DROPPED = ("wall_segments", "open_boundaries")
"""Member variables not carried into the ensemble (the geometry, the same for every member)."""
GRID_PREFIX = "grid_"
GRID_DIMS = {"x": "grid_x", "y": "grid_y"}
"""The gridded output's dimensions in the ensemble (the particles have their own x, y)."""


class CollectionWarning(UserWarning):
    """Something the collection left out that the members' configurations ask for."""


TIME_SERIES = ("mean_thickness", "max_thickness", "ice_area", "ice_extent")
CHANNEL_DIAGNOSTICS = ("front_bell_time", "front_boom_time", "jam_thickness")


def coordinate_name(key: str) -> str:
    """The coordinate a varied configuration key becomes (dots to underscores)."""
    return key.replace(".", "_")


def _key_attributes(key: str, scenario: str) -> dict:
    section, name = key.split(".")[:2]
    attrs = {"config_key": key}
    model = section_models(scenario).get(section)
    if model is not None and name in model.model_fields:
        attrs["long_name"] = model.model_fields[name].description or key
    return attrs


def grid_path(folder: Path) -> Path:
    """A member's gridded output (``member_grid.nc``), as ``floedem run`` names it."""
    return folder / (Path(MEMBER_OUTPUT).stem + "_grid.nc")


def asks_for_grid(folder: Path, fallback: dict) -> bool:
    """Whether the member in ``folder`` writes gridded output: ``output.grid_spacing`` of its
    ``config.toml`` (of ``fallback``, the definition's base, where that cannot be read)."""
    try:
        data = tomllib.loads((folder / MEMBER_CONFIG).read_text())
    except (OSError, tomllib.TOMLDecodeError):
        data = fallback
    return data.get("output", {}).get("grid_spacing") is not None


def _grid_of(folder: Path) -> xr.Dataset | None:
    """A member's gridded output, every variable ``grid_NAME`` on ``grid_y``, ``grid_x``
    (its lon/lat coordinates and grid mapping too, and the attributes that name them)."""
    path = grid_path(folder)
    if not path.exists():
        return None
    grid = xr.open_dataset(path, chunks={}).reset_coords()
    names = {str(n): GRID_PREFIX + str(n) for n in grid.data_vars}
    grid = grid.rename({**names, **{k: v for k, v in GRID_DIMS.items() if k in grid.dims}})
    for variable in grid.variables.values():
        variable.encoding.pop("coordinates", None)  # written again from the coordinates
        mapping = variable.attrs.get("grid_mapping")
        if mapping in names:
            variable.attrs["grid_mapping"] = names[mapping]
    return grid.set_coords([GRID_PREFIX + c for c in ("lon", "lat") if c in names])


def member_diagnostics(ds: xr.Dataset) -> xr.Dataset:
    """The time series and final values of one member's output (lazily where it is lazy)."""
    disk = 0.25 * math.pi * ds.diameter**2
    out = xr.Dataset(
        {
            "mean_thickness": ds.thickness.mean("particle"),
            "max_thickness": ds.thickness.max("particle"),
            "ice_area": (ds.concentration * disk).sum("particle"),
            "ice_extent": disk.where(ds.concentration >= EXTENT_CONCENTRATION).sum("particle"),
        }
    )
    units = {"mean_thickness": "m", "max_thickness": "m", "ice_area": "m2", "ice_extent": "m2"}
    for name, unit in units.items():
        out[name].attrs["units"] = unit
        out[f"final_{name}"] = out[name].isel(time=-1, drop=True)
        out[f"final_{name}"].attrs = {"units": unit, "long_name": f"{name} at the last output"}
    from floedem.analysis import channel

    if channel.is_channel(ds):
        bell, boom = channel.front_times(ds)
        out["front_bell_time"] = xr.DataArray(
            bell, attrs={"units": "d", "long_name": "front leaves the bell mouth"}
        )
        out["front_boom_time"] = xr.DataArray(
            boom, attrs={"units": "d", "long_name": "front reaches the boom"}
        )
        out["jam_thickness"] = xr.DataArray(
            channel.jam_thickness(ds),
            attrs={"units": "m", "long_name": "largest thickness of the along-channel profile"},
        )
    return out


def _open_member(folder: Path) -> xr.Dataset:
    ds = xr.open_dataset(folder / MEMBER_OUTPUT, chunks={})
    ds = ds.reset_coords().drop_vars([n for n in DROPPED if n in ds.variables])
    ds = ds.merge(member_diagnostics(ds))
    grid = _grid_of(folder)
    if grid is not None:
        ds = ds.merge(grid, join="override", compat="override")
    return ds


def _grid_mappings(ds: xr.Dataset) -> list[str]:
    """The grid-mapping variables (``crs``, ``grid_crs``): the same for every member, so not
    put along ``member``."""
    named = {v.attrs.get("grid_mapping") for v in ds.variables.values()}
    return sorted(str(n) for n in ds.data_vars if n in named and not ds[n].dims)


def open_ensemble(folder: str | Path) -> xr.Dataset:
    """The finished members of the ensemble in ``folder``, lazily, along ``member``.

    Members whose configuration asks for a grid that is missing are named in the attribute
    ``members_without_grid`` and a :class:`CollectionWarning`."""
    folder = Path(folder)
    manifest = read_manifest(folder)
    if manifest is None:
        raise InputError(f"{folder}: not an ensemble folder (it has no {MANIFEST})")
    definition = manifest["definition"]
    scenario = definition["base"]["run"]["scenario"]
    names, parts, failed, without_grid = [], [], {}, []
    for entry in definition["members"]:
        member_folder = folder / entry["name"]
        if is_finished(member_folder):
            names.append(entry["name"])
            parts.append(_open_member(member_folder))
            if not grid_path(member_folder).exists() and asks_for_grid(
                member_folder, definition["base"]
            ):
                without_grid.append(entry["name"])
        else:
            result = read_result(member_folder) or {}
            failed[entry["name"]] = result.get("error", result.get("status", "not run yet"))
    if not parts:
        raise InputError(f"{folder}: no member has finished yet; nothing to collect")
    if without_grid:
        warnings.warn(
            CollectionWarning(
                f"{folder}: {len(without_grid)} of {len(names)} finished members have no gridded "
                f"output although their configuration sets output.grid_spacing (missing: "
                f"{', '.join(str(grid_path(folder / n)) for n in without_grid)}); their grid_ "
                "fields are left out of the collection (NaN), and the attribute "
                "members_without_grid names them"
            ),
            stacklevel=2,
        )
    mappings = {n: parts[0][n] for n in _grid_mappings(parts[0])}
    ds = xr.concat(
        [
            p.drop_vars(list(mappings), errors="ignore").expand_dims(member=[n])
            for p, n in zip(parts, names, strict=True)
        ],
        dim="member",
        join="outer",
        data_vars="all",
        coords="minimal",
        compat="override",
        combine_attrs="override",
    )
    ds = ds.assign(mappings)
    values = {e["name"]: e["values"] for e in definition["members"]}
    for key in definition["parameters"]:
        column = [values[n].get(key) for n in names]
        ds = ds.assign_coords({coordinate_name(key): ("member", _array(column))})
        ds[coordinate_name(key)].attrs = _key_attributes(key, scenario)
    ds.attrs = {
        "title": "floedem ensemble",
        "Conventions": "CF-1.10",
        "ensemble_id": manifest["ensemble_id"],
        "scenario": scenario,
        "parameters": json.dumps(definition["parameters"]),
        "members": len(definition["members"]),
        "members_collected": len(names),
        "members_missing": json.dumps(failed),
        "members_without_grid": json.dumps(without_grid),
        "floedem_version": manifest.get("floedem_version", ""),
    }
    return ds


def _array(column: list) -> np.ndarray:
    if all(isinstance(v, bool) for v in column):
        return np.array(column, dtype=bool)
    if all(isinstance(v, int | float) and not isinstance(v, bool) for v in column):
        return np.array(column, dtype=float if any(isinstance(v, float) for v in column) else int)
    return np.array([str(v) for v in column])


def summarise(ds: xr.Dataset, quantiles: tuple[float, ...] = QUANTILES) -> xr.Dataset:
    """``ds`` with the mean, spread and quantiles over ``member`` of its gridded fields and
    diagnostics (the particle variables are not summarised: particle k is no same ice across
    members)."""
    names = [
        str(n)
        for n, v in ds.data_vars.items()
        if "member" in v.dims
        and ((str(n).startswith(GRID_PREFIX) and set(GRID_DIMS.values()) <= set(v.dims))
             or str(n) in TIME_SERIES or str(n).startswith("final_")
             or str(n) in CHANNEL_DIAGNOSTICS)
        and np.issubdtype(v.dtype, np.number)
    ]  # fmt: skip
    out = ds.copy()
    for name in names:
        values = ds[name].chunk({"member": -1}) if ds[name].chunks else ds[name]
        attrs = dict(ds[name].attrs)
        out[f"{name}_mean"] = values.mean("member")
        out[f"{name}_std"] = values.std("member")
        out[f"{name}_quantile"] = values.quantile(list(quantiles), dim="member")
        for suffix, what in (
            ("mean", "mean"),
            ("std", "standard deviation"),
            ("quantile", "quantiles"),
        ):
            out[f"{name}_{suffix}"].attrs = {**attrs, "ensemble_statistic": what}
    return out


@contextlib.contextmanager
def _nan_statistics() -> Iterator[None]:
    """Quiet numpy's warnings about statistics of cells without ice in some members (or
    diagnostics that are NaN, such as a front that has not left yet): NaN is their value."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", "invalid value encountered", RuntimeWarning)
        warnings.filterwarnings("ignore", "All-NaN slice encountered", RuntimeWarning)
        warnings.filterwarnings("ignore", "Mean of empty slice", RuntimeWarning)
        warnings.filterwarnings("ignore", "Degrees of freedom <= 0", RuntimeWarning)
        yield


def _check_replace(path: Path, ds: xr.Dataset, folder: Path) -> None:
    """Refuse to replace ``path`` unless it is this ensemble's collection and ``ds`` holds
    every member it holds (a collection is never replaced by one with fewer members)."""
    try:
        with xr.open_dataset(path) as old:
            own = old.attrs.get("ensemble_id") == ds.attrs["ensemble_id"]
            held = [str(m) for m in old["member"].values] if "member" in old.variables else []
    except (OSError, ValueError):
        own, held = False, []
    if not own:
        raise InputError(
            f"{path}: exists and is not this ensemble's collection; give another --out or "
            "--overwrite"
        )
    now = {str(m) for m in ds["member"].values}
    lost = [m for m in held if m not in now]
    if lost:
        raise InputError(
            f"{path}: holds {len(held)} members of this ensemble, and the members finished now "
            f"are {len(now)}: {', '.join(lost)} would be lost (not finished now: "
            f"{ds.attrs['members_missing']}); the collection is left as it is. "
            f"`floedem ensemble-collect {folder} --overwrite` replaces it anyway, "
            "`--out OTHER.nc` writes the smaller collection beside it"
        )


def collect(folder: str | Path, out: str | Path | None = None, overwrite: bool = False) -> Path:
    """Write the ensemble's dataset with its summaries (default ``FOLDER/ensemble.nc``).

    A file that exists already is replaced only if it is this ensemble's own collection and the
    new one holds all of its members (a collection is never replaced by a smaller one: a
    member's files lost, or a command on an older copy), or with ``overwrite``. One collection
    of a file at a time (``FILE.lock`` beside it). Returns its path."""
    import dask

    folder = Path(folder)
    path = Path(out) if out is not None else folder / COLLECTED
    with _nan_statistics():
        ds = summarise(open_ensemble(folder))
    real = path.resolve()
    lock = FileLock(real.with_name(real.name + ".lock"), timeout=0)
    try:
        lock.acquire()
    except Timeout:
        ds.close()
        raise InputError(
            f"{path}: another collection is being written to it now; wait for it to end"
        ) from None
    tmp = real.with_name(f"{real.name}.{os.getpid()}.tmp")
    try:
        if path.exists() and not overwrite:
            _check_replace(path, ds, folder)
        with dask.config.set(scheduler="threads"), _nan_statistics():
            ds.to_netcdf(tmp)
        ds.close()
        os.replace(tmp, real)
    except BaseException:
        ds.close()
        tmp.unlink(missing_ok=True)
        raise
    finally:
        lock.release()
    return path

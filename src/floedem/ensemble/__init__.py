"""Ensembles and calibration on Dask distributed.

- :func:`define` / :func:`from_configs`: the members of an ensemble (``floedem ensemble``'s
  ``--vary``, ``--sample``, ``--members``; or a list of configurations), every one validated
  before anything runs (:mod:`floedem.ensemble.definition`);
- :func:`run`: run them on a Dask cluster (a notebook's :class:`distributed.Client`, a
  scheduler's address, or a local cluster), each an ordinary run in ``FOLDER/member-XXX/``
  (:mod:`floedem.ensemble.members`, :mod:`floedem.ensemble.cluster`), and return the
  collected dataset (:mod:`floedem.ensemble.collection`);
- :func:`collect`, :func:`open_ensemble`: the members along a ``member`` dimension, with
  summaries;
- :func:`calibrate`: fit configuration keys to observed drift, each evaluation an ensemble
  member (:mod:`floedem.ensemble.calibration`).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from floedem.ensemble.definition import Ensemble, define, from_configs

if TYPE_CHECKING:
    import xarray as xr

    from floedem.config import Config


def run(
    configs: Ensemble | Sequence[Config | dict | str | Path],
    client=None,
    out: str | Path = "ensemble",
    scheduler: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
    progress: bool = True,
    clear_overlaps: bool = False,
) -> xr.Dataset:
    """Run an ensemble and return its dataset (lazy, along ``member``, with summaries).

    ``configs``: an :class:`Ensemble` from :func:`define`, or configurations (Config objects,
    dicts, TOML files), each run as a member in ``OUT/member-XXX/``; ``client``: a
    :class:`distributed.Client` to run on (e.g. a notebook's); else ``scheduler`` (an address)
    or a local cluster of ``workers`` processes. Rerunning the same call resumes it: finished
    members are kept, interrupted ones go on from their checkpoints. ``progress``: a progress
    display per member (rich, in a terminal or a notebook). Members that failed are listed in
    the dataset's ``members_missing`` attribute (a :class:`floedem.errors.InputError` if none
    finished). ``clear_overlaps``: for a list of configurations, each member pushes ice that
    starts overlapping clear instead of being refused (an :class:`Ensemble` says it itself:
    :func:`define`'s ``clear_overlaps``).
    """
    import xarray as xr

    from floedem.ensemble.driver import execute
    from floedem.errors import InputError

    if isinstance(configs, Ensemble):
        ensemble = configs
    else:
        ensemble = from_configs(configs, out, clear_overlaps)
    if progress:
        from floedem.ensemble.display import MemberProgress

        with MemberProgress(ensemble) as display:
            outcome = execute(
                ensemble, client, scheduler, workers, threads, display.start, display.update
            )
    else:
        outcome = execute(ensemble, client, scheduler, workers, threads)
    if outcome.collected is None:
        failed = "; ".join(f"{k}: {v}" for k, v in outcome.failed.items())
        raise InputError(f"{ensemble.folder}: no member finished ({failed})")
    return xr.open_dataset(outcome.collected, chunks={})


def collect(folder: str | Path, out: str | Path | None = None, overwrite: bool = False) -> Path:
    """Write the ensemble's dataset (``FOLDER/ensemble.nc``); :mod:`floedem.ensemble.collection`."""
    from floedem.ensemble.collection import collect as _collect

    return _collect(folder, out, overwrite)


def open_ensemble(folder: str | Path) -> xr.Dataset:
    """The finished members of an ensemble, lazily, along ``member`` (no summaries)."""
    from floedem.ensemble.collection import open_ensemble as _open

    return _open(folder)


def calibrate(*args, **kwargs):
    """Fit configuration keys to observed drift: :func:`floedem.ensemble.calibration.calibrate`."""
    from floedem.ensemble.calibration import calibrate as _calibrate

    return _calibrate(*args, **kwargs)


__all__ = ["Ensemble", "calibrate", "collect", "define", "from_configs", "open_ensemble", "run"]

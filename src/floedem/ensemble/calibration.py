"""Calibration: configuration keys fitted to observed drift, each evaluation an ensemble member.

Observations are buoy tracks (:func:`read_observations`): a CSV or NetCDF table with a
buoy ``id``, a ``time`` and a position, ``x``/``y`` in the model plane (m) or ``lon``/``lat``
(degrees, put on the plane with the scenario's map projection). Times are seconds since the
model's start, or dates (read against the run's time origin).

Each buoy is followed by one particle: the particle nearest the buoy's first position at the
buoy's first observation time in the run with the start values (kept for every later
evaluation). The misfit is the vector of the particles' position errors at every observation
time (x and y, m), the particle's track interpolated linearly in time between the output's
snapshots (so give snapshots at least as often as the observations).

:func:`calibrate` minimises it with :func:`scipy.optimize.least_squares` (trust-region
reflective, within the keys' allowed ranges), in units of the start values. The Jacobian is a
forward difference whose evaluations (one member per key) run at once on the Dask cluster.
The uncertainty of the best values is the linearised one, ``s^2 (J^T J)^-1`` with ``s^2`` the
residual variance. Every evaluation is an ordinary run in ``OUT/evaluations/eval-HASH/``
(named by its values, so a rerun of the same calibration reuses the finished ones); the
results go to ``OUT/calibration.json``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from floedem.config import Config, ConfigError, load_config, section_models, toml_string
from floedem.ensemble.definition import (
    MEMBER_OUTPUT,
    Ensemble,
    Member,
    _target_source,
    _value_text,
    check_keys,
    definition_of,
    write_member_configs,
)
from floedem.ensemble.members import FINISHED
from floedem.errors import InputError

RESULT = "calibration.json"
CALIBRATION_MANIFEST = "calibration-manifest.json"
EVALUATIONS = "evaluations"
JACOBIAN_STEP = 0.01
"""Forward-difference step of the Jacobian, relative to the start value."""
TOLERANCE = 1e-4
"""Relative tolerance of least_squares on the cost, the step and the gradient (in units of the
start values: far below the uncertainty of any fit to real drift)."""
MAX_EVALUATIONS = 60
"""Default budget of misfit evaluations (members) of a calibration."""
ID_NAMES = ("id", "buoy", "buoy_id", "trajectory", "drifter")
TIME_NAMES = ("time", "t")
XY_NAMES = (("x", "y"),)
LONLAT_NAMES = (("lon", "lat"), ("longitude", "latitude"))


@dataclass(frozen=True)
class Observations:
    """Buoy positions: ``ids`` (one per row), ``time`` (s since the model's start), and
    ``x``, ``y`` in the model plane (m)."""

    ids: np.ndarray
    time: np.ndarray
    x: np.ndarray
    y: np.ndarray
    source: str = ""

    def buoys(self) -> list[str]:
        """The buoys, in the order of their first row."""
        return list(dict.fromkeys(self.ids.tolist()))

    def track(self, buoy: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A buoy's times and positions, in time order."""
        rows = np.flatnonzero(self.ids == buoy)
        rows = rows[np.argsort(self.time[rows], kind="stable")]
        return self.time[rows], self.x[rows], self.y[rows]

    def digest(self) -> str:
        """A hash of the observations (the calibration's manifest records it)."""
        h = hashlib.sha256()
        for a in (self.ids.astype(str), self.time, self.x, self.y):
            h.update(np.ascontiguousarray(a).tobytes())
        return h.hexdigest()[:16]


def _table(path: Path) -> dict[str, np.ndarray]:
    """The columns of a CSV or NetCDF table, by lower-case name."""
    if not path.exists():
        raise InputError(f"--observations {path}: no such file")
    if path.suffix.lower() in (".nc", ".nc4", ".cdf"):
        import xarray as xr

        try:
            with xr.open_dataset(path, decode_times=True) as ds:
                return {
                    str(k).lower(): np.asarray(v.values).ravel() for k, v in ds.variables.items()
                }
        except (OSError, ValueError, RuntimeError, KeyError) as exc:
            first = str(exc).split(". ")[0].strip() or type(exc).__name__
            raise InputError(
                f"--observations {path}: cannot be read as NetCDF ({first}); give a NetCDF "
                "file, or a CSV file named .csv"
            ) from None
    import pandas as pd

    try:
        frame = pd.read_csv(path, skipinitialspace=True)
    except (ValueError, OSError) as exc:
        raise InputError(f"--observations {path}: cannot be read as CSV ({exc})") from None
    return {str(k).strip().lower(): frame[k].to_numpy() for k in frame.columns}


def _row(k: int) -> str:
    """Row ``k`` (from 0) of a table, as a message names it (from 1, after a CSV's header)."""
    return f"row {k + 1} (after the header)"


def _floats(values: np.ndarray, column: str, path: Path) -> np.ndarray:
    """A column as floats; a cell that is not a number is named (row, column, value). Empty
    cells become NaN (refused later as rows with no finite position)."""
    if np.issubdtype(values.dtype, np.number):
        return values.astype(float)
    out = np.full(values.shape, np.nan)
    for k, value in enumerate(values):
        if value is None or (isinstance(value, float) and math.isnan(value)):
            continue
        try:
            out[k] = float(value)
        except (TypeError, ValueError):
            raise InputError(
                f"--observations {path}: {_row(k)}, column {column!r}: {value!r} is not a number"
            ) from None
    return out


def _column(table: dict, names: Sequence[str]) -> np.ndarray | None:
    for name in names:
        if name in table:
            return table[name]
    return None


def _seconds(values: np.ndarray, origin: str, path: Path, column: str = "time") -> np.ndarray:
    """Times as seconds since ``origin``: numbers are seconds already, else dates; a cell that
    is neither is named (row, column, value)."""
    if np.issubdtype(values.dtype, np.number):
        return values.astype(float)
    if not np.issubdtype(values.dtype, np.datetime64):
        try:
            return _floats(values, column, path)
        except InputError:
            pass  # dates, then
    try:
        stamps = np.array(values, dtype="datetime64[ns]")
    except (ValueError, TypeError):
        for k, value in enumerate(values):
            try:
                np.datetime64(value, "ns")
            except (ValueError, TypeError):
                raise InputError(
                    f"--observations {path}: {_row(k)}, column {column!r}: {value!r} is neither "
                    "seconds since the model's start nor a date (e.g. 2026-01-10T06:00); the "
                    "column holds one or the other"
                ) from None
        raise InputError(
            f"--observations {path}: column {column!r}: neither seconds since the model's start "
            f"nor dates (e.g. 2026-01-10T06:00); got {values[0]!r}"
        ) from None
    return (stamps - np.datetime64(origin, "ns")) / np.timedelta64(1, "s")


def read_observations(path: str | Path, config: Config) -> Observations:
    """Buoy tracks from a CSV or NetCDF table (module docstring), on ``config``'s plane."""
    from floedem.timeaxis import run_origin

    path = Path(path)
    table = _table(path)
    ids = _column(table, ID_NAMES)
    time_name = next((name for name in TIME_NAMES if name in table), "time")
    times = _column(table, TIME_NAMES)
    missing = [what for what, col in (("id", ids), ("time", times)) if col is None]
    pair = next(
        (
            (_floats(table[a], a, path), _floats(table[b], b, path))
            for a, b in XY_NAMES
            if a in table and b in table
        ),
        None,
    )
    lonlat = None
    if pair is None:
        lonlat = next(
            (
                (_floats(table[a], a, path), _floats(table[b], b, path))
                for a, b in LONLAT_NAMES
                if a in table and b in table
            ),
            None,
        )
    if pair is None and lonlat is None:
        missing.append("x and y, or lon and lat")
    if missing:
        raise InputError(
            f"--observations {path}: lacks {', '.join(missing)} (it has {', '.join(sorted(table))})"
        )
    case = config.build()
    origin, _ = run_origin(case.metadata, case.model.forcing)
    if pair is None:
        projection = getattr(case.model, "projection", None)
        if projection is None:
            raise InputError(
                f"--observations {path}: positions in lon/lat, but the {config.run.scenario} "
                "scenario has no map projection; give x and y in the model plane (m)"
            )
        pair = projection.to_plane(lonlat[0], lonlat[1])
    x, y = (np.asarray(a, dtype=float) for a in pair)
    seconds = _seconds(np.asarray(times), origin, path, time_name)
    bad = ~(np.isfinite(x) & np.isfinite(y) & np.isfinite(seconds))
    if bad.any():
        raise InputError(
            f"--observations {path}: row {int(np.flatnonzero(bad)[0]) + 1} has no finite time "
            "or position"
        )
    end = config.time.days * 86400.0
    if seconds.min() < 0 or seconds.max() > end * (1 + 1e-12):
        raise InputError(
            f"--observations {path}: times from {seconds.min():g} s to {seconds.max():g} s; the "
            f"run covers 0 to {end:g} s (time.days = {config.time.days:g})"
        )
    return Observations(np.asarray(ids).astype(str), seconds, x, y, str(path))


def particle_track(ds, particle: int, times: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Particle ``particle``'s x, y at ``times`` (s), linear in time between snapshots; a
    particle that left the model stays where it was last seen."""
    from floedem.timeaxis import elapsed_seconds

    t = elapsed_seconds(ds)
    out = []
    for name in ("x", "y"):
        values = np.asarray(ds[name].values[:, particle], dtype=float)
        ok = np.isfinite(values)
        out.append(np.interp(times, t[ok], values[ok]))
    return out[0], out[1]


def pick_particles(ds, observations: Observations) -> dict[str, int]:
    """For each buoy, the particle nearest its first position at its first time."""
    picks = {}
    for buoy in observations.buoys():
        t, x, y = observations.track(buoy)
        px = np.array([particle_track(ds, k, t[:1])[0][0] for k in range(ds.sizes["particle"])])
        py = np.array([particle_track(ds, k, t[:1])[1][0] for k in range(ds.sizes["particle"])])
        picks[buoy] = int(np.nanargmin(np.hypot(px - x[0], py - y[0])))
    return picks


def residuals(ds, observations: Observations, picks: dict[str, int]) -> np.ndarray:
    """Position errors (m), model minus observed, x then y, for every observation."""
    parts = []
    for buoy in observations.buoys():
        t, x, y = observations.track(buoy)
        mx, my = particle_track(ds, picks[buoy], t)
        parts += [mx - x, my - y]
    return np.concatenate(parts)


def key_bounds(key: str, scenario: str) -> tuple[float, float]:
    """The range a configuration key allows (from its settings' ge/gt/le/lt)."""
    section, name = key.split(".")[:2]
    info = section_models(scenario)[section].model_fields[name]
    low, high = -math.inf, math.inf
    for rule in info.metadata:
        for attr, is_low in (("ge", True), ("gt", True), ("le", False), ("lt", False)):
            value = getattr(rule, attr, None)
            if value is None:
                continue
            if is_low:
                low = max(
                    low, float(value) + (abs(float(value)) * 1e-9 + 1e-300 if attr == "gt" else 0.0)
                )
            else:
                high = min(high, float(value))
    return low, high


@dataclass
class CalibrationResult:
    """Best values, their standard errors and correlation, and the misfit's history."""

    keys: list[str]
    start: dict[str, float]
    best: dict[str, float]
    standard_error: dict[str, float]
    correlation: list[list[float]]
    rms_misfit: float
    """RMS distance (m) between the particles and the buoys at the best values."""
    iterations: list[dict] = field(default_factory=list)
    """Per iteration of the optimiser (each Jacobian): values and RMS misfit (m)."""
    evaluations: list[dict] = field(default_factory=list)
    """Every member run: values, RMS misfit (m), its folder."""
    picks: dict[str, int] = field(default_factory=dict)
    message: str = ""
    observations: int = 0

    def as_dict(self) -> dict:
        """The result as plain data (what ``calibration.json`` holds)."""
        return {
            "keys": self.keys,
            "start": self.start,
            "best": self.best,
            "standard_error": self.standard_error,
            "correlation": self.correlation,
            "rms_misfit_m": self.rms_misfit,
            "iterations": self.iterations,
            "evaluations": self.evaluations,
            "particles": self.picks,
            "observations": self.observations,
            "message": self.message,
        }


def _evaluation_name(values: dict) -> str:
    text = json.dumps({k: float(v) for k, v in sorted(values.items())}, sort_keys=True)
    return "eval-" + hashlib.sha256(text.encode()).hexdigest()[:12]


class _Evaluator:
    """Runs members for parameter vectors (in units of the start values), on the cluster."""

    def __init__(self, source, settings, keys, start, folder: Path, cluster, manifest, command):
        self.source, self.settings, self.keys, self.start = source, list(settings), keys, start
        self.folder, self.cluster, self.manifest, self.command = folder, cluster, manifest, command
        self.cache: dict[tuple, np.ndarray] = {}
        self.log: list[dict] = []
        self.picks: dict[str, int] | None = None
        self.observations: Observations | None = None

    def values(self, x: np.ndarray) -> dict[str, float]:
        return {
            k: float(f"{s * xi:.15g}") for k, s, xi in zip(self.keys, self.start, x, strict=True)
        }

    def _member(self, values: dict) -> Member:
        name = _evaluation_name(values)
        path = (self.folder / EVALUATIONS / name / MEMBER_OUTPUT).resolve()
        overrides = [
            *self.settings,
            *(f"{k}={_value_text(v)}" for k, v in values.items()),
            f"output.path={toml_string(path)}",
            'output.checkpoint_path="none"',
            "output.overwrite=false",
        ]
        return Member(name, values, load_config(self.source, overrides))

    def run(self, xs: Sequence[np.ndarray]) -> list[np.ndarray]:
        """The residual vectors at ``xs`` (members run at once; known ones from the cache)."""
        import xarray as xr

        from floedem.ensemble.cluster import run_members

        todo = {}
        for x in xs:
            key = tuple(np.round(x, 15))
            if key not in self.cache and key not in todo:
                todo[key] = self._member(self.values(np.array(key)))
        if todo:
            batch = Ensemble(
                self.folder / EVALUATIONS, tuple(todo.values()), tuple(self.keys), {}, self.command
            )
            write_member_configs(batch)
            results = run_members(batch, list(todo.values()), self.cluster, self.manifest)
            for key, member in todo.items():
                result = results[member.name]
                if result.get("status") != FINISHED:
                    raise InputError(
                        f"calibration: the evaluation at {member.values} failed "
                        f"({result.get('error', result.get('status'))}); see {member.folder}"
                    )
                with xr.open_dataset(member.folder / MEMBER_OUTPUT) as ds:
                    if self.picks is None:
                        self.picks = pick_particles(ds, self.observations)
                    r = residuals(ds, self.observations, self.picks)
                self.cache[key] = r
                self.log.append(
                    {
                        "values": member.values,
                        "rms_misfit_m": rms(r),
                        "folder": str(member.folder),
                    }
                )
        return [self.cache[tuple(np.round(x, 15))] for x in xs]


def rms(r: np.ndarray) -> float:
    """RMS distance (m) of x, y residuals (pairs of components)."""
    return float(math.sqrt(2.0 * np.mean(r**2)))


def _check_definition(folder: Path, definition: dict) -> None:
    path = folder / CALIBRATION_MANIFEST
    if path.exists():
        old = json.loads(path.read_text())
        if old != definition:
            changed = [
                k for k in sorted(set(old) | set(definition)) if old.get(k) != definition.get(k)
            ]
            raise ConfigError(
                [f"{folder}: holds another calibration (its {CALIBRATION_MANIFEST} differs in "
                 f"{', '.join(changed)}); write it to a new folder with --out"]
            )  # fmt: skip
        return
    if folder.exists() and any(p.name != EVALUATIONS for p in folder.iterdir()):
        raise ConfigError(
            [
                f"--out {folder}: the folder holds other files; a calibration is written to a "
                "new or empty folder"
            ]
        )
    folder.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(definition, indent=1))


@dataclass(frozen=True)
class CalibrationPlan:
    """A calibration's inputs, checked: the base configuration, the keys and their start values,
    and the observations on the model's plane."""

    source: str | Path | dict
    base: Config
    keys: list[str]
    start: list[float]
    observations: Observations


def check_calibration(
    target: str | Path | dict,
    observations: str | Path,
    keys: Sequence[str],
    settings: Sequence[str] = (),
) -> CalibrationPlan:
    """Check a calibration's inputs before anything runs (``floedem calibrate --dry-run`` stops
    here): the configuration, the keys to fit (numbers, not 0) and the observations (readable,
    within the run). Raises :class:`ConfigError` or :class:`InputError` naming the problem."""
    source = _target_source(target)
    base = load_config(source, list(settings))
    keys = list(dict.fromkeys(keys))
    if not keys:
        raise ConfigError(["--fit: name at least one configuration key to fit"])
    problems = [p.replace("--vary", "--fit") for p in check_keys(base.run.scenario, keys)]
    if problems:
        raise ConfigError(problems)
    flat = {
        f"{s}.{k}": v
        for s, vals in base.as_dict().items()
        if isinstance(vals, dict)
        for k, v in vals.items()
    }
    start = []
    for key in keys:
        value = flat.get(key)
        if isinstance(value, bool) or not isinstance(value, int | float):
            problems.append(
                f"--fit {key}: its value {value!r} is not a number; only numbers are fitted"
            )
        elif value == 0:
            problems.append(f"--fit {key}: its start value is 0; give one with --set {key}=VALUE")
        else:
            start.append(float(value))
    if base.output.interval_hours * 3600.0 <= 0:
        problems.append("output.interval_hours must be > 0")
    if problems:
        raise ConfigError(problems)
    obs = read_observations(observations, base)
    return CalibrationPlan(source, base, keys, start, obs)


def calibrate(
    target: str | Path | dict,
    observations: str | Path,
    keys: Sequence[str],
    out: str | Path,
    settings: Sequence[str] = (),
    client=None,
    scheduler: str | None = None,
    workers: int | None = None,
    threads: int | None = None,
    max_evaluations: int = MAX_EVALUATIONS,
    on_iteration: Callable[[dict], None] | None = None,
    command: str = "",
) -> CalibrationResult:
    """Fit ``keys`` of the configuration ``target`` (with ``settings`` overrides) to the buoy
    tracks in ``observations``; see the module docstring. Start values are the configuration's.
    ``on_iteration`` is called with each iteration's record (values, RMS misfit)."""
    from floedem.ensemble.cluster import check_scheduler, open_client
    from floedem.ensemble.driver import folder_lock

    folder = Path(out)
    plan = check_calibration(target, observations, keys, settings)
    source, base, keys, start = plan.source, plan.base, plan.keys, plan.start
    obs = plan.observations
    bounds = [key_bounds(k, base.run.scenario) for k in keys]
    scaled = [
        (lo / s, hi / s) if s > 0 else (hi / s, lo / s)
        for (lo, hi), s in zip(bounds, start, strict=True)
    ]
    lower = np.array([lo for lo, _ in scaled])
    upper = np.array([hi for _, hi in scaled])
    definition = {
        "base": definition_of(base),
        "fit": keys,
        "settings": list(settings),
        "observations": obs.digest(),
    }
    if client is None and scheduler is not None:
        check_scheduler(scheduler)  # a wrong address before anything is written
    folder.parent.mkdir(parents=True, exist_ok=True)
    with folder_lock(folder):
        _check_definition(folder, definition)
        with open_client(client, scheduler, workers, threads) as cluster:
            fit, best_r, evaluator, iterations = _fit(
                source, settings, keys, start, folder, cluster, obs, definition, lower, upper,
                max_evaluations, on_iteration, command,
            )  # fmt: skip
    dof = max(1, best_r.size - len(keys))
    s2 = float(np.sum(best_r**2)) / dof
    jtj = fit.jac.T @ fit.jac
    try:
        cov = s2 * np.linalg.inv(jtj)
    except np.linalg.LinAlgError:
        cov = np.full((len(keys), len(keys)), np.nan)
    sd = np.sqrt(np.abs(np.diag(cov)))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    result = CalibrationResult(
        keys=keys,
        start=dict(zip(keys, start, strict=True)),
        best=evaluator.values(fit.x),
        standard_error={k: float(abs(s) * e) for k, s, e in zip(keys, start, sd, strict=True)},
        correlation=np.round(corr, 6).tolist(),
        rms_misfit=rms(best_r),
        iterations=iterations,
        evaluations=evaluator.log,
        picks=evaluator.picks or {},
        message=str(fit.message),
        observations=int(obs.time.size),
    )
    tmp = folder / (RESULT + ".tmp")
    tmp.write_text(json.dumps(result.as_dict(), indent=1))
    os.replace(tmp, folder / RESULT)
    return result


def _fit(
    source, settings, keys, start, folder, cluster, obs, definition, lower, upper,
    max_evaluations, on_iteration, command,
):  # fmt: skip
    """least_squares over the members; the fit, the best residuals, the evaluator, iterations."""
    from scipy.optimize import least_squares

    manifest = {"ensemble_id": obs.digest() + definition_hash_short(definition)}
    evaluator = _Evaluator(source, settings, keys, start, folder, cluster, manifest, command)
    evaluator.observations = obs
    iterations: list[dict] = []

    def fun(x: np.ndarray) -> np.ndarray:
        return evaluator.run([x])[0]

    def jac(x: np.ndarray) -> np.ndarray:
        steps = [x.copy() for _ in keys]
        for j, s in enumerate(steps):
            s[j] += JACOBIAN_STEP if x[j] + JACOBIAN_STEP <= upper[j] else -JACOBIAN_STEP
        centre, *shifted = evaluator.run([x, *steps])
        record = {
            "iteration": len(iterations),
            "values": evaluator.values(x),
            "rms_misfit_m": rms(centre),
        }
        iterations.append(record)
        if on_iteration is not None:
            on_iteration(record)
        return np.column_stack(
            [
                (r - centre) / (s[j] - x[j])
                for j, (r, s) in enumerate(zip(shifted, steps, strict=True))
            ]
        )

    x0 = np.ones(len(keys))
    fit = least_squares(
        fun, x0, jac=jac, bounds=(lower, upper), method="trf", x_scale=1.0,
        ftol=TOLERANCE, xtol=TOLERANCE, gtol=TOLERANCE, max_nfev=max_evaluations,
    )  # fmt: skip
    best_r = evaluator.run([fit.x])[0]
    record = {
        "iteration": len(iterations),
        "values": evaluator.values(fit.x),
        "rms_misfit_m": rms(best_r),
    }
    iterations.append(record)
    if on_iteration is not None:
        on_iteration(record)
    return fit, best_r, evaluator, iterations


def definition_hash_short(definition: dict) -> str:
    """A short hash of a calibration's definition."""
    return hashlib.sha256(json.dumps(definition, sort_keys=True).encode()).hexdigest()[:16]

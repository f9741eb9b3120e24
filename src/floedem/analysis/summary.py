"""What a run did, read back from its NetCDF output: the lines of ``floedem info``.

Units: s, kg, m. Every figure is computed from the file itself (its variables and the
attributes the writer stores), so it describes the run that wrote it.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np
import xarray as xr

from floedem.timeaxis import date_of, elapsed_seconds
from floedem.units import DAY, HOUR

TIME_UNITS = (("d", DAY), ("h", HOUR), ("min", 60.0), ("s", 1.0))
"""Units :func:`format_time` picks from, largest first."""

Rows = list[tuple[str, str]]


def format_time(seconds: float) -> str:
    """A time as "4.5d", "12h", "30min" or "90s": 6 digits in the largest unit it is 1 of.

    The result is accepted by :func:`floedem.plotting.parse_time`, so a file name made with it
    names a time that ``--time`` accepts back.
    """
    for unit, factor in TIME_UNITS:
        if seconds >= factor:
            return f"{seconds / factor:.6g}{unit}"
    return f"{seconds:.6g}s"


def _finite(a: np.ndarray) -> np.ndarray:
    a = np.asarray(a, dtype=np.float64)
    return a[np.isfinite(a)]


def _attr_number(attrs: dict[str, Any], name: str) -> float | None:
    try:
        value = float(attrs[name])
    except (KeyError, TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def output_times(ds: xr.Dataset) -> np.ndarray:
    """The output times (s since model time 0), whether xarray decoded them to dates or not."""
    return elapsed_seconds(ds)


def particles_inside(ds: xr.Dataset) -> np.ndarray:
    """Particles still in the model at each output time."""
    return np.isfinite(np.asarray(ds["x"].values, dtype=np.float64)).sum(axis=1)


FATE_VARIABLES = ("particles_left", "particles_merged", "particles_removed")
"""The output's counts of particles gone, by how (:mod:`floedem.output.schema`)."""


def _last_count(ds: xr.Dataset, name: str) -> int | None:
    if name not in ds or ds[name].dims != ("time",):
        return None
    value = float(np.asarray(ds[name].values, dtype=np.float64)[-1])
    return int(value) if math.isfinite(value) else None


def particle_fates(ds: xr.Dataset) -> dict[str, int | None]:
    """What became of the particles of an output file, counted from the file.

    ``slots``: particles the file has room for; ``at_start``, ``at_last``: in the model at the
    first and last output; ``formed``: in the model at some output but not the first (new ice
    frozen in open water); ``never``: at no output (empty slots for new ice, particles cleared
    before the start); ``left``, ``merged``, ``removed``: gone through open boundaries, crushed
    into a neighbour (which took their mass, so no mass left the model) and melted away by the
    thermodynamics. Files that count these (``particles_left`` and so on) give them; for older
    files they are told apart only where the mass says so: with no mass gone through open
    boundaries (``mass_left`` 0) every particle gone was merged (or, with thermodynamics,
    merged or melted: ``merged_or_removed``); otherwise ``gone`` says how many went and the
    split is None.
    """
    inside = np.isfinite(np.asarray(ds["x"].values, dtype=np.float64))
    ever = inside.any(axis=0)
    fates: dict[str, int | None] = {
        "slots": int(ds.sizes["particle"]),
        "at_start": int(inside[0].sum()),
        "at_last": int(inside[-1].sum()),
        "formed": int((ever & ~inside[0]).sum()),
        "never": int((~ever).sum()),
        "gone": int((ever & ~inside[-1]).sum()),
    }
    counts = {name: _last_count(ds, name) for name in FATE_VARIABLES}
    if all(v is not None for v in counts.values()):
        fates.update(left=counts["particles_left"], merged=counts["particles_merged"])
        fates.update(removed=counts["particles_removed"], merged_or_removed=None)
        return fates
    _, mass_left = mass_budget(ds)
    nothing_left = "mass_left" in ds and not mass_left[-1] > 0
    thermodynamic = "ice_removed" in ds
    fates.update(left=None, merged=None, removed=None, merged_or_removed=None)
    if nothing_left and thermodynamic:
        fates.update(left=0, merged_or_removed=fates["gone"])
    elif nothing_left:
        fates.update(left=0, merged=fates["gone"], removed=0)
    return fates


def _particles_text(f: dict[str, int | None]) -> str:
    """The ``particles`` line of ``floedem info`` from :func:`particle_fates`."""
    n = f["slots"]
    if f["at_last"] == n and f["at_start"] == n:
        return f"{n:,} (all still in the model at the last output)"
    parts = []
    for key, words in (
        ("formed", "formed in open water"),
        ("left", "have left"),  # through open boundaries: the mass line says how much
        ("merged", "merged into neighbours, which took their mass"),
        ("removed", "melted away"),
        ("merged_or_removed", "merged into neighbours or melted away"),
    ):
        if f[key]:
            parts.append(f"{f[key]:,} {words}")
    if f["left"] is None and f["merged_or_removed"] is None and f["gone"]:
        parts.append(
            f"{f['gone']:,} gone through open boundaries or merged into neighbours, not told "
            "apart in this file"
        )
    if f["never"]:
        parts.append(f"{f['never']:,} never in the model")
    inside = f"{f['at_last']:,} still in the model at the last output"
    return f"{n:,} ({', '.join([inside, *parts])})"


def run_status(attrs: dict[str, Any], path: Path | str | None) -> str:
    """The ``run_status`` attribute, and whether a run that says "running" still is: its
    output's lock (:mod:`floedem.output.files`) is held only while the run's process lives."""
    from floedem.output.files import holder

    status = str(attrs.get("run_status", "unknown"))
    if not status.startswith("running") or path is None:
        return status
    running = holder(path)
    if running is not None:
        return f"running ({running})"
    return (
        "not finished: the run that wrote it was killed or crashed (no process holds the "
        "file); the records written before are complete, and its checkpoint can resume it"
    )


def _run_rows(ds: xr.Dataset, path: Path | str | None) -> Rows:
    attrs = dict(ds.attrs)
    rows: Rows = [] if path is None else [("file", str(path))]
    for key in ("title", "scenario", "preset", "preset_description"):
        if key in attrs:
            rows.append((key.replace("_", " "), str(attrs[key])))
    rows.append(("floedem version", str(attrs.get("floedem_version", "unknown"))))
    rows.append(("run status", run_status(attrs, path)))
    if "time_origin" in attrs:
        nominal = attrs.get("time_origin_nominal") == "yes"
        origin = str(attrs["time_origin"]).replace("T", " ")
        text = f"{origin} (nominal: the run has no date)" if nominal else origin
        rows.append(("model time 0", text))
    if "command" in attrs:
        rows.append(("command", str(attrs["command"])))
    rows.append(("particles", _particles_text(particle_fates(ds))))
    return rows


def _time_rows(ds: xr.Dataset) -> Rows:
    times = output_times(ds)
    text = f"{times.size:,}, t = {times[0] / DAY:.4g} to {times[-1] / DAY:.4g} d"
    first, last = date_of(ds, float(times[0])), date_of(ds, float(times[-1]))
    if first is not None:
        text = f"{times.size:,}, {first} to {last} ({text.split(', ', 1)[1]})"
    if times.size > 1:
        text += f" ({format_time(times[0])} to {format_time(times[-1])})"
    if times.size > 2:
        gaps = np.diff(times[:-1])  # the last output may be the end of the run, off schedule
        if gaps.size and gaps[0] > 0 and np.allclose(gaps, gaps[0], rtol=1e-6):
            text += f", every {format_time(float(gaps[0]))}"
    elif times.size == 2:
        text += f", {format_time(float(times[1] - times[0]))} apart"
    return [("output times", text)]


def _step_rows(ds: xr.Dataset) -> Rows:
    attrs = dict(ds.attrs)
    steps = _attr_number(attrs, "number_of_steps")
    if steps is None and "step" in ds:
        steps = float(ds["step"].values[-1])
    rows: Rows = [("steps", "unknown" if steps is None else f"{int(steps):,}")]
    dt_min, dt_max = _attr_number(attrs, "time_step_min"), _attr_number(attrs, "time_step_max")
    dt = _attr_number(attrs, "time_step")
    if dt_min is not None and dt_max is not None:
        text = f"{dt_min:.4g} s" if dt_min == dt_max else f"{dt_min:.4g} to {dt_max:.4g} s"
    elif dt is not None:
        text = f"{dt:.4g} s (last)"
    else:
        text = "unknown"
    if "time_step_setting" in attrs:
        text += f"; {attrs['time_step_setting']}"
    rows.append(("time step", text))
    wall = _attr_number(attrs, "wall_seconds")
    if wall is None:
        return rows
    inside = particles_inside(ds)
    if "step" in ds and output_times(ds).size > 1:
        taken = np.diff(np.asarray(ds["step"].values, dtype=np.float64))
        particle_steps = float(np.sum(taken * inside[1:]))
    else:
        particle_steps = (steps or 0.0) * int(ds.sizes["particle"])
    text = f"{wall:,.1f} s"
    if wall > 0 and particle_steps > 0:
        text += f", about {1e9 * wall / particle_steps:,.1f} ns per particle-step"
    return [*rows, ("wall time", text)]


def mass_budget(ds: xr.Dataset) -> tuple[np.ndarray, np.ndarray]:
    """Mass in the model and mass that has left through open boundaries (kg) at each output."""
    mass = np.asarray(ds["mass"].values, dtype=np.float64)
    in_model = np.where(np.isfinite(mass), mass, 0.0).sum(axis=1)
    left = np.zeros_like(in_model)
    if "mass_left" in ds and ds["mass_left"].dims == ("time",):
        left = np.nan_to_num(np.asarray(ds["mass_left"].values, dtype=np.float64))
    return in_model, left


def _mass_rows(ds: xr.Dataset) -> Rows:
    in_model, left = mass_budget(ds)
    total = in_model + left
    if not total[0] > 0:
        return []
    change = float(np.max(np.abs(total / total[0] - 1.0)))
    text = f"{total[0]:.4g} kg at the start; largest relative change {change:.2e}"
    if left[-1] > 0:
        text += f"; {100 * left[-1] / total[0]:.3g}% has left through open boundaries"
    return [("total mass", text)]


def _last_rows(ds: xr.Dataset) -> Rows:
    times = output_times(ds)
    text = f"t = {times[-1] / DAY:.4g} d ({format_time(times[-1])})"
    date = date_of(ds, float(times[-1]))
    rows = [("at the last output", text if date is None else f"{date}, {text}")]
    h = _finite(ds["thickness"].values[-1])
    c = _finite(ds["concentration"].values[-1])
    if h.size:
        rows.append(("  largest thickness", f"{h.max():.4g} m (mean {h.mean():.4g} m)"))
        low, high = 100 * c.min(), 100 * c.max()
        text = f"{low:.4g} %" if f"{low:.4g}" == f"{high:.4g}" else f"{low:.4g} to {high:.4g} %"
        rows.append(("  concentration", text))
    else:
        rows.append(("  particles", "none in the model"))
    if "kinetic_energy" in ds and ds["kinetic_energy"].dims == ("time",):
        ke = float(ds["kinetic_energy"].values[-1])
        if math.isfinite(ke):
            rows.append(("  kinetic energy", f"{ke:.4g} J"))
    return rows


def summary(ds: xr.Dataset, path: Path | str | None = None) -> Rows:
    """The lines of ``floedem info`` as (label, text) pairs."""
    return [
        *_run_rows(ds, path),
        *_time_rows(ds),
        *_step_rows(ds),
        *_mass_rows(ds),
        *_last_rows(ds),
    ]


def is_grid_file(ds: xr.Dataset) -> bool:
    """Whether ``ds`` is floedem's gridded output (dimensions time, y, x and no particles)."""
    return {"time", "y", "x"} <= set(ds.dims) and "particle" not in ds.dims


def grid_summary(ds: xr.Dataset, path: Path | str | None = None) -> Rows:
    """The lines of ``floedem info`` for a gridded output file."""
    attrs = dict(ds.attrs)
    rows: Rows = [] if path is None else [("file", str(path))]
    rows.append(("title", str(attrs.get("title", "floedem gridded fields"))))
    rows.append(("floedem version", str(attrs.get("floedem_version", "unknown"))))
    for key in ("scenario", "run_id"):
        if key in attrs:
            rows.append((key.replace("_", " "), str(attrs[key])))
    spacing = _attr_number(attrs, "grid_spacing")
    cells = f"{ds.sizes['x']:,} x {ds.sizes['y']:,} cells"
    rows.append(("grid", cells + ("" if spacing is None else f" of {spacing:g} m")))
    radius = _attr_number(attrs, "kernel_radius")
    if radius is not None:
        rows.append(("kernel radius", f"{radius:g} m"))
    return [*rows, *_time_rows(ds)]

"""Figures of an ensemble: the members' spread over time and the response to a parameter.

Drawn with matplotlib's object-oriented API (no ``pyplot``), as :mod:`floedem.plotting` does,
from the dataset of :mod:`floedem.ensemble.collection`.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

import numpy as np
import xarray as xr
from matplotlib.figure import Figure

from floedem.errors import InputError
from floedem.timeaxis import elapsed_seconds
from floedem.units import DAY

SPREAD_BAND = (0.05, 0.95)
"""Quantiles of the shaded band of the spread figure."""
FIGURE_SIZE = (7.0, 4.2)


def time_series_names(ds: xr.Dataset) -> list[str]:
    """Diagnostics with a time series per member (the spread figure draws one)."""
    return sorted(
        str(n)
        for n, v in ds.data_vars.items()
        if v.dims == ("member", "time") and not str(n).startswith("grid_")
    )


def scalar_names(ds: xr.Dataset) -> list[str]:
    """Diagnostics with one value per member (the response figure draws one)."""
    return sorted(str(n) for n, v in ds.data_vars.items() if v.dims == ("member",))


def parameter_names(ds: xr.Dataset) -> list[str]:
    """The varied keys' coordinates (dotted keys as the manifest names them)."""
    return [str(k) for k in json.loads(ds.attrs.get("parameters", "[]"))]


def _label(var: xr.DataArray, name: str) -> str:
    units = var.attrs.get("units")
    return f"{name} ({units})" if units else name


def spread_figure(ds: xr.Dataset, diagnostic: str) -> Figure:
    """Every member's ``diagnostic`` against time, the ensemble mean and its 5-95% band."""
    names = time_series_names(ds)
    if diagnostic not in names:
        raise InputError(
            f"--diagnostic {diagnostic}: not a time series of the ensemble; it has "
            f"{', '.join(names)}"
        )
    var = ds[diagnostic].load()
    t = elapsed_seconds(ds) / DAY
    fig = Figure(figsize=FIGURE_SIZE, layout="constrained")
    ax = fig.add_subplot()
    for k in range(var.sizes["member"]):
        ax.plot(t, var.values[k], color="0.6", lw=0.8, label="members" if k == 0 else None)
    low, high = (var.quantile(q, dim="member").values for q in SPREAD_BAND)
    ax.fill_between(t, low, high, color="tab:blue", alpha=0.25,
                    label=f"{SPREAD_BAND[0]:.0%}-{SPREAD_BAND[1]:.0%} of the members")  # fmt: skip
    ax.plot(t, var.mean("member").values, color="tab:blue", lw=2, label="mean")
    ax.set_xlabel("time (d)")
    ax.set_ylabel(_label(var, diagnostic))
    ax.set_title(f"{diagnostic}: {var.sizes['member']} members")
    ax.legend(loc="best", fontsize="small")
    return fig


def _shown(value: object) -> str:
    return f"{value:g}" if isinstance(value, float) else str(value)


def response_figure(
    ds: xr.Dataset,
    diagnostic: str,
    parameter: str | None = None,
    marks: Sequence[float] = (),
) -> Figure:
    """A per-member ``diagnostic`` against a varied ``parameter`` (default the first): a point
    per member, a line through the means over the random members (``domain.seed``), one line
    per value of the other varied keys; ``marks``: parameter values drawn as vertical lines
    (e.g. published values)."""
    from floedem.ensemble.collection import coordinate_name

    scalars = scalar_names(ds)
    if diagnostic not in scalars:
        raise InputError(
            f"--diagnostic {diagnostic}: not a per-member value of the ensemble; it has "
            f"{', '.join(scalars)}"
        )
    keys = parameter_names(ds)
    if not keys:
        raise InputError("the ensemble varies no key; a response figure needs one")
    parameter = parameter or keys[0]
    if parameter not in keys:
        raise InputError(
            f"--parameter {parameter}: not varied in this ensemble; it varies {', '.join(keys)}"
        )
    x = np.asarray(ds[coordinate_name(parameter)].values)
    y = np.asarray(ds[diagnostic].values, dtype=float)
    from floedem.ensemble.definition import SEED_KEY

    others = [k for k in keys if k not in (parameter, SEED_KEY)]
    groups: dict[tuple, list[int]] = {}
    for k in range(x.size):
        label = tuple(ds[coordinate_name(o)].values[k].item() for o in others)
        groups.setdefault(label, []).append(k)
    fig = Figure(figsize=FIGURE_SIZE, layout="constrained")
    ax = fig.add_subplot()
    for label, rows in groups.items():
        text = ", ".join(
            f"{o.split('.')[-1]} = {_shown(v)}" for o, v in zip(others, label, strict=True)
        )
        xs = np.unique(x[rows])
        means = [np.nanmean([y[k] for k in rows if x[k] == v]) for v in xs]
        line = ax.plot(xs, means, "-", label=text or None)[0]
        ax.plot(x[rows], y[rows], "o", color=line.get_color(), ms=4)
    for value in marks:
        ax.axvline(value, color="k", ls="--", lw=1)
        ax.annotate(f"{value:g}", (value, 1.0), xycoords=("data", "axes fraction"),
                    xytext=(3, -12), textcoords="offset points", fontsize="small")  # fmt: skip
    ax.set_xlabel(parameter)
    ax.set_ylabel(_label(ds[diagnostic], diagnostic))
    ax.set_title(f"{diagnostic} against {parameter}")
    if others:
        ax.legend(loc="best", fontsize="small")
    return fig

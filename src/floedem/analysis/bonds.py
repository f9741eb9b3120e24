"""What a snapshot reports of the bonds: per particle (count, stress, damage, floe) and per run
(counts by cause, floes, the floe size distribution). Units: SI."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from floedem.analysis.floes import floe_labels, floe_summary, particle_areas
from floedem.bonds import BREAK_CAUSES, bond_failure

if TYPE_CHECKING:
    from floedem.model import Model


def bond_particle_fields(model: Model, floe_ids: bool = False) -> dict[str, np.ndarray]:
    """``bond_count``, ``bond_stress``, ``bond_damage`` (and ``floe_id``) of each particle,
    NaN (or -1) for particles no longer in the model (output/schema.py)."""
    s = model.state
    table = model.bonds
    _, stress = bond_failure(table.values, table.status, model.constants)
    largest = np.full(s.size, np.nan)
    ok = np.isfinite(stress)
    for column in (0, 1):
        at = table.ends[ok, column]
        own = at >= 0
        np.fmax.at(largest, at[own], stress[ok][own])
    fields = {
        "bond_count": table.per_particle_count().astype(np.float64),
        "bond_stress": largest,
        "bond_damage": table.damage(),
    }
    out = {k: np.where(s.active, v, np.nan) for k, v in fields.items()}
    if floe_ids:
        out["floe_id"] = floe_labels(table.ends, table.intact, s.active).astype(np.float64)
        out["floe_id"][~s.active] = -1.0
    return out


def bond_series(model: Model) -> dict[str, float]:
    """The run's bond counts and floe size distribution now (output/schema.py)."""
    table = model.bonds
    broken = {name: table.broken[name] for name in BREAK_CAUSES.values()}
    for code, name in BREAK_CAUSES.items():
        broken[name] += int(np.count_nonzero(table.status == code))
    summary = floe_summary(
        table.ends, table.intact, model.state.active,
        particle_areas(model.state.concentration, model.state.diameter),
    )  # fmt: skip
    fit = summary["diameter_fit"]
    return {
        "bonds_intact": float(table.count()),
        "bonds_formed": float(table.formed),
        "bonds_broken": float(sum(broken.values())),
        **{f"bonds_broken_{name}": float(k) for name, k in broken.items()},
        "floe_count": float(summary["floes"]),
        "landfast_floe_count": float(summary["landfast"]),
        "largest_floe_area": float(summary["largest_area"]),
        "fsd_exponent": float(fit.alpha),
        "fsd_exponent_error": float(fit.sigma),
        "fsd_diameter_min": float(fit.x_min),
        "fsd_floes_fitted": float(fit.n_tail),
    }


def damage_grid(model: Model, grid) -> np.ndarray:
    """Fraction of bonds broken since the start in each cell (ny, nx): bonds lost over bonds
    lost plus intact, of the particles whose centre lies in the cell (a pair counts at both
    ends); NaN where no particle there ever had a bond."""
    s = model.state
    table = model.bonds
    lost = table.broken_per_particle.astype(np.float64)
    total = lost + table.per_particle_count()
    a = s.active
    ix = np.floor((s.position[a, 0] - grid.x0) / grid.dx + 0.5).astype(np.int64)
    iy = np.floor((s.position[a, 1] - grid.y0) / grid.dy + 0.5).astype(np.int64)
    inside = (ix >= 0) & (ix < grid.nx) & (iy >= 0) & (iy < grid.ny)
    cell = iy[inside] * grid.nx + ix[inside]
    size = grid.nx * grid.ny
    lost_cells = np.bincount(cell, lost[a][inside], minlength=size)
    total_cells = np.bincount(cell, total[a][inside], minlength=size)
    with np.errstate(invalid="ignore", divide="ignore"):
        damage = np.where(total_cells > 0, lost_cells / total_cells, np.nan)
    return damage.reshape(grid.ny, grid.nx)

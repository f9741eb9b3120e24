"""Building blocks shared by scenarios: particle lattices and the Scenario record. Units: m, s."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from floedem.errors import InputError
from floedem.model import Model

DAY = 86400.0
"""Seconds per day."""


def lattice_positions(
    x_min: float,
    x_max: float,
    y_min: float,
    y_max: float,
    spacing: float,
    kind: str = "square",
    jitter: float = 0.0,
    seed: int = 0,
) -> np.ndarray:
    """Centres of a lattice filling the rectangle, disks of diameter ``spacing`` inside it.

    ``kind`` is "square" (the paper's) or "hexagonal"; ``jitter`` moves each centre by a uniform
    random offset of at most that many metres in x and y (seeded, reproducible).
    """
    if not (spacing > 0 and math.isfinite(spacing)):
        raise InputError(f"lattice spacing: {spacing!r}; must be > 0 m")
    if kind not in ("square", "hexagonal"):
        raise InputError(f"lattice: {kind!r}; allowed 'square' or 'hexagonal'")
    if x_max - x_min < spacing or y_max - y_min < spacing:
        raise InputError(
            f"lattice: the area [{x_min}, {x_max}] x [{y_min}, {y_max}] m is smaller than one "
            f"particle of diameter {spacing} m"
        )
    r = 0.5 * spacing
    row_step = spacing if kind == "square" else spacing * math.sqrt(3.0) / 2.0
    ny = math.floor((y_max - y_min - spacing) / row_step + 1e-9) + 1
    rows = []
    for k in range(ny):
        shift = r if (kind == "hexagonal" and k % 2) else 0.0
        nx = math.floor((x_max - x_min - spacing - shift) / spacing + 1e-9) + 1
        xs = x_min + r + shift + spacing * np.arange(nx)
        rows.append(np.column_stack([xs, np.full(nx, y_min + r + k * row_step)]))
    pts = np.vstack(rows)
    if jitter:
        rng = np.random.default_rng(seed)
        pts = pts + rng.uniform(-jitter, jitter, size=pts.shape)
    return pts


@dataclass
class Scenario:
    """A ready model plus how long to run it and what to record about it."""

    name: str
    model: Model
    stop_time: float
    output_interval: float
    dt: float | None = None
    metadata: dict = field(default_factory=dict)

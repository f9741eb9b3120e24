"""Bad starts and blow-ups: checks that stop a run with a message naming the particle. Units: SI.

Lengths in m, times in s, speeds in m/s, masses in kg.

Before the first step, :func:`check_initial_overlaps` refuses ice that starts deep inside a wall
or inside another particle (the contact law would fire it out at an absurd speed, or, with its
centre on a wall line, leave it unfelt by the wall), and :func:`clear_initial_overlaps` can push
such ice clear instead. After every batch of steps, :func:`check_running_state` stops a run
whose state has gone wrong: a non-finite value, a speed far above what the forcing can drive
(:func:`speed_limit`), or a particle far outside the domain (:func:`domain_box`).

The checks read the neighbour rows of the model (``model.contacts``: partner rows and wall rows
of segments and vertices, see :mod:`floedem.neighbours`), so they cost O(N) per call.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from floedem._jit import kernel
from floedem.errors import InputError, SimulationError
from floedem.forcing.fields import Field, UniformField, VortexField
from floedem.forcing.gridded import GriddedField
from floedem.model import Model
from floedem.neighbours import point_segment_distance

WALL_OVERLAP_TOLERANCE = 0.1
"""Largest initial overlap of a particle with a wall, as a fraction of the particle's radius."""

PAIR_OVERLAP_TOLERANCE = 0.1
"""Largest initial overlap of two particles, as a fraction of the smaller radius."""

ON_WALL_FRACTION = 1.0e-6
"""A centre closer than this fraction of the radius to a wall line is *on* the line: the wall
cannot push it (no normal), so it is always refused, and removed when clearing."""

MAX_CLEARING_SWEEPS = 200
"""Most relaxation sweeps of :func:`clear_initial_overlaps` before it gives up."""

SPEED_LIMIT_FACTOR = 10.0
"""The speed bound is this many times the free-drift speed of the strongest wind and current."""

MIN_SPEED_LIMIT = 5.0
"""The speed bound is never below this (m/s)."""

DEFAULT_FIELD_SPEED = 50.0
"""Speed assumed for a wind or current field whose peak speed cannot be read (m/s)."""

BOX_MARGIN_DIAMETERS = 5.0
"""The domain's box is grown by this many largest initial diameters on every side."""

NEIGHBOURS_SHOWN = 6
"""Most neighbours a running-check message lists."""

HINT_INITIAL = (
    "move the wall or the ice: check domain.extra_walls and the [domain] keys that place the "
    "ice (`floedem show-config SCENARIO` lists them; e.g. domain.ice_length, "
    "domain.ice_polygon, domain.jitter) with --set, or let floedem push the ice clear: "
    "`floedem run ... --clear-overlaps` (Python: floedem.safety.clear_initial_overlaps(model))"
)
"""How to fix a refused start (the end of the message)."""


# ------------------------------------------------------------------------ geometry helpers --
@kernel
def _segment_distances(px, py, segments):
    n = len(px)
    d = np.empty(n)
    t = np.empty(n)
    for k in range(n):
        d[k], t[k] = point_segment_distance(
            px[k], py[k], segments[k, 0], segments[k, 1], segments[k, 2], segments[k, 3]
        )
    return d, t


def segment_distances(
    px: np.ndarray, py: np.ndarray, segments: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distance (m) from points (px, py) to segments (x0, y0, x1, y1), one per point, and the
    segment parameter t in [0, 1] of the closest point: the step's own
    :func:`floedem.neighbours.point_segment_distance`, point by point."""
    px = np.ascontiguousarray(px, dtype=float)
    py = np.ascontiguousarray(py, dtype=float)
    segments = np.ascontiguousarray(segments, dtype=float).reshape(-1, 4)
    return _segment_distances(np.atleast_1d(px), np.atleast_1d(py), segments)


def _row_entries(rows: np.ndarray, counts: np.ndarray, active: np.ndarray):
    """(particle, slot) of every filled entry of the rows of active particles."""
    filled = np.arange(rows.shape[1])[None, :] < counts[:, None]
    filled &= active[:, None]
    return np.nonzero(filled)


# ----------------------------------------------------------------------- initial overlaps --
@dataclass
class WallOverlaps:
    """Particle-segment overlaps beyond the tolerance, one entry per pair (arrays)."""

    particle: np.ndarray
    segment: np.ndarray
    distance: np.ndarray
    """Distance from the particle's centre to the segment (m)."""
    overlap: np.ndarray
    """Radius minus distance (m)."""
    fraction: np.ndarray
    """Overlap over the particle's radius (-)."""


@dataclass
class PairOverlaps:
    """Particle-particle overlaps beyond the tolerance, each pair once (i < j) (arrays)."""

    first: np.ndarray
    second: np.ndarray
    distance: np.ndarray
    """Distance between the centres (m)."""
    overlap: np.ndarray
    """Sum of the radii minus distance (m)."""
    fraction: np.ndarray
    """Overlap over the smaller radius (-)."""


def wall_overlaps(model: Model, tolerance: float = WALL_OVERLAP_TOLERANCE) -> WallOverlaps:
    """Overlaps of active particles with wall segments above ``tolerance`` x the radius.

    Reads the wall rows of ``model.contacts``: every segment closer than a particle's reach
    (radius + skin) is in its row. The distance to a segment is to its closest point, ends
    included, so a contact with a segment end (a vertex) is found through the segment.
    """
    s = model.state
    features, counts = model.contacts.lists[3], model.contacts.lists[4]
    n_seg = len(model.segments)
    i, a = _row_entries(features, counts, s.active)
    f = features[i, a].astype(np.int64)
    keep = f < n_seg
    i, f = i[keep], f[keep]
    d, _ = segment_distances(s.position[i, 0], s.position[i, 1], model.segments[f])
    radius = 0.5 * s.diameter[i]
    overlap = radius - d
    fraction = overlap / radius
    bad = fraction > tolerance
    return WallOverlaps(i[bad], f[bad], d[bad], overlap[bad], fraction[bad])


def pair_overlaps(model: Model, tolerance: float = PAIR_OVERLAP_TOLERANCE) -> PairOverlaps:
    """Overlaps of active particle pairs above ``tolerance`` x the smaller radius.

    Reads the partner rows of ``model.contacts`` (every particle within reach is in them).
    Coincident centres are always included (the contact law cannot separate them).
    """
    s = model.state
    partners, counts = model.contacts.lists[0], model.contacts.lists[1]
    i, a = _row_entries(partners, counts, s.active)
    j = partners[i, a].astype(np.int64)
    keep = (j > i) & s.active[j]
    i, j = i[keep], j[keep]
    d = np.hypot(*(s.position[j] - s.position[i]).T)
    ri, rj = 0.5 * s.diameter[i], 0.5 * s.diameter[j]
    overlap = ri + rj - d
    fraction = overlap / np.minimum(ri, rj)
    bad = (fraction > tolerance) | (d == 0.0)
    return PairOverlaps(i[bad], j[bad], d[bad], overlap[bad], fraction[bad])


def _point(x: float, y: float) -> str:
    return f"({x:.6g}, {y:.6g}) m"


def _segment_text(model: Model, k: int) -> str:
    x0, y0, x1, y1 = model.segments[k]
    return f"wall segment {k} from {_point(x0, y0)} to {_point(x1, y1)}"


def _wall_overlap_text(model: Model, found: WallOverlaps, tolerance: float) -> str:
    """The worst wall overlap, in words."""
    w = int(np.argmax(found.fraction))
    k, seg = int(found.particle[w]), int(found.segment[w])
    s = model.state
    x, y = s.position[k]
    x0, y0, x1, y1 = model.segments[seg]
    d, t = point_segment_distance(x, y, x0, y0, x1, y1)
    radius = 0.5 * s.diameter[k]
    where = "has its centre on" if d < ON_WALL_FRACTION * radius else "overlaps"
    end = "" if 0.0 < t < 1.0 else f" (at its end {_point(*((x0, y0) if t <= 0 else (x1, y1)))})"
    return (
        f"particle {k} at {_point(x, y)} (D = {s.diameter[k]:.6g} m) {where} "
        f"{_segment_text(model, seg)}{end}: centre {d:.6g} m from the wall, overlap "
        f"{radius - d:.6g} m = {100 * (radius - d) / radius:.3g}% of its radius (at most "
        f"{100 * tolerance:.3g}% allowed)"
    )


def _pair_overlap_text(model: Model, found: PairOverlaps, tolerance: float) -> str:
    """The worst pair overlap, in words."""
    w = int(np.argmax(np.where(found.distance == 0.0, np.inf, found.fraction)))
    i, j = int(found.first[w]), int(found.second[w])
    s = model.state
    return (
        f"particle {i} at {_point(*s.position[i])} (D = {s.diameter[i]:.6g} m) overlaps particle "
        f"{j} at {_point(*s.position[j])} (D = {s.diameter[j]:.6g} m): centres "
        f"{found.distance[w]:.6g} m apart, overlap {found.overlap[w]:.6g} m = "
        f"{100 * found.fraction[w]:.3g}% of the smaller radius (at most {100 * tolerance:.3g}% "
        "allowed)"
    )


def check_initial_overlaps(
    model: Model,
    tolerance: float = WALL_OVERLAP_TOLERANCE,
    pair_tolerance: float = PAIR_OVERLAP_TOLERANCE,
) -> None:
    """Refuse ice that starts overlapping a wall or another particle beyond the tolerances.

    ``tolerance`` is the largest wall overlap and ``pair_tolerance`` the largest pair overlap, as
    fractions of the particle's (the smaller) radius; a centre on a wall line is always refused.
    Uses the model's neighbour rows as built (call ``model.rebuild()`` after moving particles by
    hand). Raises :class:`InputError` naming the worst particle, the wall segment or the other
    particle, the overlap, and how to fix it.
    """
    walls = wall_overlaps(model, tolerance)
    pairs = pair_overlaps(model, pair_tolerance)
    if walls.particle.size == 0 and pairs.first.size == 0:
        return
    problems = []
    if walls.particle.size:
        problems.append(_wall_overlap_text(model, walls, tolerance))
    if pairs.first.size:
        problems.append(_pair_overlap_text(model, pairs, pair_tolerance))
    counts = (
        f"particles overlapping walls: {np.unique(walls.particle).size}, particle pairs "
        f"overlapping: {pairs.first.size}"
    )
    raise InputError(
        f"initial overlap: {'; '.join(problems)}. Beyond the tolerance in all: {counts}. To fix "
        f"it, {HINT_INITIAL}"
    )


@dataclass
class Clearance:
    """What :func:`clear_initial_overlaps` did."""

    moved: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """Indices of the particles it moved."""
    removed: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    """Indices of the particles it made inactive (centre on a wall line)."""
    largest_shift: float = 0.0
    """Largest distance a particle was moved (m)."""
    sweeps: int = 0

    def summary(self) -> str:
        """One line for logs and output metadata."""
        return (
            f"{self.moved.size} particles moved (at most {self.largest_shift:.4g} m), "
            f"{self.removed.size} removed (centre on a wall line), in {self.sweeps} sweeps"
        )


def _pair_push(model: Model, pairs: PairOverlaps, shift: np.ndarray) -> None:
    """Add to ``shift`` half of each pair's overlap, apart along the line of centres."""
    s = model.state
    i, j = pairs.first, pairs.second
    gap = s.position[j] - s.position[i]
    d = pairs.distance
    unit = np.where(d[:, None] > 0, gap / np.where(d > 0, d, 1.0)[:, None], [[1.0, 0.0]])
    half = 0.5 * pairs.overlap[:, None] * unit
    np.add.at(shift, i, -half)
    np.add.at(shift, j, half)


def _wall_push(model: Model, walls: WallOverlaps, shift: np.ndarray) -> np.ndarray:
    """Add to ``shift`` the deepest wall overlap of each particle, along the wall's normal (one
    per particle and sweep, so that the joint of two segments is not pushed twice); return the
    particles whose centre lies on a wall line."""
    s = model.state
    order = np.argsort(-walls.fraction, kind="stable")
    _, first = np.unique(walls.particle[order], return_index=True)
    deepest = order[first]
    k, seg = walls.particle[deepest], walls.segment[deepest]
    d, t = segment_distances(s.position[k, 0], s.position[k, 1], model.segments[seg])
    x0, y0, x1, y1 = model.segments[seg].T
    closest = np.stack([x0 + t * (x1 - x0), y0 + t * (y1 - y0)], axis=1)
    radius = 0.5 * s.diameter[k]
    on_line = d < ON_WALL_FRACTION * radius
    away = (s.position[k] - closest) / np.where(on_line, 1.0, d)[:, None]
    np.add.at(shift, k[~on_line], (away * (radius - d)[:, None])[~on_line])
    return np.unique(k[on_line])


def clear_initial_overlaps(
    model: Model,
    tolerance: float = WALL_OVERLAP_TOLERANCE,
    pair_tolerance: float = PAIR_OVERLAP_TOLERANCE,
    max_sweeps: int = MAX_CLEARING_SWEEPS,
) -> Clearance:
    """Push the ice clear of the walls and of itself, before the first step.

    Each sweep moves every particle that overlaps a wall beyond ``tolerance`` along the wall's
    normal until it just touches the wall, and pulls every pair that overlaps beyond
    ``pair_tolerance`` apart along its line of centres until it just touches (half each); the
    rows are rebuilt and the sweep repeated until nothing overlaps beyond the tolerances. A
    particle whose centre lies on a wall line (within ON_WALL_FRACTION of its radius) has no
    side to be pushed to: it is *removed* (made inactive, so its mass counts as having left the
    model). Raises :class:`InputError` (as :func:`check_initial_overlaps`) if ``max_sweeps``
    sweeps do not clear the ice.
    """
    s = model.state
    start = s.position.copy()
    removed: list[np.ndarray] = []
    sweeps = 0
    for sweeps in range(1, max_sweeps + 1):  # noqa: B007 - the count is reported
        model.rebuild()
        walls = wall_overlaps(model, tolerance)
        pairs = pair_overlaps(model, pair_tolerance)
        if walls.particle.size == 0 and pairs.first.size == 0:
            break
        shift = np.zeros_like(s.position)
        _pair_push(model, pairs, shift)
        s.position += shift
        model.rebuild()
        shift[:] = 0.0
        gone = _wall_push(model, wall_overlaps(model, tolerance), shift)
        s.active[gone] = False
        removed.append(gone)
        s.position += shift
    model.rebuild()
    try:
        check_initial_overlaps(model, tolerance, pair_tolerance)
    except InputError as exc:
        raise InputError(
            f"clearing initial overlaps: {max_sweeps} sweeps left the ice still overlapping "
            f"(is there room for it between the walls?): {exc}"
        ) from None
    moved_by = np.hypot(*(s.position - start).T)
    moved = np.flatnonzero((moved_by > 0) & s.active)
    return Clearance(
        moved=moved,
        removed=np.unique(np.concatenate(removed)) if removed else np.zeros(0, dtype=np.int64),
        largest_shift=float(moved_by[moved].max()) if moved.size else 0.0,
        sweeps=sweeps,
    )


# ----------------------------------------------------------------------- running checks --
def free_drift_speed(model: Model, wind_speed: float, current_speed: float) -> float:
    """Free-drift speed (m/s) of ice in wind and current of these speeds, aligned, with f = 0.

    Solves rho_a C_a (W - u)^2 = rho_w C_w (u - C)^2: u = (a W + b C) / (a + b) with
    a = sqrt(rho_a C_a), b = sqrt(rho_w C_w); 0 without drag (nothing drives the ice).
    """
    p = model.parameters
    a = math.sqrt(p.ice.air_density * p.drag.air_drag_coefficient)
    b = math.sqrt(p.ice.water_density * p.drag.water_drag_coefficient)
    if a + b == 0.0:
        return 0.0
    return (a * wind_speed + b * current_speed) / (a + b)


def _sampled_speed(samples: np.ndarray) -> float:
    """Largest finite speed of an (n, 2) array of sampled velocities (m/s); 0 if none."""
    speed = np.hypot(samples[:, 0], samples[:, 1])
    speed = speed[np.isfinite(speed)]
    return float(speed.max()) if speed.size else 0.0


def field_peak_speed(
    velocity: Field, samples: np.ndarray | None = None, records: np.ndarray | None = None
) -> float:
    """Largest speed (m/s) of a wind or current field, as far as it can be read cheaply.

    Uniform: its speed. Vortex: sqrt(omega lambda), the peak of min(omega r, lambda / r).
    Gridded: the largest speed of the two ``records`` a model has loaded (already scaled to
    m/s). Sampled from Python (FunctionField): the largest of the ``samples`` at the particles.
    Otherwise DEFAULT_FIELD_SPEED.
    """
    if isinstance(velocity, UniformField):
        return math.hypot(velocity.u, velocity.v)
    if isinstance(velocity, VortexField):
        return math.sqrt(velocity.angular_rate * velocity.circulation)
    if isinstance(velocity, GriddedField) and records is not None:
        return _sampled_speed(records.reshape(-1, 2))
    if velocity.refresh_interval is not None and samples is not None:
        return _sampled_speed(samples)
    return DEFAULT_FIELD_SPEED


def speed_limit(model: Model, reference_speed: float = 0.0) -> float:
    """The speed no particle should exceed (m/s).

    SPEED_LIMIT_FACTOR times the larger of the free-drift speed of the strongest wind and
    current (:func:`free_drift_speed`, :func:`field_peak_speed`) and ``reference_speed`` (the
    fastest particle at the start, for runs that start with moving ice), at least
    MIN_SPEED_LIMIT. Sea-surface tilt is not counted (its drift is far below the floor).
    """
    # the records and samples as the model last took them
    f = model.forcing
    wind, current = (
        field_peak_speed(getattr(f, role), f.samples[role], f.windows[role].records)
        for role in ("wind", "current")
    )
    drift = max(free_drift_speed(model, wind, current), reference_speed)
    return max(MIN_SPEED_LIMIT, SPEED_LIMIT_FACTOR * drift)


def fastest_speed(model: Model) -> float:
    """Largest finite speed of an active particle now (m/s); 0 if none."""
    s = model.state
    return _sampled_speed(s.velocity[s.active])


def domain_box(
    model: Model, margin_diameters: float = BOX_MARGIN_DIAMETERS
) -> tuple[float, float, float, float] | None:
    """(x_min, y_min, x_max, y_max) (m) no particle should leave; None if there are no walls.

    The bounding box of the walls, the open boundaries and the active particles now (so that
    walls which do not enclose the ice, an island or a boom, never refuse it), grown by
    ``margin_diameters`` largest diameters.
    """
    if len(model.segments) == 0:
        return None
    s = model.state
    points = [model.segments[:, :2], model.segments[:, 2:], s.position[s.active]]
    rows = model.open_boundary_rows
    if len(rows):
        points += [rows[:, :2], rows[:, 2:4]]
    pts = np.vstack(points)
    pts = pts[np.isfinite(pts).all(axis=1)]
    margin = margin_diameters * float(s.diameter[s.active].max() if s.active.any() else 0.0)
    (x0, y0), (x1, y1) = pts.min(axis=0) - margin, pts.max(axis=0) + margin
    return float(x0), float(y0), float(x1), float(y1)


def _neighbours_text(model: Model, k: int) -> str:
    """The partners of particle k from its neighbour row, nearest first, with distances."""
    s = model.state
    c = model.contacts
    row = c.partners[k, : c.counts[k]].astype(np.int64)
    if row.size == 0:
        return "no neighbours in its row"
    d = np.hypot(*(s.position[row] - s.position[k]).T)
    order = np.argsort(d)[:NEIGHBOURS_SHOWN]
    listed = ", ".join(f"{int(row[o])} at {d[o]:.4g} m" for o in order)
    more = f" and {row.size - order.size} more" if row.size > order.size else ""
    return f"neighbours (centre distances): {listed}{more}"


def _time_step_text(model: Model, dt: float, exclude: np.ndarray) -> str:
    """The dt used and the stable steps of the state without the ``exclude`` particles."""
    s = model.state
    saved = s.active.copy()
    try:
        s.active &= ~exclude
        limits = model.time_step_limits()
        stable = (
            f"for the state now the automatic step is {limits.automatic:.4g} s and steps from "
            f"{limits.unstable:.4g} s on are unstable"
        )
    except Exception:  # a state too broken to give limits must not hide the report
        stable = "the stable step of the state now cannot be computed"
    finally:
        s.active[:] = saved
    return f"dt = {dt:.4g} s was used; {stable}"


def _running_failure(
    model: Model, k: int, what: str, time: float, dt: float, iteration: int | None
) -> SimulationError:
    s = model.state
    x, y = s.position[k]
    speed = math.hypot(*s.velocity[k])
    step = f", step {iteration}" if iteration is not None else ""
    bad = np.zeros(s.size, dtype=np.bool_)
    for values in (s.position, s.velocity):
        bad |= ~np.isfinite(values).all(axis=1)
    for values in (s.diameter, s.concentration, s.thickness):
        bad |= ~np.isfinite(values)
    return SimulationError(
        f"run stopped at t = {time:.6g} s ({time / 86400.0:.4g} d{step}): particle {k} {what}; "
        f"it is at {_point(x, y)}, speed {speed:.4g} m/s, D = {s.diameter[k]:.6g} m, "
        f"N = {s.concentration[k]:.4g}, h = {s.thickness[k]:.4g} m; "
        f"{_neighbours_text(model, k)}; {_time_step_text(model, dt, bad)}. The time step may "
        "be too large for the ice now, or the ice may have been driven into a wall"
    )


def check_running_state(
    model: Model,
    time: float,
    dt: float,
    speed_limit: float,
    box: tuple[float, float, float, float] | None,
    iteration: int | None = None,
) -> None:
    """Stop a run whose state has gone wrong: raise :class:`SimulationError` naming a particle.

    Checked, for active particles, in this order: a non-finite position, velocity, diameter,
    concentration or thickness; a speed above ``speed_limit`` (m/s) (:func:`speed_limit`); a
    centre outside ``box`` (x_min, y_min, x_max, y_max) (m) (:func:`domain_box`; None: no box).
    ``time`` (s) and ``iteration`` say when, ``dt`` (s) is the step of the batch just run.
    """
    s = model.state
    a = s.active
    finite = np.isfinite(s.position).all(axis=1) & np.isfinite(s.velocity).all(axis=1)
    for values in (s.diameter, s.concentration, s.thickness):
        finite &= np.isfinite(values)
    bad = np.flatnonzero(a & ~finite)
    if bad.size:
        raise _running_failure(
            model,
            int(bad[0]),
            f"has a NaN or infinite value (particles with one: {bad.size})",
            time,
            dt,
            iteration,
        )
    speed = np.where(a, np.hypot(s.velocity[:, 0], s.velocity[:, 1]), 0.0)
    k = int(np.argmax(speed))
    if speed[k] > speed_limit:
        count = int((speed > speed_limit).sum())
        raise _running_failure(
            model,
            k,
            f"moves at {speed[k]:.4g} m/s, above the bound of {speed_limit:.4g} m/s "
            f"({SPEED_LIMIT_FACTOR:g} x the free-drift speed of the strongest wind and current, "
            f"at least {MIN_SPEED_LIMIT:g} m/s; particles above it: {count})",
            time,
            dt,
            iteration,
        )
    if box is None:
        return
    x0, y0, x1, y1 = box
    x, y = s.position[:, 0], s.position[:, 1]
    outside = np.flatnonzero(a & ((x < x0) | (x > x1) | (y < y0) | (y > y1)))
    if outside.size:
        raise _running_failure(
            model,
            int(outside[0]),
            f"has left the domain's box x in [{x0:.6g}, {x1:.6g}] m, y in [{y0:.6g}, {y1:.6g}] m "
            f"(walls, open boundaries and initial ice, grown by {BOX_MARGIN_DIAMETERS:g} largest "
            f"diameters; particles outside: {outside.size})",
            time,
            dt,
            iteration,
        )


@dataclass(frozen=True)
class RunningLimits:
    """The bounds of :func:`check_running_state` fixed at the start of a run."""

    reference_speed: float
    """Fastest particle at the start (m/s), see :func:`speed_limit`."""
    box: tuple[float, float, float, float] | None
    """See :func:`domain_box`."""


def running_limits(model: Model) -> RunningLimits:
    """The start-of-run bounds for :func:`check_running_state`, from the state now."""
    return RunningLimits(fastest_speed(model), domain_box(model))

"""External forcing of the momentum equation, Eq. (1): wind and water drag, Coriolis, tilt.

Units: m/s for velocities, Pa for stresses, N for forces, 1/s for the Coriolis parameter.

Wind and current are *fields*: a Python object that says how to evaluate the velocity at a
point and time. Analytic fields (uniform, Flato's vortex) are evaluated inside the compiled time
step from a kind code and a short parameter vector; a :class:`FunctionField` wraps any Python
function of (x, y, t) and is sampled at the particles from Python between batches of steps.
Gridded fields (:mod:`floedem.forcing.gridded`) hand the step two time records of a grid,
``records`` of shape (2, ny, nx, 2), and are interpolated bilinearly in space and linearly in
time at each particle inside the compiled step (:func:`gridded_pair`).

What the step reads of a field is its *window* (:meth:`Field.window`): a kind code, a parameter
vector, records and a lookup. A model makes one window per field and owns it, so fields are never
changed by a run and one field can serve any number of models. Every window passes the same
array types to the kernels (analytic fields pass small dummies, :func:`no_records`,
:func:`no_lookup`) so that numba compiles one signature whatever the kinds.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from floedem._jit import inline_kernel, kernel
from floedem.errors import InputError

EARTH_ROTATION_RATE = 7.2921e-5
"""Angular velocity of the Earth Omega (rad/s)."""


class FieldKind(enum.IntEnum):
    """How the step evaluates a velocity field (the code the kernels read)."""

    SAMPLED = 0  # sampled from Python into a per-particle array
    UNIFORM = 1
    VORTEX = 2
    GRIDDED = 3  # interpolated in compiled code from loaded records


class TiltKind(enum.IntEnum):
    """How the step evaluates the sea-surface tilt term of Eq. (1)."""

    NONE = 0
    GRADIENT = 1  # a uniform slope
    GEOSTROPHIC = 2  # from the current, f k x V_w
    SSH = 3  # the gradient of a gridded sea-surface height


class FieldStatus(enum.IntEnum):
    """What a forcing lookup found at a particle."""

    OK = 0
    OUTSIDE = 1  # the particle is outside the forcing grid
    NAN = 2  # the forcing is NaN there (land mask, missing data)
    TIME = 3  # the step's time is outside the two loaded records


# plain integers, as the compiled kernels compare them
FIELD_SAMPLED = int(FieldKind.SAMPLED)
FIELD_UNIFORM = int(FieldKind.UNIFORM)
FIELD_VORTEX = int(FieldKind.VORTEX)
FIELD_GRIDDED = int(FieldKind.GRIDDED)
TILT_NONE = int(TiltKind.NONE)
TILT_GRADIENT = int(TiltKind.GRADIENT)
TILT_GEOSTROPHIC = int(TiltKind.GEOSTROPHIC)
TILT_SSH = int(TiltKind.SSH)
STATUS_OK = int(FieldStatus.OK)
STATUS_OUTSIDE = int(FieldStatus.OUTSIDE)
STATUS_NAN = int(FieldStatus.NAN)
STATUS_TIME = int(FieldStatus.TIME)

FIELD_PARAMETER_COUNT = 16

# Slots of a gridded field's parameter vector (model times in s, plane coordinates in m).
GRID_T0 = 0
"""Time of the first of the two loaded records (s)."""
GRID_INV_DT = 1
"""1 / (time of the second record - time of the first) (1/s)."""
GRID_X0 = 2
"""x of index 0 of the grid the particle position is mapped to first (m)."""
GRID_INV_DX = 3
"""1 / its spacing in x (1/m)."""
GRID_Y0 = 4
GRID_INV_DY = 5
GRID_LOOKUP = 6
"""1 if that first grid is a lookup table of fractional source indices (lon/lat, projected and
curvilinear files), else 0."""
GRID_SCALE = 7
"""Factor applied to the interpolated pair (the SSH tilt puts -g here)."""
GRID_ROTATE = 8
"""1 if the pair (a, b) is turned to the plane's x/y at the particle, a e1 + b e2, with the unit
vectors e1, e2 of the file's components (east and north, or the file grid's axes) stored in the
lookup, else 0."""

GRID_SHARED = 9
"""1 on the SSH tilt's window when its grid is the current's (one CMEMS file gives both): the
step then maps each particle onto that grid once for both (:func:`gridded_pair_at`)."""
GRID_MAP_SLOTS = (GRID_X0, GRID_INV_DX, GRID_Y0, GRID_INV_DY, GRID_LOOKUP)
"""The slots that say how a plane point maps onto a grid."""

LOOKUP_CHANNELS = 6
"""A lookup node holds fi, fj (fractional source indices), then the plane unit vectors of the
file's first component (e1x, e1y) and second (e2x, e2y): east and north, or its grid's axes."""


TIME_SLACK = 1.0e-6
"""Relative slack on the time weight before a step counts as outside its two records."""


def no_records() -> np.ndarray:
    """Records passed by fields that are not gridded (shape of a 2 x 2 grid, never read)."""
    return np.zeros((2, 2, 2, 2))


def no_lookup() -> np.ndarray:
    """Lookup passed by fields and grids that need none (never read)."""
    return np.zeros((2, 2, LOOKUP_CHANNELS))


class ForcingProblem(enum.IntEnum):
    """Which forcing a particle's problem was found in (see :func:`record_forcing_problem`)."""

    WIND = 1
    CURRENT = 2
    TILT = 3


PROBLEM_WIND = int(ForcingProblem.WIND)
PROBLEM_CURRENT = int(ForcingProblem.CURRENT)
PROBLEM_TILT = int(ForcingProblem.TILT)
PROBLEM_CODE_BASE = 10
"""A forcing problem's code is PROBLEM_CODE_BASE * field + status (FieldStatus)."""


@kernel
def record_forcing_problem(problems, i, wind_status, cur_status, tilt_status, t, x, y):
    """Write the first forcing problem of particle i: (code, time, x, y) in ``problems[i]``."""
    if problems[i, 0] != 0.0:
        return
    if wind_status != STATUS_OK:
        code = PROBLEM_CODE_BASE * PROBLEM_WIND + wind_status
    elif cur_status != STATUS_OK:
        code = PROBLEM_CODE_BASE * PROBLEM_CURRENT + cur_status
    else:
        code = PROBLEM_CODE_BASE * PROBLEM_TILT + tilt_status
    problems[i, 0] = code
    problems[i, 1] = t
    problems[i, 2] = x
    problems[i, 3] = y


class StaticWindow:
    """The window of a field that never changes records: its kind, parameters and dummies.

    A window is what the compiled step reads of one field for a batch of steps: ``kind``, the
    parameter vector ``p``, ``records`` and ``lookup``. ``prepare(time)`` makes it ready for
    steps from ``time`` and returns until when it holds (s); a static window always holds.
    """

    def __init__(self, kind: int, p: np.ndarray) -> None:
        self.kind = int(kind)
        self.p = np.array(p, dtype=np.float64)
        self.records = no_records()
        self.lookup = no_lookup()

    def prepare(self, time: float) -> float:
        """Nothing to load; valid for ever."""
        return math.inf


def coriolis_parameter(latitude_degrees: float | np.ndarray) -> float | np.ndarray:
    """Coriolis parameter f = 2 Omega sin(latitude) (1/s)."""
    return 2.0 * EARTH_ROTATION_RATE * np.sin(np.radians(latitude_degrees))


@kernel
def vortex_velocity(
    x: float, y: float, x_centre: float, y_centre: float, angular_rate: float, circulation: float
) -> tuple[float, float]:
    """Flato's vortex W(r) = min(omega r, lambda / r) k x r/|r| (m/s), Eq. (11)."""
    dx = x - x_centre
    dy = y - y_centre
    r = math.sqrt(dx * dx + dy * dy)
    if r == 0.0:
        return 0.0, 0.0
    speed = min(angular_rate * r, circulation / r)
    return -speed * dy / r, speed * dx / r


@kernel
def bilinear(f00: float, f10: float, f01: float, f11: float, sx: float, sy: float) -> float:
    """Bilinear interpolant of four corner values at fractions (sx, sy) of a cell."""
    return (1.0 - sy) * ((1.0 - sx) * f00 + sx * f10) + sy * ((1.0 - sx) * f01 + sx * f11)


@kernel
def cell_of(a: float, n: int) -> tuple[int, float]:
    """Cell index k in [0, n - 2] and fraction a - k of a fractional index a in [0, n - 1]."""
    k = min(int(a), n - 2)
    return k, a - k


@kernel
def lookup_value(lookup: np.ndarray, i: int, j: int, sx: float, sy: float, k: int) -> float:
    """Channel k of the lookup table, interpolated bilinearly in cell (i, j)."""
    return bilinear(
        lookup[j, i, k], lookup[j, i + 1, k], lookup[j + 1, i, k], lookup[j + 1, i + 1, k], sx, sy
    )


@inline_kernel
def grid_position(
    p: np.ndarray, lookup: np.ndarray, nx: int, ny: int, x: float, y: float
) -> tuple[float, float, bool, int, int, float, float]:
    """Fractional index (fi, fj) on an nx x ny source grid of the plane point (x, y) (m).

    A plane grid maps (x, y) affinely; other grids (lon/lat, projected, curvilinear) map it
    affinely onto a fine lookup table of fractional source indices, interpolated bilinearly.
    Returns (fi, fj, inside, and the lookup cell and fractions, for :func:`lookup_value`);
    inside is False off the grid.
    """
    ax = (x - p[GRID_X0]) * p[GRID_INV_DX]
    ay = (y - p[GRID_Y0]) * p[GRID_INV_DY]
    i = 0
    j = 0
    sx = 0.0
    sy = 0.0
    if p[GRID_LOOKUP] != 0.0:
        ly = lookup.shape[0]
        lx = lookup.shape[1]
        if not (0.0 <= ax <= lx - 1 and 0.0 <= ay <= ly - 1):
            return 0.0, 0.0, False, i, j, sx, sy
        i, sx = cell_of(ax, lx)
        j, sy = cell_of(ay, ly)
        ax = lookup_value(lookup, i, j, sx, sy, 0)
        ay = lookup_value(lookup, i, j, sx, sy, 1)
    inside = 0.0 <= ax <= nx - 1 and 0.0 <= ay <= ny - 1
    return ax, ay, inside, i, j, sx, sy


@inline_kernel
def gridded_pair(
    p: np.ndarray, records: np.ndarray, lookup: np.ndarray, x: float, y: float, t: float
) -> tuple[float, float, int]:
    """Two-component gridded quantity at (x, y) (m), time t (s), times p[GRID_SCALE], and a status.

    Bilinear in space between the four nodes around the point, linear in time between the two
    records of ``records`` (shape (2, ny, nx, 2)); pairs along east/north or a file grid's
    axes are then turned to the plane's x/y (p[GRID_ROTATE]). Outside the grid, outside the
    records' times or on NaN data the value is 0 and the status says why.
    """
    where = grid_position(p, lookup, records.shape[2], records.shape[1], x, y)
    return gridded_pair_at(p, records, lookup, where, t)


@inline_kernel
def gridded_pair_at(
    p: np.ndarray, records: np.ndarray, lookup: np.ndarray, where: tuple, t: float
) -> tuple[float, float, int]:
    """:func:`gridded_pair` at a point already mapped onto the grid (``where``, from
    :func:`grid_position`), so that two fields on one grid map it once."""
    ny = records.shape[1]
    nx = records.shape[2]
    fi, fj, inside, li, lj, lsx, lsy = where
    if not inside:
        return 0.0, 0.0, STATUS_OUTSIDE
    status = STATUS_OK
    w = (t - p[GRID_T0]) * p[GRID_INV_DT]
    if w < -TIME_SLACK or w > 1.0 + TIME_SLACK:
        status = STATUS_TIME
    w = min(max(w, 0.0), 1.0)
    i, sx = cell_of(fi, nx)
    j, sy = cell_of(fj, ny)
    r = records
    a0 = bilinear(
        r[0, j, i, 0], r[0, j, i + 1, 0], r[0, j + 1, i, 0], r[0, j + 1, i + 1, 0], sx, sy
    )
    a1 = bilinear(
        r[1, j, i, 0], r[1, j, i + 1, 0], r[1, j + 1, i, 0], r[1, j + 1, i + 1, 0], sx, sy
    )
    b0 = bilinear(
        r[0, j, i, 1], r[0, j, i + 1, 1], r[0, j + 1, i, 1], r[0, j + 1, i + 1, 1], sx, sy
    )
    b1 = bilinear(
        r[1, j, i, 1], r[1, j, i + 1, 1], r[1, j + 1, i, 1], r[1, j + 1, i + 1, 1], sx, sy
    )
    a = p[GRID_SCALE] * ((1.0 - w) * a0 + w * a1)
    b = p[GRID_SCALE] * ((1.0 - w) * b0 + w * b1)
    if math.isnan(a) or math.isnan(b):
        return 0.0, 0.0, STATUS_NAN
    if p[GRID_ROTATE] != 0.0:
        ex = lookup_value(lookup, li, lj, lsx, lsy, 2)
        ey = lookup_value(lookup, li, lj, lsx, lsy, 3)
        nx_ = lookup_value(lookup, li, lj, lsx, lsy, 4)
        ny_ = lookup_value(lookup, li, lj, lsx, lsy, 5)
        return a * ex + b * nx_, a * ey + b * ny_, status
    return a, b, status


@kernel
def field_velocity(
    kind: int, p: np.ndarray, sampled: np.ndarray, i: int, x: float, y: float
) -> tuple[float, float]:
    """Velocity of an analytic or sampled wind or current field at particle ``i`` at (x, y) (m/s).

    Gridded fields are evaluated by :func:`gridded_pair` instead (see
    :func:`floedem.integrate.advance_particles`), which keeps this analytic path small enough
    to be inlined in the particle loop.
    """
    if kind == FIELD_UNIFORM:
        return p[0], p[1]
    if kind == FIELD_VORTEX:
        return vortex_velocity(x, y, p[0], p[1], p[2], p[3])
    return sampled[i, 0], sampled[i, 1]


@kernel
def tilt_acceleration(
    kind: int, p: np.ndarray, coriolis: float, current_u: float, current_v: float
) -> tuple[float, float]:
    """Sea-surface tilt acceleration -g grad(xi) (m/s^2), Eq. (1), of the non-gridded modes.

    Geostrophic tilt uses g grad(xi) = -f k x V_w, so -g grad(xi) = f k x V_w. SSH tilt
    (TILT_SSH) is -g grad(xi) interpolated by :func:`gridded_pair`, with p[GRID_SCALE] = -g.
    """
    if kind == TILT_GRADIENT:
        return p[0], p[1]
    if kind == TILT_GEOSTROPHIC:
        return -coriolis * current_v, coriolis * current_u
    return 0.0, 0.0


class Field:
    """A velocity field (wind or current) of (x, y, t)."""

    kind: int = FIELD_SAMPLED

    def parameters(self) -> np.ndarray:
        """The parameter vector the compiled kernel reads."""
        return np.zeros(FIELD_PARAMETER_COUNT)

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        """Velocity (m/s) at points (x, y) (m) and time t (s), shape (n, 2)."""
        raise NotImplementedError

    @property
    def refresh_interval(self) -> float | None:
        """Seconds between samplings from Python, or None if evaluated in compiled code."""
        return None

    def describe(self) -> dict:
        """A JSON-serialisable description, for output metadata."""
        return {"type": type(self).__name__}

    def window(self) -> StaticWindow:
        """A new window of this field for one model (see :class:`StaticWindow`)."""
        return StaticWindow(self.kind, self.parameters())


@dataclass(frozen=True)
class UniformField(Field):
    """A velocity constant in space and time (m/s)."""

    u: float = 0.0
    v: float = 0.0
    kind = FIELD_UNIFORM

    def __post_init__(self) -> None:
        _require_finite("UniformField", u=self.u, v=self.v)

    def parameters(self) -> np.ndarray:
        p = np.zeros(FIELD_PARAMETER_COUNT)
        p[:2] = self.u, self.v
        return p

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        out = np.empty((np.size(x), 2))
        out[:, 0] = self.u
        out[:, 1] = self.v
        return out

    def describe(self) -> dict:
        return {"type": "uniform", "u": self.u, "v": self.v}


@dataclass(frozen=True)
class VortexField(Field):
    """Flato's (1993) vortex, Eq. (11): solid-body rotation inside, 1/r decay outside.

    Attributes:
        x_centre, y_centre: vortex centre (m).
        angular_rate: omega (1/s), the rotation rate of the core.
        circulation: lambda (m^2/s), the strength of the 1/r outer part.
    """

    x_centre: float = 250.0e3
    y_centre: float = 200.0e3
    angular_rate: float = 0.5e-3
    circulation: float = 8.0e5
    kind = FIELD_VORTEX

    def __post_init__(self) -> None:
        _require_finite(
            "VortexField",
            x_centre=self.x_centre,
            y_centre=self.y_centre,
            angular_rate=self.angular_rate,
            circulation=self.circulation,
        )
        if self.circulation < 0 or self.angular_rate < 0:
            raise InputError(
                "VortexField: angular_rate and circulation must be >= 0 "
                f"(got {self.angular_rate}, {self.circulation}); reverse the sense by swapping "
                "the sign of both velocity components instead"
            )

    def parameters(self) -> np.ndarray:
        p = np.zeros(FIELD_PARAMETER_COUNT)
        p[:4] = self.x_centre, self.y_centre, self.angular_rate, self.circulation
        return p

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        dx = np.asarray(x, dtype=float) - self.x_centre
        dy = np.asarray(y, dtype=float) - self.y_centre
        r = np.hypot(dx, dy)
        with np.errstate(divide="ignore", invalid="ignore"):
            speed = np.minimum(self.angular_rate * r, self.circulation / r)
            out = np.stack([-speed * dy / r, speed * dx / r], axis=-1)
        out[r == 0] = 0.0
        return out.reshape(-1, 2)

    def describe(self) -> dict:
        return {
            "type": "vortex",
            "x_centre": self.x_centre,
            "y_centre": self.y_centre,
            "angular_rate": self.angular_rate,
            "circulation": self.circulation,
        }


class FunctionField(Field):
    """Any user function ``func(x, y, t) -> (u, v)`` over arrays (m, m, s -> m/s).

    The function is sampled at the particle positions from Python at the start of every batch
    of steps; a :class:`~floedem.simulation.Simulation` cuts batches so that this happens at
    least every ``refresh_interval`` seconds of simulated time (default 0: every step).
    """

    kind = FIELD_SAMPLED

    def __init__(
        self,
        func: Callable[[np.ndarray, np.ndarray, float], tuple[np.ndarray, np.ndarray]],
        refresh_interval: float | None = 0.0,
    ) -> None:
        if not callable(func):
            raise InputError(f"FunctionField: func must be callable, got {type(func).__name__}")
        if refresh_interval is None or refresh_interval < 0 or not math.isfinite(refresh_interval):
            raise InputError(
                f"FunctionField: refresh_interval must be a finite number >= 0 s, got "
                f"{refresh_interval!r}"
            )
        self.func = func
        self._refresh = float(refresh_interval)

    @property
    def refresh_interval(self) -> float:
        return self._refresh

    def sample(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        u, v = self.func(np.asarray(x), np.asarray(y), float(t))
        n = np.size(x)
        out = np.empty((n, 2))
        out[:, 0] = np.broadcast_to(np.asarray(u, dtype=float), (n,))
        out[:, 1] = np.broadcast_to(np.asarray(v, dtype=float), (n,))
        if not np.isfinite(out).all():
            raise InputError(f"FunctionField: {self.func!r} returned NaN or infinite velocity")
        return out

    def describe(self) -> dict:
        return {"type": "function", "name": getattr(self.func, "__name__", repr(self.func))}


class Tilt:
    """The sea-surface tilt term -g grad(xi) of Eq. (1), as the step reads it.

    A tilt gives each model a window (:class:`StaticWindow`, or a gridded one) whose kind
    code is a :class:`TiltKind`.
    """

    def window(self, gravity: float) -> StaticWindow:
        """A new window of this tilt for one model, with gravity g (m/s^2)."""
        raise NotImplementedError

    def describe(self) -> dict:
        """A JSON-serialisable description, for output metadata."""
        return {"type": type(self).__name__}


@dataclass(frozen=True)
class SurfaceTilt(Tilt):
    """Sea-surface tilt term -g grad(xi) of Eq. (1).

    Attributes:
        mode: "none", "gradient" (a given, uniform grad(xi)) or "geostrophic"
            (g grad(xi) = -f k x V_w, the tilt that balances a geostrophic current).
        gradient: (d xi/dx, d xi/dy) (-), used when mode is "gradient".
    """

    mode: str = "none"
    gradient: tuple[float, float] = (0.0, 0.0)

    def __post_init__(self) -> None:
        if self.mode not in ("none", "gradient", "geostrophic"):
            raise InputError(
                f"SurfaceTilt.mode: {self.mode!r}; allowed 'none', 'gradient', 'geostrophic'"
            )
        _require_finite("SurfaceTilt", gradient_x=self.gradient[0], gradient_y=self.gradient[1])

    def window(self, gravity: float) -> StaticWindow:
        """Kind code and parameter vector (the acceleration -g grad(xi) for 'gradient')."""
        p = np.zeros(FIELD_PARAMETER_COUNT)
        if self.mode == "gradient":
            p[0] = -gravity * self.gradient[0]
            p[1] = -gravity * self.gradient[1]
            return StaticWindow(TILT_GRADIENT, p)
        if self.mode == "geostrophic":
            return StaticWindow(TILT_GEOSTROPHIC, p)
        return StaticWindow(TILT_NONE, p)

    def describe(self) -> dict:
        """A JSON-serialisable description, for output metadata."""
        return {"mode": self.mode, "gradient": list(self.gradient)}


def _require_finite(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not math.isfinite(value):
            raise InputError(f"{owner}.{name}: {value!r}; must be a finite number")

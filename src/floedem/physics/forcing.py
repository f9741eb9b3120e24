"""External forcing of the momentum equation, Eq. (1): wind and water drag, Coriolis, tilt.

Units: m/s for velocities, Pa for stresses, N for forces, 1/s for the Coriolis parameter.

Wind and current are *fields*: a Python object that says how to evaluate the velocity at a
point and time. Analytic fields (uniform, Flato's vortex) are evaluated inside the compiled time
step from a kind code and a short parameter vector; a :class:`FunctionField` wraps any Python
function of (x, y, t) and is sampled at the particles from Python between batches of steps.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from floedem._jit import kernel
from floedem.errors import InputError

EARTH_ROTATION_RATE = 7.2921e-5
"""Angular velocity of the Earth Omega (rad/s)."""

FIELD_SAMPLED = 0
FIELD_UNIFORM = 1
FIELD_VORTEX = 2

TILT_NONE = 0
TILT_GRADIENT = 1
TILT_GEOSTROPHIC = 2

FIELD_PARAMETER_COUNT = 6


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
def field_velocity(
    kind: int, p: np.ndarray, sampled: np.ndarray, i: int, x: float, y: float
) -> tuple[float, float]:
    """Velocity of a wind or current field at particle ``i`` at (x, y) (m/s)."""
    if kind == FIELD_UNIFORM:
        return p[0], p[1]
    if kind == FIELD_VORTEX:
        return vortex_velocity(x, y, p[0], p[1], p[2], p[3])
    return sampled[i, 0], sampled[i, 1]


@kernel
def drag_rate(density_times_coefficient: float, area: float, du: float, dv: float) -> float:
    """Linearised drag rate A rho C |V_rel| (kg/s) of the stress rho C |V_rel| V_rel, Eq. (1)."""
    return density_times_coefficient * area * math.sqrt(du * du + dv * dv)


@kernel
def tilt_acceleration(
    kind: int, p: np.ndarray, coriolis: float, current_u: float, current_v: float
) -> tuple[float, float]:
    """Sea-surface tilt acceleration -g grad(xi) (m/s^2), Eq. (1).

    Geostrophic tilt uses g grad(xi) = -f k x V_w, so -g grad(xi) = f k x V_w.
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


@dataclass(frozen=True)
class SurfaceTilt:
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

    def kernel_arguments(self, gravity: float) -> tuple[int, np.ndarray]:
        """Kind code and parameter vector (the acceleration -g grad(xi) for 'gradient')."""
        p = np.zeros(FIELD_PARAMETER_COUNT)
        if self.mode == "gradient":
            p[0] = -gravity * self.gradient[0]
            p[1] = -gravity * self.gradient[1]
            return TILT_GRADIENT, p
        if self.mode == "geostrophic":
            return TILT_GEOSTROPHIC, p
        return TILT_NONE, p


def _require_finite(owner: str, **values: float) -> None:
    for name, value in values.items():
        if not math.isfinite(value):
            raise InputError(f"{owner}.{name}: {value!r}; must be a finite number")

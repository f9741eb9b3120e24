"""Particle state as a struct of arrays.

Each particle is a disk that stands for an assembly of floes (Li et al. 2014, Sec. 2.3): its
diameter D, concentration N (the fraction of the disk covered by floes) and mean floe
thickness h may change, its mass m never does, and m = rho_i h N pi D^2 / 4 always holds. Its
undeformed width W is the diameter it had before any ridging: the width of the strip of ice
whose load it carries, which ridging shortens along the load but does not narrow (docs/model.md,
Sec. 4).

Units: m, m/s, rad/s, kg. Positions have shape (n, 2); all other per-particle arrays (n,).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from floedem.errors import InputError
from floedem.parameters import ICE_DENSITY

_FLOAT_FIELDS = (
    "position",
    "velocity",
    "angular_velocity",
    "mass",
    "diameter",
    "concentration",
    "thickness",
    "width",
)
_THERMO_FIELDS = ("snow_depth", "surface_temperature")
"""Arrays only the thermodynamics changes (zero snow and NaN, not yet computed, without it)."""


def particle_mass(
    thickness: np.ndarray, concentration: np.ndarray, diameter: np.ndarray, ice_density: float
) -> np.ndarray:
    """Mass m = rho_i h N pi D^2 / 4 of a particle (kg), Sec. 2.3."""
    return ice_density * thickness * concentration * (math.pi / 4.0) * diameter**2


@dataclass
class ParticleState:
    """Positions, velocities and floe properties of all particles.

    Attributes:
        position: (n, 2) particle centres (m).
        velocity: (n, 2) velocities (m/s).
        angular_velocity: (n,) spin about the vertical (rad/s).
        mass: (n,) masses (kg), constant in time.
        diameter: (n,) particle diameters D (m); they only shrink.
        concentration: (n,) ice concentration N (-), 0 < N <= N_max.
        thickness: (n,) mean floe thickness h (m).
        active: (n,) False once a particle has left through an open boundary (or, with mass
            0, been crushed into a neighbour).
        width: (n,) undeformed width W (m), the diameter before any ridging; default D.
        snow_depth: (n,) snow on the floes h_s (m), default 0; only the thermodynamics
            changes it (:mod:`floedem.thermodynamics`).
        surface_temperature: (n,) the floes' top surface temperature T_s (K); NaN until the
            thermodynamics computes it.
    """

    position: np.ndarray
    velocity: np.ndarray
    angular_velocity: np.ndarray
    mass: np.ndarray
    diameter: np.ndarray
    concentration: np.ndarray
    thickness: np.ndarray
    active: np.ndarray = field(default=None)  # type: ignore[assignment]
    width: np.ndarray = field(default=None)  # type: ignore[assignment]
    snow_depth: np.ndarray = field(default=None)  # type: ignore[assignment]
    surface_temperature: np.ndarray = field(default=None)  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.width is None:
            self.width = np.array(self.diameter, dtype=np.float64, copy=True)
        n = len(self.mass)
        if self.snow_depth is None:
            self.snow_depth = np.zeros(n)
        if self.surface_temperature is None:
            self.surface_temperature = np.full(n, np.nan)
        for name in (*_FLOAT_FIELDS, *_THERMO_FIELDS):
            setattr(self, name, np.ascontiguousarray(getattr(self, name), dtype=np.float64))
        n = len(self.mass)
        if self.active is None:
            self.active = np.ones(n, dtype=np.bool_)
        self.active = np.ascontiguousarray(self.active, dtype=np.bool_)

    @property
    def size(self) -> int:
        """Number of particles, including those that have left."""
        return len(self.mass)

    @classmethod
    def from_floes(
        cls,
        position: np.ndarray,
        diameter: float | np.ndarray,
        concentration: float | np.ndarray,
        thickness: float | np.ndarray,
        ice_density: float = ICE_DENSITY,
        velocity: np.ndarray | None = None,
    ) -> ParticleState:
        """Build a state at rest (or with ``velocity``), the mass following from D, N and h."""
        position = np.asarray(position, dtype=np.float64).reshape(-1, 2)
        n = len(position)
        diameter = np.broadcast_to(np.asarray(diameter, dtype=np.float64), (n,)).copy()
        concentration = np.broadcast_to(np.asarray(concentration, dtype=np.float64), (n,)).copy()
        thickness = np.broadcast_to(np.asarray(thickness, dtype=np.float64), (n,)).copy()
        if velocity is None:
            velocity = np.zeros((n, 2))
        return cls(
            position=position.copy(),
            velocity=np.asarray(velocity, dtype=np.float64).reshape(n, 2).copy(),
            angular_velocity=np.zeros(n),
            mass=particle_mass(thickness, concentration, diameter, ice_density),
            diameter=diameter,
            concentration=concentration,
            thickness=thickness,
        )

    def output_fields(self) -> dict[str, np.ndarray]:
        """Per-particle output fields (x, y, u, v, diameter, concentration, thickness, mass),
        NaN for particles that have left the model."""
        fields = {
            "x": self.position[:, 0],
            "y": self.position[:, 1],
            "u": self.velocity[:, 0],
            "v": self.velocity[:, 1],
            "diameter": self.diameter,
            "concentration": self.concentration,
            "thickness": self.thickness,
            "mass": self.mass,
        }
        return {k: np.where(self.active, v, np.nan) for k, v in fields.items()}

    def copy(self) -> ParticleState:
        """A deep copy."""
        return ParticleState(
            **{
                name: getattr(self, name).copy()
                for name in (*_FLOAT_FIELDS, *_THERMO_FIELDS, "active")
            }
        )

    def validate(self, ice_density: float, max_concentration: float) -> None:
        """Raise :class:`InputError` naming the field and allowed range of any bad value."""
        n = self.size
        shapes = {"position": (n, 2), "velocity": (n, 2)}
        for name in _FLOAT_FIELDS:
            values = getattr(self, name)
            expected = shapes.get(name, (n,))
            if values.shape != expected:
                raise InputError(f"{name}: shape {values.shape}, expected {expected}")
            bad = ~np.isfinite(values)
            if bad.any():
                i = int(np.argwhere(bad)[0][0])
                raise InputError(f"{name}: NaN or infinite value at particle {i}; must be finite")
        for name in ("active", *_THERMO_FIELDS):
            if getattr(self, name).shape != (n,):
                raise InputError(f"{name}: shape {getattr(self, name).shape}, expected ({n},)")
        snow = self.snow_depth
        _check_range("snow_depth", snow, ">= 0 m, finite", np.isfinite(snow) & (snow >= 0))
        ts = self.surface_temperature
        _check_range(
            "surface_temperature", ts, "> 0 K (or NaN: not yet computed)", np.isnan(ts) | (ts > 0)
        )
        _check_range("diameter", self.diameter, "> 0 m", self.diameter > 0)
        _check_range(
            "width",
            self.width,
            ">= the particle's diameter (the undeformed width; D only shrinks)",
            self.width >= self.diameter * (1.0 - 1e-12),
        )
        _check_range("thickness", self.thickness, "> 0 m", self.thickness > 0)
        _check_range(
            "concentration",
            self.concentration,
            f"in (0, {max_concentration}] (N_max)",
            (self.concentration > 0) & (self.concentration <= max_concentration),
        )
        _check_range("mass", self.mass, "> 0 kg", self.mass > 0)
        expected_mass = particle_mass(
            self.thickness, self.concentration, self.diameter, ice_density
        )
        rel = np.abs(self.mass - expected_mass) / expected_mass
        if (rel > 1e-9).any():
            i = int(np.argmax(rel))
            raise InputError(
                f"mass: particle {i} has m = {self.mass[i]:.6g} kg but rho_i h N pi D^2/4 = "
                f"{expected_mass[i]:.6g} kg; mass must equal it (relative 1e-9)"
            )


def _check_range(name: str, values: np.ndarray, allowed: str, ok: np.ndarray) -> None:
    if not ok.all():
        i = int(np.argmin(ok))
        raise InputError(f"{name}: {values[i]:.6g} at particle {i}; allowed range {allowed}")

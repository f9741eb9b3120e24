"""The forcing a model holds: wind, current, sea-surface tilt and Coriolis, ready for the step.

Units: SI (m/s, 1/s, s). :class:`ExternalForcing` takes the user's fields, checks them against
the particles once, owns one *window* per field (the records and parameters the compiled step
reads; see :class:`floedem.forcing.fields.StaticWindow`), and before each batch of steps
``prepare(time)`` loads what the batch needs and returns until when it holds. ``arrays()``
hands the step a :class:`ForcingArrays`; the compiled step
(:func:`floedem.integrate.advance_particles`) takes its fields as positional arguments in this
order (numba passes them as a plain tuple), which ``tests/forcing/test_external.py`` checks
against the kernel's own argument names. Problems the step met (a particle off the grid, NaN
data) come back as an error from :meth:`ExternalForcing.problem`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from floedem.errors import InputError
from floedem.forcing.fields import (
    FIELD_GRIDDED,
    GRID_MAP_SLOTS,
    GRID_SHARED,
    PROBLEM_CODE_BASE,
    PROBLEM_CURRENT,
    PROBLEM_TILT,
    PROBLEM_WIND,
    TILT_SSH,
    Field,
    SurfaceTilt,
    Tilt,
    UniformField,
)
from floedem.forcing.gridded import GriddedField, SeaSurfaceHeightTilt
from floedem.setup.projection import MapProjection

ROLES = ("wind", "current", "tilt")
"""The forcing's fields, in the order of the step's arguments."""


class ForcingArrays(NamedTuple):
    """The forcing of one batch of steps, as the kernels read it."""

    wind_kind: int  # FieldKind of the wind
    wind_p: np.ndarray  # its parameter vector
    wind_s: np.ndarray  # (n, 2) per-particle samples (FieldKind.SAMPLED)
    wind_g: np.ndarray  # gridded records (GRIDDED; a dummy otherwise)
    wind_l: np.ndarray  # gridded lookup table (GRIDDED; a dummy otherwise)
    cur_kind: int  # the same for the ocean current
    cur_p: np.ndarray
    cur_s: np.ndarray
    cur_g: np.ndarray
    cur_l: np.ndarray
    tilt_kind: int  # TiltKind of the sea-surface tilt
    tilt_p: np.ndarray
    tilt_g: np.ndarray
    tilt_l: np.ndarray
    coriolis: np.ndarray  # f per particle (1/s)
    problems: np.ndarray  # first forcing problem per particle (gridded fields; else 1 row)


class ExternalForcing:
    """Wind, current, tilt and Coriolis of one model, with the records its steps read.

    Args:
        wind, current: velocity fields (m/s); default at rest.
        tilt: a :class:`SurfaceTilt` or :class:`SeaSurfaceHeightTilt`; default none.
        coriolis: f (1/s), one value or one per particle, or "latitude" (2 Omega sin(latitude)
            of each particle from ``projection``, refreshed at every :meth:`prepare`).
        position, active: the particles (m), to check that gridded fields cover them.
        gravity: g (m/s^2), for the tilt.
        projection: the model's map projection (None for the idealised cases).
    """

    def __init__(
        self,
        wind: Field | None,
        current: Field | None,
        tilt: Tilt | None,
        coriolis: float | np.ndarray | str,
        position: np.ndarray,
        active: np.ndarray,
        gravity: float,
        projection: MapProjection | None = None,
    ) -> None:
        self.wind = wind if wind is not None else UniformField()
        self.current = current if current is not None else UniformField()
        self.tilt = tilt if tilt is not None else SurfaceTilt()
        for name, value in (("wind", self.wind), ("current", self.current)):
            if not isinstance(value, Field):
                raise InputError(f"{name}: expected a floedem Field, got {type(value).__name__}")
        if not isinstance(self.tilt, Tilt):
            raise InputError(
                "tilt: expected a SurfaceTilt or SeaSurfaceHeightTilt, got "
                f"{type(self.tilt).__name__}"
            )
        self.projection = projection
        self.gravity = float(gravity)
        n = len(position)
        self.coriolis_from_latitude = isinstance(coriolis, str)
        self.coriolis = _coriolis_array(coriolis, position, projection)
        self._check_gridded(position, active)
        self.windows = {
            "wind": self.wind.window(),
            "current": self.current.window(),
            "tilt": self.tilt.window(self.gravity),
        }
        _share_grid(self.windows["current"], self.windows["tilt"])
        # per-particle samples only for fields sampled from Python (one row for the others),
        # per-particle problems only for gridded fields (the only ones that have any)
        self.samples = {
            role: np.zeros((n if f.refresh_interval is not None else 1, 2))
            for role, f in (("wind", self.wind), ("current", self.current))
        }
        self.problems = np.zeros((n if self.gridded() else 1, 4))

    def replaced(self, position: np.ndarray, active: np.ndarray, **fields) -> ExternalForcing:
        """A new forcing with some of ``wind``, ``current``, ``tilt`` replaced (checked anew)."""
        unknown = set(fields) - set(ROLES)
        if unknown:
            raise InputError(f"forcing: unknown field(s) {sorted(unknown)}; allowed {ROLES}")
        chosen = {role: fields.get(role, getattr(self, role)) for role in ROLES}
        coriolis = "latitude" if self.coriolis_from_latitude else self.coriolis.copy()
        return ExternalForcing(
            **chosen,
            coriolis=coriolis,
            position=position,
            active=active,
            gravity=self.gravity,
            projection=self.projection,
        )

    # -------------------------------------------------------------------- gridded fields --
    def gridded(self) -> list[tuple[str, GriddedField]]:
        """The gridded fields (wind, current, SSH tilt) with their roles."""
        out = [(role, f) for role, f in (("wind", self.wind), ("current", self.current))]
        out = [(role, f) for role, f in out if isinstance(f, GriddedField)]
        if isinstance(self.tilt, SeaSurfaceHeightTilt):
            out.append(("tilt", self.tilt.field))
        return out

    def _check_gridded(self, position: np.ndarray, active: np.ndarray) -> None:
        gridded = self.gridded()
        for role, f in gridded:
            if f.field_kind == "ssh" and role != "tilt":
                raise InputError(
                    f"{role}: an SSH field is not a velocity; pass it as "
                    "tilt=SeaSurfaceHeightTilt(...)"
                )
            if f.projection is not None and f.projection != self.projection:
                raise InputError(
                    f"{role}: the forcing files were indexed with projection {f.projection}, the "
                    f"model has {self.projection}; pass the same projection= to both"
                )
        origins = {str(f.origin) for _, f in gridded}
        if len(origins) > 1:
            raise InputError(
                "gridded forcing: wind, current and SSH start at different times "
                f"({', '.join(sorted(origins))}); pass the same origin= to each from_files"
            )
        for role, f in gridded:
            covered = f.covers(*position.T) | ~active
            if not covered.all():
                k = int(np.flatnonzero(~covered)[0])
                raise InputError(
                    f"{role}: {int((~covered).sum())} particles at the start lie outside the "
                    f"forcing grid of {f.file_summary()} ({f.extent_text()}), e.g. one at "
                    f"{f.where_text(*position[k])}; the grid must cover the ice"
                )

    def check_time(self, time: float) -> None:
        """InputError unless every gridded field's records cover model time ``time`` (s)."""
        for _, f in self.gridded():
            f.check_time(time)

    def next_record_time(self, time: float) -> float | None:
        """First record time of a gridded field after ``time`` (s), or None."""
        times = [f.next_record_time(time) for _, f in self.gridded()]
        times = [t for t in times if t is not None]
        return min(times) if times else None

    @property
    def sampling_interval(self) -> float | None:
        """Shortest refresh interval of the fields sampled from Python (s), or None."""
        intervals = [f.refresh_interval for f in (self.wind, self.current)]
        intervals = [i for i in intervals if i is not None]
        return min(intervals) if intervals else None

    # ------------------------------------------------------------------------ the step --
    def prepare(self, time: float, position: np.ndarray, sample: bool = True) -> float:
        """Make the forcing ready for steps from ``time`` (s) with the particles at
        ``position``; returns until when the loaded records hold (s).

        Loads the gridded records, refreshes f from latitude, and (with ``sample``) samples
        the fields evaluated in Python at the particles.
        """
        until = math.inf
        for window in self.windows.values():
            until = min(until, window.prepare(time))
        if self.coriolis_from_latitude:
            self.coriolis[:] = self.projection.coriolis(*position.T)
        if sample:
            for role in ("wind", "current"):
                field = getattr(self, role)
                if field.refresh_interval is not None:
                    self.samples[role][:] = field.sample(*position.T, time)
        return until

    def arrays(self) -> ForcingArrays:
        """What the step reads, in the order of its arguments."""
        w, c, t = (self.windows[role] for role in ROLES)
        return ForcingArrays(
            w.kind,
            w.p,
            self.samples["wind"],
            w.records,
            w.lookup,
            c.kind,
            c.p,
            self.samples["current"],
            c.records,
            c.lookup,
            t.kind,
            t.p,
            t.records,
            t.lookup,
            self.coriolis,
            self.problems,
        )

    def problem(self) -> InputError | None:
        """The first forcing problem the last steps met (an error to raise), or None; clears
        the record."""
        problems = self.problems
        bad = np.flatnonzero(problems[:, 0] != 0.0)
        if bad.size == 0:
            return None
        k = bad[np.argmin(problems[bad, 1])]
        code = int(problems[k, 0])
        role = {PROBLEM_WIND: "wind", PROBLEM_CURRENT: "current", PROBLEM_TILT: "tilt"}[
            code // PROBLEM_CODE_BASE
        ]
        field = dict(self.gridded()).get(role)
        t, x, y = problems[k, 1:]
        problems[:] = 0.0
        if field is None:
            return InputError(f"{role}: forcing problem {code} at t = {t} s, x = {x}, y = {y} m")
        return InputError(field.problem_message(code % PROBLEM_CODE_BASE, t, x, y, bad.size))

    def velocity(self, role: str, position: np.ndarray, time: float) -> np.ndarray:
        """The wind or current (m/s) at ``position`` (n, 2) (m) and ``time`` (s), as the step
        reads it (gridded fields through this forcing's own window)."""
        field = getattr(self, role)
        if isinstance(field, GriddedField):
            return self.windows[role].sample(*position.T, time)
        return field.sample(*position.T, time)

    def describe(self) -> dict:
        """JSON-serialisable description, for output metadata."""
        return {
            "wind": self.wind.describe(),
            "current": self.current.describe(),
            "tilt": self.tilt.describe(),
            "coriolis_range": [float(self.coriolis.min()), float(self.coriolis.max())],
        }


def _coriolis_array(
    coriolis: float | np.ndarray | str, position: np.ndarray, projection: MapProjection | None
) -> np.ndarray:
    """f per particle (1/s) from a number, an array or "latitude"."""
    if isinstance(coriolis, str):
        if coriolis != "latitude":
            raise InputError(
                f"coriolis: {coriolis!r}; allowed a number (1/s), one per particle, or 'latitude'"
            )
        if projection is None:
            raise InputError("coriolis = 'latitude' needs projection= (a MapProjection)")
        coriolis = projection.coriolis(*position.T)
    n = len(position)
    if np.ndim(coriolis) > 1 or np.size(coriolis) not in (1, n):
        raise InputError(
            f"coriolis: {np.size(coriolis)} values for {n} particles; give one or one each (1/s)"
        )
    out = np.broadcast_to(np.asarray(coriolis, dtype=np.float64), (n,)).copy()
    if not np.isfinite(out).all():
        raise InputError("coriolis: must be finite (1/s)")
    return out


def _share_grid(current, tilt) -> None:
    """Mark the SSH tilt's window when it lies on the current's grid (the same mapping of the
    plane onto the same grid), so that the step maps each particle once for both; the values
    are the same bits either way."""
    if tilt.kind != TILT_SSH or current.kind != FIELD_GRIDDED:
        return
    same = current.records.shape == tilt.records.shape and all(
        current.p[k] == tilt.p[k] for k in GRID_MAP_SLOTS
    )
    if same and (current.lookup is tilt.lookup or np.array_equal(current.lookup, tilt.lookup)):
        tilt.p[GRID_SHARED] = 1.0

"""The model: particle state, physics, boundaries and forcing, and how to step it. Units: SI.

A :class:`Model` knows *what* is simulated; a :class:`floedem.simulation.Simulation` knows *how
long* and *what to record*. ``Model.step`` advances a batch of steps in compiled code.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numba
import numpy as np
from pydantic import ValidationError

from floedem.bonds import BondTable, stiffest_bond
from floedem.boundaries import OpenBoundary, Walls, open_boundary_table
from floedem.errors import FloedemWarning, InputError, StabilityError
from floedem.forcing.external import ExternalForcing
from floedem.forcing.fields import Field, Tilt
from floedem.integrate import (
    REBUILD_OVERFLOW,
    STEP_STALE_DT,
    contact_forces,
    run_steps,
    touching_pairs,
    work_arrays,
)
from floedem.neighbours import ContactLists, rebuild_lists
from floedem.parameters import ModelParameters, kernel_constants
from floedem.physics.stability import NO_PARTNER, stiffest_candidate
from floedem.physics.timestep import (
    CLOSE_PACKED_MODE_FACTOR,
    COARSE_STEPS_PER_CONTACT,
    DEFAULT_STEPS_PER_CONTACT,
    STIFFNESS_MARGIN,
    binary_contact_time,
    stability_limit,
)
from floedem.setup.projection import MapProjection
from floedem.state import ParticleState

DEFAULT_SKIN_FRACTION = 0.1
"""Default Verlet skin as a fraction of the largest initial diameter."""

LANDING = 1.0e-9
"""Relative slack when counting the steps that start before the next forcing record."""


@dataclass(frozen=True)
class TimeStepLimits:
    """Time scales of the stiffest contact the run can reach (s)."""

    contact_time: float
    """Binary contact time T_bc, Eq. (10)."""
    automatic: float
    """T_bc / 20, the default step."""
    coarse: float
    """T_bc / 10: coarser user steps get a warning."""
    unstable: float
    """A step at or above this makes a single contact unstable; it is refused."""
    close_packed: float
    """Stability limit of the fastest mode of a close-packed pack."""


SINGLE_THREAD_BELOW = 400
"""Models of fewer active particles step on one thread: two threads were slower at 261
particles (54.5 against 50.0 ns per particle-step) and faster from 522 on
(benchmarks/RESULTS.md, the crossover table)."""

PAIR_PASS_FROM = 0.3
"""Touching pairs per active particle from which a batch computes each pair once (a pair pass
and a gather) rather than each particle its whole row: on the pack at 0.14 the rows were
8-20% faster, on bohai-example at 0.45 and the channel at 1.3 the pairs 8% and 21-24%
(benchmarks/RESULTS.md). Both give the same bits."""


def _padded(coriolis: np.ndarray, count: int) -> np.ndarray:
    """A per-particle Coriolis array for ``count`` more particles (one value only)."""
    values = np.unique(coriolis)
    if len(values) > 1:
        raise InputError(
            "coriolis: reserving particle slots needs one Coriolis value for all, or "
            "coriolis='latitude' (new particles get theirs from where they form)"
        )
    return np.concatenate([coriolis, np.full(count, values[0] if len(values) else 0.0)])


class Model:
    """Particles, their physics, walls, open boundaries and forcing.

    Args:
        state: the particles; validated on construction.
        parameters: physical parameters (defaults: the paper's Table 1).
        walls: wall segments (banks, booms, boxes).
        open_boundaries: segments through which particles may leave.
        wind, current: velocity fields (m/s); default at rest.
        tilt: sea-surface tilt term, a :class:`SurfaceTilt` or a
            :class:`~floedem.forcing.gridded.SeaSurfaceHeightTilt`; default none.
        coriolis: Coriolis parameter f (1/s), one value or one per particle; default 0 as in
            both of the paper's cases. "latitude": f = 2 Omega sin(latitude) of each particle
            from ``projection``, refreshed before every batch of steps.
        search: "cells" (cell list, O(N)) or "direct" (the paper's O(N^2) search).
        skin: Verlet skin (m); default 0.1 of the largest diameter.
        projection: ties the model plane to longitude/latitude (real seas); None for the
            idealised cases.
    """

    def __init__(
        self,
        state: ParticleState,
        parameters: ModelParameters | None = None,
        walls: Walls | None = None,
        open_boundaries: Sequence[OpenBoundary] = (),
        wind: Field | None = None,
        current: Field | None = None,
        tilt: Tilt | None = None,
        coriolis: float | np.ndarray | str = 0.0,
        search: str = "cells",
        skin: float | None = None,
        projection: MapProjection | None = None,
    ) -> None:
        if parameters is None:
            parameters = ModelParameters()
        elif isinstance(parameters, dict):
            try:
                parameters = ModelParameters(**parameters)
            except ValidationError as exc:
                raise InputError(str(exc)) from None
        self.parameters = parameters
        self.projection = projection
        self.constants = kernel_constants(parameters)
        if state.size == 0:
            raise InputError("state: the model needs at least one particle")
        state.validate(parameters.ice.ice_density, parameters.ice.max_concentration)
        self.state = state
        self.walls = walls if walls is not None else Walls()
        self.segments = self.walls.segments
        self.vertices = self.walls.vertices()
        self.open_boundaries = tuple(open_boundaries)
        self.open_boundary_rows = open_boundary_table(self.open_boundaries)
        self.forcing = ExternalForcing(
            wind,
            current,
            tilt,
            coriolis,
            position=state.position,
            active=state.active,
            gravity=parameters.ice.gravity,
            projection=projection,
        )
        if skin is None:
            skin = DEFAULT_SKIN_FRACTION * float(state.diameter.max())
        if search not in ("cells", "direct"):
            raise InputError(f"search: {search!r}; allowed 'cells' or 'direct'")
        if not (math.isfinite(skin) and skin > 0):
            raise InputError(f"skin: {skin!r}; must be a finite length > 0 m")
        self.bondable_walls: np.ndarray | None = None
        """Indices of the wall segments ice may freeze to (:mod:`floedem.refreezing`); None:
        every segment (a scenario may keep a boom or an open side free)."""
        self.single_thread_below = SINGLE_THREAD_BELOW
        """Fewer active particles than this step on one thread (0: always all threads)."""
        self.pair_pass_from = PAIR_PASS_FROM
        """Touching pairs per active particle from which each pair is computed once (0:
        always; ``math.inf``: never)."""
        self._allocate(skin, search)

    def _allocate(self, skin: float, search: str) -> None:
        """Neighbour rows and per-particle scratch for the state's size, rows built."""
        n = self.state.size
        self.contacts = ContactLists(n, skin, search)
        kept = getattr(self, "bonds", None)
        self.bonds = BondTable(n)
        """Bonds of refrozen ice (:mod:`floedem.bonds`); empty unless something forms them."""
        if kept is not None and len(kept):
            self.bonds.restore_arrays(kept.checkpoint_arrays())
        self._work = work_arrays(n)
        # per-particle stiffest candidate rate and threshold thickness (physics.stability)
        self._rates = np.zeros(n)
        self._thresholds = np.full(n, np.inf)
        self.rebuild()

    # ------------------------------------------------------------------ kernels' arguments --
    def state_arrays(self) -> tuple:
        """The state arrays in the order the compiled kernels take them."""
        s = self.state
        return (
            s.position,
            s.velocity,
            s.angular_velocity,
            s.mass,
            s.diameter,
            s.concentration,
            s.thickness,
            s.active,
            s.width,
        )

    # ---------------------------------------------------------------------- forcing --
    @property
    def wind(self) -> Field:
        """The wind field (m/s); assigning one checks it anew."""
        return self.forcing.wind

    @wind.setter
    def wind(self, field: Field) -> None:
        self._replace_forcing(wind=field)

    @property
    def current(self) -> Field:
        """The ocean current field (m/s); assigning one checks it anew."""
        return self.forcing.current

    @current.setter
    def current(self, field: Field) -> None:
        self._replace_forcing(current=field)

    @property
    def tilt(self) -> Tilt:
        """The sea-surface tilt; assigning one checks it anew."""
        return self.forcing.tilt

    @tilt.setter
    def tilt(self, tilt: Tilt) -> None:
        self._replace_forcing(tilt=tilt)

    @property
    def coriolis(self) -> np.ndarray:
        """Coriolis parameter f of each particle (1/s)."""
        return self.forcing.coriolis

    def _replace_forcing(self, **fields) -> None:
        self.forcing = self.forcing.replaced(self.state.position, self.state.active, **fields)

    def check_forcing_time(self, time: float) -> None:
        """InputError unless every gridded field's records cover model time ``time`` (s)."""
        self.forcing.check_time(time)

    def next_forcing_time(self, time: float) -> float | None:
        """First record time of a gridded field after ``time`` (s), or None."""
        return self.forcing.next_record_time(time)

    @property
    def sampling_interval(self) -> float | None:
        """Shortest refresh interval of the fields sampled from Python (s), or None."""
        return self.forcing.sampling_interval

    def reserve(self, count: int) -> np.ndarray:
        """Append ``count`` empty, inactive particle slots that an operation may fill later
        (ice forming in open water); returns their indices. Call before a run starts (a
        resumed run: before the checkpoint is restored): the neighbour rows are built anew,
        with springs at zero as at any start."""
        count = int(count)
        s = self.state
        n = s.size
        if count <= 0:
            return np.zeros(0, dtype=np.int64)
        pad = np.zeros(count)
        self.state = ParticleState(
            position=np.vstack([s.position, np.zeros((count, 2))]),
            velocity=np.vstack([s.velocity, np.zeros((count, 2))]),
            angular_velocity=np.concatenate([s.angular_velocity, pad]),
            mass=np.concatenate([s.mass, pad]),
            diameter=np.concatenate([s.diameter, pad + float(s.diameter.max())]),
            concentration=np.concatenate([s.concentration, pad + 1.0]),
            thickness=np.concatenate([s.thickness, pad + float(s.thickness.max())]),
            active=np.concatenate([s.active, np.zeros(count, dtype=bool)]),
            width=np.concatenate([s.width, pad + float(s.diameter.max())]),
            snow_depth=np.concatenate([s.snow_depth, pad]),
            surface_temperature=np.concatenate([s.surface_temperature, pad + np.nan]),
        )
        f = self.forcing
        coriolis = "latitude" if f.coriolis_from_latitude else _padded(f.coriolis, count)
        self.forcing = ExternalForcing(
            f.wind, f.current, f.tilt, coriolis, position=self.state.position,
            active=self.state.active, gravity=f.gravity, projection=f.projection,
        )  # fmt: skip
        self._allocate(self.contacts.skin, self.contacts.method)
        return np.arange(n, n + count)

    # ----------------------------------------------------------------------- operations --
    def rebuild(self) -> None:
        """Rebuild the neighbour rows now (after changing the state by hand, for instance)."""
        c = self.contacts
        while True:
            done, longest, longest_wall = rebuild_lists(
                c.method_code,
                self.state.position,
                self.state.diameter,
                self.state.active,
                c.skin,
                self.segments,
                self.vertices,
                c.lists,
                c.scratch,
                c.reference,
            )
            if done:
                c.rebuilds += 1
                return
            c.grow(longest + longest // 2 + 1, longest_wall + 2)

    def step(
        self, nsteps: int, dt: float, time: float = 0.0, stiffness_bound: float | None = None
    ) -> int:
        """Advance ``nsteps`` steps of ``dt`` seconds from ``time``; returns the steps done.

        Without ``stiffness_bound`` all ``nsteps`` are done (see floedem.integrate). With it, the
        K_n/m* (1/s^2) that ``dt`` was chosen for, the steps stop early once a candidate contact
        may be stiffer than (1 + STIFFNESS_MARGIN) times it (a neighbour rebuild found a stiffer
        pair, or ridging thickened a particle), so that the caller can choose dt again.
        """
        c = self.contacts
        dt = float(dt)
        time = float(time)
        remaining = int(nsteps)
        limit = math.inf
        if stiffness_bound is not None:
            limit = (1.0 + STIFFNESS_MARGIN) * float(stiffness_bound)
        sample = True
        while remaining > 0:
            if math.isfinite(limit):  # thresholds for this call; stop if already too stiff
                rate, _, _ = self.stiffest_contact(limit)
                if rate > limit and remaining < nsteps:
                    break
            until = self.forcing.prepare(time, self.state.position, sample)
            forcing = tuple(self.forcing.arrays())  # numba takes the plain tuple
            sample = False
            count = remaining
            if math.isfinite(until):  # no step may start after the second loaded record
                count = max(1, min(remaining, math.floor((until - time) / dt + LANDING) + 1))
            done, status, rebuilds, longest, longest_wall = self._run_steps(
                count, dt, forcing, time, limit
            )
            c.rebuilds += rebuilds
            problem = self.forcing.problem()
            if problem is not None:
                raise problem
            remaining -= done
            time += done * dt
            if status == REBUILD_OVERFLOW:
                c.grow(longest + longest // 2 + 1, longest_wall + 2)
                self.rebuild()
            elif status == STEP_STALE_DT:
                break
            # PAIR_OVERFLOW: the next call's index grows the pair buffer
        return int(nsteps) - remaining

    def compile_kernels(self) -> None:
        """Compile (or load from the cache) the step's kernels for this model's array types,
        advancing nothing: a call of the step with zero steps. Lets a run time its steps
        without the compilation (``RunStatistics.compile_seconds``)."""
        self.stiffest_contact()
        self._run_steps(0, 1.0, tuple(self.forcing.arrays()), 0.0, math.inf)

    def _run_steps(self, nsteps: int, dt: float, forcing: tuple, time: float, limit: float):
        """:func:`floedem.integrate.run_steps` on this model's arrays, in the kernel's order; a
        model of fewer than ``single_thread_below`` active particles runs on one thread (faster
        there, and the same bits: every loop is a gather)."""
        threads = numba.get_num_threads()
        active = int(np.count_nonzero(self.state.active))
        small = threads > 1 and active < self.single_thread_below
        if small:
            numba.set_num_threads(1)
        try:
            return self._run_steps_now(nsteps, dt, forcing, time, limit)
        finally:
            if small:
                numba.set_num_threads(threads)

    def pair_pass(self) -> bool:
        """Whether the next batch computes each touching pair once (``pair_pass_from``)."""
        if self.pair_pass_from <= 0.0:
            return True
        if not math.isfinite(self.pair_pass_from):
            return False
        s = self.state
        c = self.contacts
        active = int(np.count_nonzero(s.active))
        touching = touching_pairs(
            s.position, s.velocity, s.angular_velocity, s.diameter, s.active, c.lists[0], c.lists[1]
        )
        return touching >= self.pair_pass_from * max(active, 1)

    def _run_steps_now(self, nsteps: int, dt: float, forcing: tuple, time: float, limit: float):
        c = self.contacts
        by_pairs = self.pair_pass()
        if by_pairs:
            c.index()  # rows may have been replaced or grown since the last call
        return run_steps(
            nsteps,
            dt,
            self.state_arrays(),
            forcing,
            self.constants,
            c.lists,
            c.scratch,
            c.pairs,
            by_pairs,
            c.reference,
            c.method_code,
            c.skin,
            self.segments,
            self.vertices,
            self.open_boundary_rows,
            self._work,
            time,
            limit,
            self._rates,
            self._thresholds,
            self.bonds.arrays,
        )

    def contact_forces(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Contact force (n, 2) (N), torque (n,) (N m) and plastic radius demand (n,) (m) now.

        Evaluated without advancing anything (tangential springs are left as they are).
        """
        work = tuple(a.copy() for a in self._work)
        lists = tuple(a.copy() for a in self.contacts.lists)
        self.contacts.index()
        pairs = tuple(a.copy() for a in self.contacts.pairs)
        contact_forces(
            self.state_arrays(), lists, pairs, self.segments, self.vertices, self.constants, 0.0,
            work, True,
        )  # fmt: skip
        return work[0], work[1], work[2]

    # ---------------------------------------------------------------------- time step --
    def stiffest_contact(self, limit: float = math.inf) -> tuple[float, int, int]:
        """Largest K_n/m* (1/s^2) over the candidate contacts and its particles (i, j), Eq. (10).

        Candidates are the pairs of the neighbour rows and the particles' wall rows (see
        :mod:`floedem.physics.stability`); j is -1 for a wall, and j = i when no candidate exists
        (the bound of particle i against an equal twin). Also sets each particle's threshold
        thickness for ``limit``, which :meth:`step` uses. With bonds, the stiffest bond's rate
        (:func:`floedem.bonds.stiffest_bond`) is added and its ends named: a bond and a contact
        may act on the same pair.
        """
        s = self.state
        c = self.contacts
        rate, i, j = stiffest_candidate(
            s.mass,
            s.thickness,
            s.concentration,
            s.active,
            c.partners,
            c.counts,
            c.lists[4],
            self.constants,
            float(limit),
            self._rates,
            self._thresholds,
        )
        if len(self.bonds):  # a bond acts beside any contact of its pair: their rates add
            bond_rate, bi, bj = stiffest_bond(
                self.bonds, s.mass, s.diameter, s.concentration, s.active, self.constants
            )
            if bond_rate > 0.0:
                return float(rate) + bond_rate, bi, bj
        return float(rate), int(i), int(j)

    def time_step_limits(self) -> TimeStepLimits:
        """Time scales of the stiffest candidate contact of the current state, Eq. (10).

        Candidates are the contacts that can occur before the next neighbour rebuild: every pair
        within the Verlet skin and every particle near a wall (m* = m_i), at the pair's mean h
        and, with plasticity off, its mean N (with it on, N may reach N_max: factor 1). With no
        candidate at all, the stiffest particle against an equal twin of itself.
        """
        stiffness, _, _ = self.stiffest_contact()
        mass = 1.0  # the rate is K_n/m*
        zeta = self.constants.damping_ratio
        t_bc = binary_contact_time(stiffness, mass, zeta)
        return TimeStepLimits(
            contact_time=t_bc,
            automatic=t_bc / DEFAULT_STEPS_PER_CONTACT,
            coarse=t_bc / COARSE_STEPS_PER_CONTACT,
            unstable=stability_limit(stiffness, mass, zeta),
            close_packed=stability_limit(stiffness, mass, zeta, CLOSE_PACKED_MODE_FACTOR),
        )

    def check_time_step(self, dt: float, warn: bool = True) -> TimeStepLimits:
        """Refuse a user time step that is unstable; warn if it is coarser than T_bc/10."""
        if not (isinstance(dt, int | float) and math.isfinite(dt) and dt > 0):
            raise InputError(f"time step: {dt!r}; must be a finite number of seconds > 0")
        limits = self.time_step_limits()
        if dt >= limits.unstable:
            raise StabilityError(
                f"time step dt = {dt:.4g} s is unstable: the explicit scheme needs "
                f"dt < {limits.unstable:.4g} s for the stiffest contact that can occur now, "
                f"{self.stiffest_contact_text()} (binary contact time T_bc = "
                f"{limits.contact_time:.4g} s, Eq. 10); leave dt unset for the automatic "
                f"T_bc/20 = {limits.automatic:.4g} s"
            )
        if warn and dt > limits.coarse:
            packed = (
                f"; it is also above the {limits.close_packed:.4g} s limit of a close-packed pack"
                if dt > limits.close_packed
                else ""
            )
            warnings.warn(
                f"time step dt = {dt:.4g} s is coarser than T_bc/10 = {limits.coarse:.4g} s "
                f"(T_bc = {limits.contact_time:.4g} s, Eq. 10){packed}; contacts are resolved "
                f"by fewer than 10 steps",
                FloedemWarning,
                stacklevel=3,
            )
        return limits

    def stiffest_contact_text(self) -> str:
        """The stiffest candidate contact in words, for messages."""
        _, i, j = self.stiffest_contact()
        if j == NO_PARTNER or j < 0:  # a wall contact, or a bond to a coast
            return f"particle {i} at a wall"
        if j == i:
            return f"particle {i} against an equal particle (none is near another)"
        return f"particles {i} and {j}"

    # --------------------------------------------------------------------- diagnostics --
    def total_mass(self) -> float:
        """Mass of the particles still in the model (kg)."""
        return float(self.state.mass[self.state.active].sum())

    def mass_left(self) -> float:
        """Mass that has left through open boundaries (kg)."""
        return float(self.state.mass[~self.state.active].sum())

    def momentum(self) -> np.ndarray:
        """Total linear momentum of the active particles (kg m/s)."""
        s = self.state
        return (s.mass[s.active, None] * s.velocity[s.active]).sum(axis=0)

    def kinetic_energy(self) -> float:
        """Translational plus rotational kinetic energy of the active particles (J)."""
        s = self.state
        a = s.active
        translation = 0.5 * (s.mass[a] * (s.velocity[a] ** 2).sum(axis=1)).sum()
        inertia = s.mass[a] * s.diameter[a] ** 2 / 8.0
        return float(translation + 0.5 * (inertia * s.angular_velocity[a] ** 2).sum())

    def contact_count(self) -> int:
        """Number of touching particle pairs now (the time step's own pair kernel)."""
        from floedem.analysis.diagnostics import pair_forces  # analysis sits above the model

        return len(pair_forces(self)[0])

    def describe(self) -> dict:
        """JSON-serialisable description of the model, for output metadata."""
        return {
            "parameters": self.parameters.model_dump(),
            **self.forcing.describe(),
            "search": self.contacts.method,
            "skin": self.contacts.skin,
            "wall_segments": int(self.walls.count),
            "open_boundaries": len(self.open_boundaries),
            "particles": int(self.state.size),
            "projection": None if self.projection is None else self.projection.describe(),
        }

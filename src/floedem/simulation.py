"""A Simulation runs a Model: clock, time step, stop conditions, callbacks and output writers.

Writers and callbacks are attached with a *schedule* (every so many seconds of simulated time,
or every so many steps). The simulation advances the model in batches of steps in compiled code
and stops at every scheduled time exactly, by shortening the steps of the batch that reaches it
evenly, so output lands on round times (day 4.5, not day 4.50002).
"""

from __future__ import annotations

import enum
import math
import signal
import sys
import threading
import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from floedem.errors import InputError, SimulationError, StabilityError
from floedem.model import Model
from floedem.physics.timestep import STIFFNESS_MARGIN, contact_rate, unstable_rate
from floedem.safety import (
    RunningLimits,
    check_initial_overlaps,
    check_running_state,
    running_limits,
    speed_limit,
)
from floedem.signals import STOP_SIGNALS

DEFAULT_BATCH_STEPS = 1000
"""Longest batch of steps run in compiled code between two checks from Python."""

LANDING_TOLERANCE = 1e-9
"""Relative slack when counting how many steps reach the next scheduled time."""


class Schedule(Protocol):
    """When something happens: ``due`` after each batch, ``next_time`` to plan the next."""

    def next_time(self, time: float) -> float: ...
    def next_iteration(self, iteration: int) -> int: ...
    def due(self, time: float, iteration: int) -> bool: ...


@dataclass
class TimeInterval:
    """Every ``interval`` seconds of simulated time (first at ``start``).

    ``name`` is what messages call it (the configuration key that set it, e.g.
    ``output.interval_hours``). A fresh run refuses an interval shorter than its time step
    (:meth:`Simulation.check_schedules`): every scheduled time ends a step, so such a schedule
    would cut every step short.
    """

    interval: float
    start: float = 0.0
    name: str = ""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.interval) and self.interval > 0):
            raise InputError(f"TimeInterval.interval: {self.interval!r}; must be > 0 s")

    def _index(self, time: float) -> float:
        return (time - self.start) / self.interval

    def next_time(self, time: float) -> float:
        k = math.floor(self._index(time) + LANDING_TOLERANCE) + 1
        return self.start + max(k, 0) * self.interval

    def next_iteration(self, iteration: int) -> int:
        return np.iinfo(np.int64).max

    def due(self, time: float, iteration: int) -> bool:
        x = self._index(time)
        return x >= -LANDING_TOLERANCE and abs(x - round(x)) <= LANDING_TOLERANCE * max(1.0, x)


@dataclass
class IterationInterval:
    """Every ``interval`` steps."""

    interval: int

    def __post_init__(self) -> None:
        if int(self.interval) != self.interval or self.interval < 1:
            raise InputError(
                f"IterationInterval.interval: {self.interval!r}; must be an integer >= 1"
            )

    def next_time(self, time: float) -> float:
        return math.inf

    def next_iteration(self, iteration: int) -> int:
        return (iteration // self.interval + 1) * self.interval

    def due(self, time: float, iteration: int) -> bool:
        return iteration % self.interval == 0


class Never:
    """A schedule that is never due (for what only opens and closes with the run: file locks)."""

    def next_time(self, time: float) -> float:
        return math.inf

    def next_iteration(self, iteration: int) -> int:
        return sys.maxsize

    def due(self, time: float, iteration: int) -> bool:
        return False


class Writer(Protocol):
    """Output writer: opened once, written on its schedule, closed at the end (even on error).

    A writer that must also write when a run stops before its end (a checkpoint) has a method
    ``stop(simulation)``; the simulation calls it after the last finished batch of a run that is
    interrupted or reaches its wall-time limit (:class:`Stopping`).
    """

    def open(self, simulation: Simulation) -> None: ...
    def write(self, simulation: Simulation) -> None: ...
    def close(self, simulation: Simulation) -> None: ...


class Stopping(Protocol):
    """A writer with a ``stop`` method (see :class:`Writer`)."""

    def stop(self, simulation: Simulation) -> None: ...


class RunState(enum.Enum):
    """Where a run stands; :attr:`Simulation.status` adds the details."""

    NOT_STARTED = "not started"
    RUNNING = "running"
    FINISHED = "finished"
    WALL_TIME = "stopped at the wall-time limit"
    INTERRUPTED = "interrupted"
    FAILED = "stopped early"


class StopCondition(Protocol):
    """When a run ends. ``reached`` is asked after every batch; ``next_time`` and
    ``next_iteration`` say where a batch must land so that the run ends exactly there."""

    state: RunState

    def reached(self, simulation: Simulation) -> bool: ...
    def next_time(self, time: float) -> float: ...
    def next_iteration(self, iteration: int) -> int | None: ...


@dataclass(frozen=True)
class StopTime:
    """End at simulated time ``time`` (s); the last batch lands on it."""

    time: float
    state: RunState = RunState.FINISHED

    def reached(self, simulation: Simulation) -> bool:
        return simulation.clock.time >= self.time * (1 - LANDING_TOLERANCE) - 1e-12

    def next_time(self, time: float) -> float:
        return self.time

    def next_iteration(self, iteration: int) -> int | None:
        return None


@dataclass(frozen=True)
class StopAfterSteps:
    """End after ``iterations`` steps."""

    iterations: int
    state: RunState = RunState.FINISHED

    def reached(self, simulation: Simulation) -> bool:
        return simulation.clock.iteration >= self.iterations

    def next_time(self, time: float) -> float:
        return math.inf

    def next_iteration(self, iteration: int) -> int | None:
        return self.iterations


@dataclass(frozen=True)
class WallTimeLimit:
    """Stop cleanly once the run has used ``seconds`` of wall time (at the end of a batch):
    writers with a ``stop`` method (checkpoints) write, and ``run`` returns normally with
    the state :attr:`RunState.WALL_TIME`, so that the run can be resumed. Each call of ``run``
    advances at least one batch before it can stop this way."""

    seconds: float
    state: RunState = RunState.WALL_TIME

    def reached(self, simulation: Simulation) -> bool:
        # every part of a run advances by at least one batch, so that resuming makes progress
        done = simulation.clock.iteration > simulation.iteration_at_start
        return done and simulation.wall_seconds_this_run() >= self.seconds

    def next_time(self, time: float) -> float:
        return math.inf

    def next_iteration(self, iteration: int) -> int | None:
        return None


@dataclass
class Clock:
    """Simulated time (s) and number of steps taken."""

    time: float = 0.0
    iteration: int = 0


class Operation(Protocol):
    """Something that changes the state on a schedule, between batches (see
    :meth:`Simulation.add_operation`)."""

    def apply(self, simulation: Simulation) -> None: ...


@dataclass
class _Attached:
    action: Callable[[Simulation], None]
    schedule: Schedule
    name: str


@dataclass
class RunStatistics:
    """What a run did: steps, smallest and largest dt, wall time, neighbour rebuilds."""

    steps: int = 0
    dt_min: float = math.inf
    dt_max: float = 0.0
    dt_last: float = math.nan
    wall_seconds: float = 0.0
    rebuilds: int = 0
    particle_steps: int = 0
    compile_seconds: float = 0.0
    """Time spent compiling (or loading) the kernels before the first step, not counted in
    ``wall_seconds``."""
    particles_left: int = 0
    """Particles that have left through open boundaries (their mass is ``Model.mass_left``)."""
    particles_merged: int = 0
    """Particles crushed and merged into a neighbour (Sec. 2.3; their mass moved to it)."""
    particles_removed: int = 0
    """Particles removed by operations: the thermodynamics' melted away."""
    extra: dict = field(default_factory=dict)

    def record(self, nsteps: int, dt: float, active: int) -> None:
        self.steps += nsteps
        self.dt_min = min(self.dt_min, dt)
        self.dt_max = max(self.dt_max, dt)
        self.dt_last = dt
        self.particle_steps += nsteps * active

    @property
    def ns_per_particle_step(self) -> float:
        """Stepping wall time per particle-step (ns); 0 before the first step."""
        return 1e9 * self.wall_seconds / max(self.particle_steps, 1)


class Simulation:
    """Advance a :class:`Model` to a stop time, calling writers and callbacks on schedules.

    Args:
        model: what to simulate.
        dt: time step (s); None (default) for the automatic T_bc/20 of Eq. (10) of the stiffest
            candidate contact, recomputed before every batch and whenever a batch stops early
            because a contact stiffened, so it shrinks as ice thickens. A given dt is checked
            against the stability limit at the same moments.
        stop_time: simulated time to stop at (s).
        stop_iteration: or a number of steps to stop after.
        batch_steps: longest batch run in compiled code without returning to Python.
        wall_time_limit: stop cleanly (resumable) after this much wall time (s); None: none.

    Stop conditions (:class:`StopTime`, :class:`StopAfterSteps`, :class:`WallTimeLimit`, or
    your own with :meth:`add_stop`) are asked after every batch; the first reached ends the run.

    Each step follows the order in :mod:`floedem.integrate`. Around the steps, ``run`` does:

    1. open the writers and call every writer and callback once at the start time;
    2. repeat until a stop condition holds: choose dt, count the steps to the next scheduled time
       (or ``batch_steps``), shorten them evenly to land on it, advance the model, check the state
       for NaN, then call the writers and callbacks that are due;
    3. close the writers, also when the run ends by an error or Ctrl-C, so that every finished
       snapshot stays readable.

    Ctrl-C (SIGINT), SIGTERM and SIGHUP are handled between batches: the run stops at the end of
    the batch, writers with a ``stop`` method (checkpoints) write, and ``KeyboardInterrupt`` is
    raised (``stop_signal`` says which signal). A second signal stops at once.
    """

    def __init__(
        self,
        model: Model,
        dt: float | None = None,
        stop_time: float | None = None,
        stop_iteration: int | None = None,
        batch_steps: int = DEFAULT_BATCH_STEPS,
        wall_time_limit: float | None = None,
    ) -> None:
        self.model = model
        self.clock = Clock()
        if dt is not None:
            model.check_time_step(dt)
        self.dt = dt
        self.stops: list[StopCondition] = []
        self.stop_time = stop_time
        self.stop_iteration = stop_iteration
        if wall_time_limit is not None:
            if not (math.isfinite(wall_time_limit) and wall_time_limit > 0):
                raise InputError(f"wall_time_limit: {wall_time_limit!r}; must be > 0 s")
            self.stops.append(WallTimeLimit(wall_time_limit))
        if int(batch_steps) < 1:
            raise InputError(f"batch_steps: {batch_steps!r}; must be >= 1")
        self.batch_steps = int(batch_steps)
        self.writers: list[tuple[Writer, Schedule]] = []
        self.callbacks: list[_Attached] = []
        self.operations: list[tuple[Operation, Schedule]] = []
        self.statistics = RunStatistics()
        self._interrupted = False
        self.stop_signal: int | None = None
        """The signal that stopped the run (SIGINT, SIGTERM, SIGHUP), or None."""
        self.state = RunState.NOT_STARTED
        self.status = RunState.NOT_STARTED.value
        """The state in words, with why the run stopped early (the exception) or where."""
        self.state_failed = False
        """True once the state check has stopped the run: writers then keep the last good
        snapshot and do not write the broken state."""
        self.write_failures: list[tuple[Writer, BaseException]] = []
        """The writers whose write, stop or close failed in the last call of :meth:`run`, with
        their errors, in the order they failed."""
        self._limits: RunningLimits | None = None
        self._run_started = wallclock.perf_counter()
        self.iteration_at_start = 0
        """The step this call of :meth:`run` started from (a resumed run: the checkpoint's)."""

    @property
    def stop_time(self) -> float | None:
        """The simulated time the run ends at (s), if a :class:`StopTime` is set."""
        times = [c.time for c in self.stops if isinstance(c, StopTime)]
        return min(times) if times else None

    @stop_time.setter
    def stop_time(self, value: float | None) -> None:
        if value is not None and not (math.isfinite(value) and value >= 0):
            raise InputError(f"stop_time: {value!r}; must be a finite time >= 0 s")
        self.stops = [c for c in self.stops if not isinstance(c, StopTime)]
        if value is not None:
            self.stops.append(StopTime(value))

    @property
    def stop_iteration(self) -> int | None:
        """The step the run ends after, if a :class:`StopAfterSteps` is set."""
        steps = [c.iterations for c in self.stops if isinstance(c, StopAfterSteps)]
        return min(steps) if steps else None

    @stop_iteration.setter
    def stop_iteration(self, value: int | None) -> None:
        self.stops = [c for c in self.stops if not isinstance(c, StopAfterSteps)]
        if value is not None:
            self.stops.append(StopAfterSteps(int(value)))

    def add_stop(self, condition: StopCondition) -> None:
        """Attach a stop condition (asked after every batch)."""
        self.stops.append(condition)

    def add_writer(self, writer: Writer, schedule: Schedule) -> None:
        """Attach an output writer called on ``schedule``."""
        self.writers.append((writer, schedule))

    def add_operation(self, operation: Operation, schedule: Schedule) -> None:
        """Attach an operation that changes the state on ``schedule`` (operator-split
        processes such as :class:`floedem.thermodynamics.Thermodynamics`): its ``apply`` runs
        before the writers at each scheduled time, and its ``start`` (if any) when the run
        starts; one with ``checkpoint_arrays`` / ``restore_arrays`` is kept by checkpoints."""
        if not callable(getattr(operation, "apply", None)):
            raise InputError(
                f"operation {type(operation).__name__}: needs an apply(simulation) method"
            )
        self.operations.append((operation, schedule))

    def add_callback(
        self, action: Callable[[Simulation], None], schedule: Schedule, name: str = ""
    ) -> None:
        """Attach ``action(simulation)``, called on ``schedule``."""
        self.callbacks.append(_Attached(action, schedule, name or getattr(action, "__name__", "")))

    # ---------------------------------------------------------------------------------------
    def current_time_step(self) -> float:
        """The dt the next batch will use (s)."""
        return self._time_step_choice()[0]

    def _time_step_choice(self) -> tuple[float, float]:
        """The next batch's dt (s) and the K_n/m* (1/s^2) it is chosen for, Eq. (10).

        Automatic: T_bc/20 of the stiffest candidate contact. A user dt is checked (refused with
        the time named once unstable); its bound also keeps every contact below its stability
        limit, so the batch stops before one could make it unstable. :meth:`Model.step` stops a
        batch once a contact may be stiffer than (1 + STIFFNESS_MARGIN) times the bound.
        """
        zeta = self.model.constants.damping_ratio
        if self.dt is None:
            limits = self.model.time_step_limits()
            if not (math.isfinite(limits.automatic) and limits.automatic > 0.0):
                raise SimulationError(
                    f"automatic time step {limits.automatic!r} s at t = {self.clock.time:.6g} s: "
                    f"the stiffest contact, {self.model.stiffest_contact_text()}, has K_n/m* = "
                    f"{self.model.stiffest_contact()[0]:.4g} 1/s^2"
                )
            return limits.automatic, contact_rate(limits.contact_time, zeta)
        try:
            limits = self.model.check_time_step(self.dt, warn=False)
        except StabilityError as exc:
            t, it = self.clock.time, self.clock.iteration
            raise StabilityError(f"at t = {t:.6g} s (step {it}): {exc}") from None
        rate = contact_rate(limits.contact_time, zeta)
        return self.dt, min(rate, unstable_rate(self.dt, zeta) / (1.0 + STIFFNESS_MARGIN))

    def timed_schedules(self) -> list[tuple[str, TimeInterval]]:
        """The :class:`TimeInterval` schedules of the operations, writers and callbacks, each
        with what messages call it: its ``name``, else what it is attached to."""
        attached = (
            [(s, type(o).__name__) for o, s in self.operations]
            + [(s, type(w).__name__) for w, s in self.writers]
            + [(c.schedule, c.name or "callback") for c in self.callbacks]
        )
        return [
            (s.name or f"the TimeInterval of {what}", s)
            for s, what in attached
            if isinstance(s, TimeInterval)
        ]

    def check_schedules(self, dt: float | None = None) -> None:
        """InputError naming every schedule whose interval is shorter than the time step
        ``dt`` (default: the one the next batch will use).

        Every scheduled time ends a step exactly there, so an interval shorter than dt would
        cut every step down to the interval: a run of many times the steps the contacts need
        (an interval of 1e-9 h cut the channel's 0.8 s steps to 3.6e-6 s). An interval of at
        least dt costs at most one step more per scheduled time. A fresh run checks this when
        it starts; a resumed run is not refused for it (its dt may have grown since), and
        ``floedem.runner.run_size`` counts the steps its schedules force.
        """
        dt = self.current_time_step() if dt is None else dt
        setting = "automatic, T_bc/20 of Eq. 10" if self.dt is None else "time.time_step"
        problems = []
        for name, schedule in self.timed_schedules():
            if schedule.interval < dt * (1.0 - LANDING_TOLERANCE):
                problems.append(
                    f"{name}: every {schedule.interval:.4g} s ({schedule.interval / 3600:.4g} h) "
                    f"is shorter than the time step, {dt:.4g} s ({setting}); each scheduled time "
                    f"would cut a step to {schedule.interval:.4g} s, {dt / schedule.interval:.3g} "
                    f"times the steps the contacts need. Give at least {dt:.4g} s "
                    f"({dt / 3600:.4g} h)"
                )
        if problems:
            raise InputError("; ".join(problems))

    def _schedules(self) -> list[Schedule]:
        return (
            [s for _, s in self.operations]
            + [s for _, s in self.writers]
            + [c.schedule for c in self.callbacks]
        )

    def _reached_stop(self) -> StopCondition | None:
        return next((c for c in self.stops if c.reached(self)), None)

    def _plan_batch(self, dt: float) -> tuple[int, float, float | None]:
        """Steps, their dt, and the exact time to land on (None if the batch is not cut short)."""
        t = self.clock.time
        targets = [s.next_time(t) for s in self._schedules()]
        targets += [c.next_time(t) for c in self.stops]
        sampling = self.model.sampling_interval
        if sampling is not None:
            targets.append(t + sampling if sampling > 0 else t + dt)
        record = self.model.next_forcing_time(t)
        if record is not None:  # batches end on forcing records, where the next ones are read
            targets.append(record)
        target = min(targets) if targets else math.inf
        iterations = [s.next_iteration(self.clock.iteration) for s in self._schedules()]
        iterations += [
            n for c in self.stops if (n := c.next_iteration(self.clock.iteration)) is not None
        ]
        max_steps = self.batch_steps
        if iterations:
            max_steps = max(1, min(max_steps, min(iterations) - self.clock.iteration))
        if math.isinf(target):
            return max_steps, dt, None
        remaining = target - t
        nsteps = max(1, math.ceil(remaining / dt - LANDING_TOLERANCE))
        if nsteps > max_steps:
            return max_steps, remaining / nsteps, None
        return nsteps, remaining / nsteps, target

    def _count_gone(self, before: np.ndarray, in_steps: bool) -> None:
        """Count the particles active in ``before`` that are not any more: in the steps, those
        that kept their mass left through an open boundary and those with none were merged
        (:func:`floedem.integrate.merge_crushed`); in an operation, they were removed by it."""
        active = self.model.state.active
        n = min(len(before), len(active))
        gone = before[:n] & ~active[:n]
        count = int(np.count_nonzero(gone))
        if count == 0:
            return
        if not in_steps:
            self.statistics.particles_removed += count
            return
        left = int(np.count_nonzero(self.model.state.mass[:n][gone] > 0.0))
        self.statistics.particles_left += left
        self.statistics.particles_merged += count - left

    def _call_writer(self, writer: Writer, method: Callable[[Simulation], None]) -> None:
        try:
            method(self)
        except Exception as exc:
            self.write_failures.append((writer, exc))
            raise

    def _notify(self, first: bool = False) -> None:
        t, it = self.clock.time, self.clock.iteration
        for operation, schedule in self.operations:
            if not first and schedule.due(t, it):
                before = self.model.state.active.copy()
                operation.apply(self)
                self._count_gone(before, in_steps=False)
        for writer, schedule in self.writers:
            if first or schedule.due(t, it):
                self._call_writer(writer, writer.write)
        for cb in self.callbacks:
            if first or cb.schedule.due(t, it):
                cb.action(self)

    def _check_state(self, dt: float | None = None) -> None:
        """SimulationError naming the particle if the state has gone wrong (floedem.safety):
        a NaN or infinite value, a speed far above free drift, a particle outside the domain."""
        if self._limits is None:
            self._limits = running_limits(self.model)
        try:
            check_running_state(
                self.model,
                self.clock.time,
                self.statistics.dt_last if dt is None else dt,
                speed_limit(self.model, self._limits.reference_speed),
                self._limits.box,
                self.clock.iteration,
            )
        except SimulationError:
            self.state_failed = True
            raise

    def wall_seconds_this_run(self) -> float:
        """Wall time since this call of :meth:`run` began (s); a resumed run starts at 0."""
        return wallclock.perf_counter() - self._run_started

    def _set_state(self, state: RunState, detail: str = "") -> None:
        self.state = state
        self.status = state.value + detail

    def _stop_writers(self) -> None:
        for writer, _ in self.writers:
            if callable(getattr(writer, "stop", None)):
                self._call_writer(writer, writer.stop)

    def _on_interrupt(self, signum, frame) -> None:
        if self._interrupted:
            raise KeyboardInterrupt
        self._interrupted = True
        self.stop_signal = signum

    def run(
        self,
        progress: Callable[[Simulation], None] | bool | None = None,
        handle_interrupt: bool = True,
    ) -> RunStatistics:
        """Run to the stop condition; returns the run's statistics.

        ``progress``: a callable called after each batch, or True for a progress bar
        (:class:`floedem.progress.ProgressBar`, in a terminal or a notebook).
        """
        if progress is True:
            from floedem.progress import ProgressBar

            with ProgressBar(self.stop_time, self.clock.time) as bar:
                return self.run(bar, handle_interrupt)
        if progress is False:
            progress = None
        if self.stop_time is None and self.stop_iteration is None:
            raise InputError("run: set stop_time or stop_iteration before running")
        if self.state is RunState.RUNNING:
            raise InputError("run: this simulation is already running")
        self._interrupted = False
        self.stop_signal = None
        self.write_failures = []
        previous = {}
        if handle_interrupt and threading.current_thread() is threading.main_thread():
            previous = {s: signal.signal(s, self._on_interrupt) for s in STOP_SIGNALS}
        try:
            return self._run(progress)
        finally:
            for s, handler in previous.items():
                signal.signal(s, handler)

    def _start(self) -> None:
        """Check the start and open the writers; if either fails, the writers are closed (and
        what they hold, such as file locks, released) before the error is raised."""
        try:
            self.model.check_forcing_time(self.clock.time)
            if self.stop_time is not None:
                self.model.check_forcing_time(self.stop_time)
            if self.clock.iteration == 0:  # a resumed run is not rechecked
                check_initial_overlaps(self.model)
                self.check_schedules()
            if self._limits is None:
                self._limits = running_limits(self.model)
            self._check_state()  # a state changed by hand since the last batch
            compiling = wallclock.perf_counter()
            self.model.compile_kernels()
            for operation, _ in self.operations:  # an operation compiles its kernels here too
                if callable(getattr(operation, "start", None)):
                    operation.start(self)
            self.statistics.compile_seconds += wallclock.perf_counter() - compiling
            for writer, _ in self.writers:
                writer.open(self)
        except BaseException:
            self._close_writers()
            raise

    def _run(self, progress: Callable[[Simulation], None] | None) -> RunStatistics:
        self._start()
        start = wallclock.perf_counter() - self.statistics.wall_seconds
        self._run_started = wallclock.perf_counter()
        self.iteration_at_start = self.clock.iteration
        self._set_state(RunState.RUNNING)
        stop = None
        try:
            if self.clock.iteration == 0:
                self._notify(first=True)
            while (stop := self._reached_stop()) is None:
                dt, bound = self._time_step_choice()
                nsteps, step_dt, landing = self._plan_batch(dt)
                rebuilds = self.model.contacts.rebuilds
                before = self.model.state.active.copy()
                try:
                    done = self.model.step(nsteps, step_dt, self.clock.time, stiffness_bound=bound)
                except Exception:
                    self._check_state(step_dt)  # a blow-up inside the batch: name the particle
                    raise
                self._count_gone(before, in_steps=True)
                self.statistics.rebuilds += self.model.contacts.rebuilds - rebuilds
                self.statistics.record(done, step_dt, int(self.model.state.active.sum()))
                if done < nsteps:  # a contact may have stiffened: dt is chosen again, re-planned
                    self.statistics.extra["stiffened_batches"] = (
                        self.statistics.extra.get("stiffened_batches", 0) + 1
                    )
                    landing = None
                self.clock.iteration += done
                self.clock.time = (
                    landing if landing is not None else self.clock.time + done * step_dt
                )
                self._check_state()
                self.statistics.wall_seconds = wallclock.perf_counter() - start
                self._notify()
                if progress is not None:
                    progress(self)
                if self._interrupted:
                    self._stop_writers()
                    raise KeyboardInterrupt
            if stop.state is not RunState.FINISHED:
                self._stop_writers()
            where = f" at t = {self.clock.time:.6g} s"
            self._set_state(stop.state, "" if stop.state is RunState.FINISHED else where)
        except BaseException as exc:
            if isinstance(exc, KeyboardInterrupt):
                by = f" by {signal.Signals(self.stop_signal).name}" if self.stop_signal else ""
                self._set_state(RunState.INTERRUPTED, f"{by} at t = {self.clock.time:.6g} s")
            else:
                self._set_state(RunState.FAILED, self._failure_detail(exc))
            self.statistics.wall_seconds = wallclock.perf_counter() - start
            self._close_writers()  # the run's own error is the one raised
            raise
        self.statistics.wall_seconds = wallclock.perf_counter() - start
        failed = self._close_writers()
        if failed is not None:
            raise failed
        return self.statistics

    def _failure_detail(self, exc: BaseException) -> str:
        """Why the run stopped early, for the status: the error, and the file whose writing
        raised it (its writer's ``role`` and ``path``)."""
        detail = f"{type(exc).__name__}: {exc}"
        writer = next((w for w, e in self.write_failures if e is exc), None)
        if writer is not None and getattr(writer, "role", None):
            detail = f"writing the {writer.role} {getattr(writer, 'path', '')} failed: {detail}"
        return f": {detail}"

    def _close_writers(self) -> BaseException | None:
        """Close every writer, even when one fails (a full disk): the others still close and
        release their files. Returns the first failure."""
        first = None
        for writer, _ in self.writers:
            try:
                writer.close(self)
            except Exception as exc:
                self.write_failures.append((writer, exc))
                first = first or exc
        return first

"""The compiled kernels: whether they are ready, and compiling them ahead (``floedem warmup``).

numba compiles floedem's kernels on the first run after an install or an update and keeps them
in its cache; later runs load them in a second or two. The first compilation took 76-88 s on an
idle laptop's two cores and 243 s on the same two cores shared with other work, so the command
line reports it by kernels rather than by time: :func:`run_kernels` lists the kernels a run
compiles before its first step, and :class:`CompileProgress` counts them as numba compiles them.
:func:`kernels_cached` says whether the step's kernels are in the cache for this version of the
code (so the command line can say what the wait is), and :func:`warm_up` compiles them by
running a tiny case.
"""

from __future__ import annotations

import contextlib
import tempfile
import time
import types
from collections.abc import Callable, Iterable
from pathlib import Path


def kernels_cached() -> bool | None:
    """Whether the time step's kernels are in numba's cache for this code (None: unknown)."""
    from floedem.integrate import run_steps
    from floedem.neighbours import rebuild_lists

    try:
        return all(bool(k._cache._cache_file._load_index()) for k in (run_steps, rebuild_lists))
    except Exception:  # numba's cache layout is not public: say nothing rather than guess
        return None


def warm_up() -> float:
    """Compile the kernels of a run (step, neighbour search, thermodynamics, checks, output) by
    running a tiny jam case with gridded output, a checkpoint and thermodynamics in a temporary
    folder; returns seconds."""
    from floedem.config import load_config, toml_string
    from floedem.runner import build_simulation

    start = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="floedem-warmup-") as folder:
        out = Path(folder) / "warmup.nc"
        config = load_config(
            {"run": {"scenario": "jam"}},
            [
                "domain.width=3000.0",
                "domain.loose_length=6000.0",
                "time.days=0.002",
                f"output.path={toml_string(out)}",
                "output.interval_hours=0.02",
                "output.grid_spacing=1000.0",
                "output.checkpoint_interval_hours=0.02",
                "thermodynamics.enabled=true",
                "thermodynamics.interval_hours=0.01",
                "thermodynamics.dew_point=250.0",
            ],
        )
        sim, _ = build_simulation(config)
        sim.run(handle_interrupt=False)
    return time.perf_counter() - start


# ------------------------------------------------------------------- the compile's progress --
def _is_kernel(obj: object) -> bool:
    from numba.core.dispatcher import Dispatcher

    return isinstance(obj, Dispatcher)


def _code_names(code: types.CodeType) -> set[str]:
    """The global and attribute names a function's code (and its nested code) refers to."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _code_names(const)
    return names


def kernels_called(kernel: object) -> set:
    """The kernels ``kernel``'s source calls: its globals (and attributes of the modules it
    names) that are numba dispatchers, and kernels held in its closure."""
    func = kernel.py_func
    names = _code_names(func.__code__)
    found = set()
    for name in names:
        obj = func.__globals__.get(name)
        if isinstance(obj, types.ModuleType):
            found |= {getattr(obj, a) for a in names if _is_kernel(getattr(obj, a, None))}
        elif _is_kernel(obj):
            found.add(obj)
    for cell in func.__closure__ or ():
        with contextlib.suppress(ValueError):  # an empty cell
            if _is_kernel(cell.cell_contents):
                found.add(cell.cell_contents)
    return found - {kernel}


def kernels_compiled_with(roots: Iterable) -> list:
    """The kernels that compiling ``roots`` compiles: the roots and every kernel they reach,
    less those numba inlines into their callers (``inline="always"``), whose code is compiled
    as part of the caller's; each once."""
    roots = list(roots)
    seen: set = set()
    stack = list(roots)
    compiled = []
    while stack:
        kernel = stack.pop()
        if kernel in seen:
            continue
        seen.add(kernel)
        if kernel in roots or kernel.targetoptions.get("inline", "never") != "always":
            compiled.append(kernel)
        stack.extend(kernels_called(kernel))
    return compiled


def run_kernels(thermodynamics: bool = False) -> list:
    """The kernels a run compiles before its first step: the step, the neighbour search and the
    count of touching pairs, the bonds' strength (a kernel constant), the stability candidates
    of Eq. (10), the start's checks (:mod:`floedem.safety`) and, with ``thermodynamics``, the
    column step. A cold jam run compiled exactly these 76 (numba's compile events); writers'
    kernels (gridded output) compile at the first snapshot, and are counted as they come."""
    from floedem import integrate, neighbours, safety
    from floedem import thermodynamics as thermo
    from floedem.physics import bonds, stability

    roots = [integrate.run_steps, neighbours.rebuild_lists, integrate.touching_pairs]
    roots += [bonds.brine_volume_fraction, bonds.flexural_strength]  # the bonds' constants
    for module in (stability, safety):
        roots += [k for k in vars(module).values() if _is_kernel(k)]
    if thermodynamics:
        roots.append(thermo.column_step)
    return kernels_compiled_with(roots)


class CompileProgress:
    """Counts the floedem kernels numba compiles while it is active (``with``), out of the
    ``expected`` ones, and calls ``report(done, total, name)`` after each; a kernel compiled
    again for other argument types counts once. Kernels loaded from the cache are not compiled
    and are not counted, so a warm cache reports nothing. Kernels of other packages than
    ``package`` are left out."""

    def __init__(
        self,
        expected: Iterable,
        report: Callable[[int, int, str], None],
        package: str = "floedem",
    ) -> None:
        self.expected = {id(k) for k in expected}
        self.package = package
        self.report = report
        self.compiled: set[int] = set()
        self.others: set[int] = set()
        self._listener = None

    @property
    def total(self) -> int:
        """Expected kernels, and any other floedem kernel compiled meanwhile."""
        return len(self.expected | self.others)

    def _finished(self, kernel: object) -> None:
        module = getattr(kernel.py_func, "__module__", "") or ""
        if module.split(".")[0] != self.package or id(kernel) in self.compiled:
            return
        if id(kernel) not in self.expected:
            self.others.add(id(kernel))
        self.compiled.add(id(kernel))
        self.report(len(self.compiled), self.total, kernel.py_func.__qualname__)

    def __enter__(self) -> CompileProgress:
        from numba.core import event

        progress = self

        class Listener(event.Listener):
            def on_start(self, ev: event.Event) -> None:
                pass

            def on_end(self, ev: event.Event) -> None:
                progress._finished(ev.data["dispatcher"])

        self._listener = Listener()
        event.register("numba:compile", self._listener)
        return self

    def __exit__(self, *exc: object) -> None:
        from numba.core import event

        event.unregister("numba:compile", self._listener)

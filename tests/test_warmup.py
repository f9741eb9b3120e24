"""The first compile's progress: which kernels a run compiles, and counting them as they do."""

from __future__ import annotations

import importlib.util
import io
import os
import subprocess
import sys
import textwrap

import pytest
from rich.console import Console

from floedem.progress import CompileLines
from floedem.warmup import CompileProgress, kernels_compiled_with, run_kernels

TOY = """
import numba

@numba.njit(cache=False)
def leaf(x):
    return 2.0 * x

@numba.njit(cache=False, inline="always")
def inlined(x):
    return leaf(x) + 1.0

@numba.njit(cache=False)
def unused(x):
    return x

@numba.njit(cache=False)
def root(x):
    return inlined(x) * leaf(x)
"""


@pytest.fixture
def toy(tmp_path):
    """A module of four kernels: root calls an inlined one and a leaf; one is never called."""
    path = tmp_path / "toy_kernels.py"
    path.write_text(TOY)
    spec = importlib.util.spec_from_file_location("toy_kernels", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_kernels_a_root_compiles(toy) -> None:
    compiled = kernels_compiled_with([toy.root])
    assert {k.py_func.__name__ for k in compiled} == {"root", "leaf"}  # inlined is in root


def test_progress_counts_the_compiles_numba_makes(toy) -> None:
    reports = []
    expected = kernels_compiled_with([toy.root])
    with CompileProgress(expected, lambda *r: reports.append(r), package="toy_kernels"):
        assert toy.root(1.5) == pytest.approx((3.0 + 1.0) * 3.0)
        toy.root(2)  # another signature of the same kernels counts once
    assert sorted(name for *_, name in reports) == ["leaf", "root"]
    assert [done for done, *_ in reports] == [1, 2]
    assert {total for _, total, _ in reports} == {2}
    toy.unused(1.0)  # after the block: not counted
    assert len(reports) == 2


def test_a_kernel_not_expected_raises_the_total(toy) -> None:
    reports = []
    with CompileProgress([toy.root], lambda *r: reports.append(r), package="toy_kernels"):
        toy.unused(1.0)
    assert reports == [(1, 2, "unused")]


def test_lines_at_each_tenth_and_at_the_end() -> None:
    out = io.StringIO()
    clock = iter(range(0, 1000, 3))
    lines = CompileLines(Console(file=out, width=200), get_time=lambda: next(clock))
    for done in range(1, 41):
        lines(done, 40, f"k{done}")
    printed = out.getvalue().splitlines()
    assert len(printed) == 10
    assert printed[0].startswith("compiling kernels: 4 of 40 done (10%)")
    assert printed[-1].startswith("compiling kernels: 40 of 40 done (100%)")


def test_a_run_compiles_the_step_and_its_checks() -> None:
    names = {f"{k.py_func.__module__}.{k.py_func.__name__}" for k in run_kernels()}
    assert {"floedem.integrate.run_steps", "floedem.neighbours.rebuild_lists"} <= names
    assert "floedem.physics.contact.normal_force" in names  # reached through inlined kernels
    assert "floedem.thermodynamics.column_step" not in names
    assert "floedem.thermodynamics.column_step" in {
        f"{k.py_func.__module__}.{k.py_func.__name__}" for k in run_kernels(thermodynamics=True)
    }
    inlined = [k for k in run_kernels() if k.targetoptions.get("inline") == "always"]
    assert inlined == []


@pytest.mark.slow
def test_a_cold_run_counts_every_kernel_it_compiles(tmp_path) -> None:
    """On an empty cache the command's count ends at its total: the kernels listed are those
    numba compiles (a compile from scratch: minutes)."""
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache")}
    command = [sys.executable, "-m", "floedem.cli", "run", "jam", "--days", "0.001"]
    run = subprocess.run(
        [*command, "--out", str(tmp_path / "j.nc")],
        capture_output=True,
        text=True,
        env=env,
        check=False,
        timeout=3600,
    )
    assert run.returncode == 0, run.stderr
    counts = [line.split(":")[1].split("done")[0].split(" of ") for line in run.stderr.splitlines()
              if line.startswith("compiling kernels:")]  # fmt: skip
    done, total = (int(x) for x in counts[-1])
    assert done == total == len(run_kernels()), textwrap.shorten(run.stderr, 2000)

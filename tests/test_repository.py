"""The repository tracks sources only: what a run, a benchmark or coverage leaves is ignored."""

from __future__ import annotations

import importlib.util
import shutil
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]

LEFT_BY_RUNS = [
    "channel.nc.lock",  # a run's lock beside its output
    "channel.checkpoint.npz",
    "channel.checkpoint.npz.lock",
    "channel.checkpoint.npz.tmp",  # a checkpoint being written
    "sweep/ensemble.nc.1234.tmp",  # a collection being written
    ".coverage",
    "htmlcov/index.html",
    "channel.nc",
]
"""Files that running, benchmarking or measuring coverage in a clone's root leaves behind."""


def _git(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(["git", *args], cwd=ROOT, capture_output=True, text=True, check=False)


@pytest.fixture(scope="module")
def checkout() -> None:
    if shutil.which("git") is None or _git("rev-parse", "--git-dir").returncode != 0:
        pytest.skip("not a git checkout")


@pytest.mark.parametrize("path", LEFT_BY_RUNS)
def test_what_runs_leave_is_ignored(checkout, path: str) -> None:
    assert _git("check-ignore", "-q", "--no-index", path).returncode == 0, (
        f"{path} is not ignored by .gitignore"
    )


def test_no_tracked_file_is_ignored(checkout) -> None:
    tracked_but_ignored = _git("ls-files", "-ci", "--exclude-standard").stdout.split()
    assert tracked_but_ignored == []


def test_ordering_benchmark_leaves_no_locks(tmp_path, monkeypatch) -> None:
    """benchmarks/ordering.py builds a scenario's model only, so it takes no output's lock."""
    spec = importlib.util.spec_from_file_location("ordering", ROOT / "benchmarks" / "ordering.py")
    ordering = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(ordering)
    monkeypatch.chdir(tmp_path)
    model, dt = ordering.build_case("vortex")
    assert model.state.size > 0 and dt > 0
    assert sorted(p.name for p in tmp_path.iterdir()) == []

"""The shell examples of docs/ensembles.md and of the README's ensemble section work.

Each ``floedem`` command of their ``bash`` blocks is taken as written, with substitutions that
keep it short and local: ``--days`` set to a few minutes of simulated time, a scheduler's
address (``tcp://...``) replaced by a ``dask scheduler`` started here on 127.0.0.1 (no other
address is ever contacted), and the files the examples assume (``my.toml``, ``buoys.csv``)
written first. Two variants:

- fast (the default suite): every ``floedem ensemble`` and ``floedem calibrate`` command with
  ``--dry-run`` (its members built and validated, the initial-overlap check included, nothing
  run); the other commands' options parsed;
- slow (``pytest -m slow``): every command run in order, as a user would, and each must end
  with exit status 0.
"""

from __future__ import annotations

import re
import shlex
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from floedem.cli import main

from .conftest import dask_cluster, free_port, invoke

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs" / "ensembles.md"
README = ROOT / "README.md"
README_SECTION = "### Ensembles and calibration (Dask)"
BLOCK = re.compile(r"```bash\n(.*?)```", re.S)
DAYS = "0.005"
"""Simulated days of every example member (7.2 min: a few snapshots' worth of steps)."""
RUNS = ("ensemble", "calibrate")
"""Commands whose members run (days shortened; --dry-run in the fast variant)."""
CALIBRATION_EVALUATIONS = "4"
"""--max-evaluations of an example calibration in the slow variant (the fit, not its end)."""
MY_TOML = """
[run]
scenario = "vortex"
[time]
days = {days}
[domain]
diameter = 4000.0
box_size = 60000.0
[forcing]
x_centre = 30000.0
y_centre = 30000.0
[output]
path = "my.nc"
interval_hours = 0.05
"""
"""The examples' my.toml: a small vortex box (about 100 particles)."""
BUOYS = 4
"""Tracks in the examples' buoys.csv."""


def readme_section() -> str:
    """The README's ensemble section, to the next heading of its level or above."""
    text = README.read_text()
    start = text.index(README_SECTION)
    rest = text[start + len(README_SECTION) :]
    end = re.search(r"^#{1,3} ", rest, re.M)
    return rest[: end.start()] if end else rest


def commands(markdown: str) -> list[list[str]]:
    """The ``floedem`` commands of the text's bash blocks, continuation lines joined and
    comments dropped, as argument lists."""
    out = []
    for block in BLOCK.findall(markdown):
        for line in block.replace("\\\n", " ").splitlines():
            args = shlex.split(line, comments=True)
            if args:
                assert args[0] == "floedem", f"not a floedem command: {line}"
                out.append(args)
    return out


def _set_option(args: list[str], option: str, value: str) -> list[str]:
    if option in args:
        k = args.index(option)
        return [*args[: k + 1], value, *args[k + 2 :]]
    return [*args, option, value]


def shortened(args: list[str], scheduler: str) -> list[str]:
    """An example command made short and local: a scheduler's address is ``scheduler``, and
    members run for DAYS (a calibration reads its days from my.toml)."""
    args = [scheduler if a.startswith("tcp://") else a for a in args]
    if args[1] == "ensemble":
        args = _set_option(args, "--days", DAYS)
    return args


def _observations(folder: Path, config: Path, run: bool) -> None:
    """buoys.csv for my.toml: tracks of a few particles (run: from a run of it; else the
    initial positions at the start and the end, enough to validate)."""
    from floedem.config import load_config

    cfg = load_config(config)
    position = cfg.build().model.state.position
    picks = np.linspace(0, len(position) - 1, BUOYS).astype(int)
    if run:
        r = invoke("run", str(config), "--out", str(folder / "truth.nc"), "--quiet")
        assert r.exit_code == 0, r.output
        import xarray as xr

        from floedem.timeaxis import elapsed_seconds

        with xr.open_dataset(folder / "truth.nc") as ds:
            seconds = elapsed_seconds(ds)
            rows = [
                (f"b{p}", t, float(ds.x.values[k, p]), float(ds.y.values[k, p]))
                for p in picks
                for k, t in enumerate(seconds)
            ]
    else:
        end = cfg.time.days * 86400.0
        rows = [(f"b{p}", t, *map(float, position[p])) for p in picks for t in (0.0, end)]
    pd.DataFrame(rows, columns=["id", "time", "x", "y"]).to_csv(folder / "buoys.csv", index=False)


def _inputs(folder: Path, run: bool) -> None:
    config = folder / "my.toml"
    config.write_text(MY_TOML.format(days=0.05))
    _observations(folder, config, run)


def _parse_only(args: list[str], folder: Path) -> None:
    """The command's options and arguments parsed as the command line would (nothing run)."""
    import click

    command = main.get_command(click.Context(main), args[1])
    assert command is not None, f"floedem has no command {args[1]!r}"
    source = next((a for a in args[2:] if not a.startswith("-")), None)
    if source is not None and not source.endswith(".nc"):
        (folder / source).mkdir(exist_ok=True)  # the folder the example's ensemble would make
    command.make_context(args[1], list(args[2:]))


DOCUMENTS = {"docs": lambda: DOCS.read_text(), "readme": readme_section}


def test_the_documents_have_examples() -> None:
    for name, text in DOCUMENTS.items():
        found = commands(text())
        assert any(a[1] == "ensemble" for a in found), name
        assert any(a[1] == "calibrate" for a in found), name


@pytest.mark.parametrize("document", sorted(DOCUMENTS))
def test_examples_validate(document: str, tmp_path, monkeypatch) -> None:
    """Every example's members validated (``--dry-run``), the other commands parsed."""
    monkeypatch.chdir(tmp_path)
    _inputs(tmp_path, run=False)
    scheduler = f"tcp://127.0.0.1:{free_port()}"  # not contacted by a dry run
    for args in commands(DOCUMENTS[document]()):
        args = shortened(args, scheduler)
        if args[1] in RUNS:
            r = invoke(*args[1:], "--dry-run")
            assert r.exit_code == 0, f"{shlex.join(args)}:\n{r.output}"
            assert "dry run:" in r.output
        else:
            _parse_only(args, tmp_path)
    assert not any(p.is_dir() and (p / "ensemble.json").exists() for p in tmp_path.iterdir())


@pytest.mark.slow
@pytest.mark.parametrize("document", sorted(DOCUMENTS))
def test_examples_run(document: str, tmp_path, monkeypatch) -> None:
    """Every example run in order through the command line, each to exit status 0."""
    monkeypatch.chdir(tmp_path)
    _inputs(tmp_path, run=True)
    with dask_cluster(2) as (scheduler, _):
        for args in commands(DOCUMENTS[document]()):
            args = shortened(args, scheduler)
            if args[1] == "calibrate":
                args = _set_option(args, "--max-evaluations", CALIBRATION_EVALUATIONS)
            r = invoke(*args[1:])
            assert r.exit_code == 0, f"{shlex.join(args)}:\n{r.output}"
    collected = [p / "ensemble.nc" for p in tmp_path.iterdir() if (p / "ensemble.json").exists()]
    assert collected and all(p.exists() for p in collected)
    assert np.all([p.stat().st_size > 0 for p in collected])


PYTHON_BLOCK = re.compile(r"```python\n(.*?)```", re.S)


@pytest.mark.slow
def test_python_example_runs(tmp_path, monkeypatch) -> None:
    """The Python block of docs/ensembles.md as written, its members shortened to DAYS and its
    ``Client()`` pointed at a scheduler on 127.0.0.1 (a notebook's local cluster)."""
    (code,) = PYTHON_BLOCK.findall(DOCS.read_text())
    assert "Client()" in code and "time.days=0.5" in code
    monkeypatch.chdir(tmp_path)
    with dask_cluster(2) as (scheduler, _):
        code = code.replace("Client()", f"Client({scheduler!r})")
        code = code.replace("time.days=0.5", f"time.days={DAYS}")
        namespace: dict = {}
        exec(compile(code, str(DOCS), "exec"), namespace)
        namespace["client"].close()
    final = namespace["ds"].final_max_thickness.values
    assert final.shape == (4,) and np.all(np.isfinite(final)) and np.all(final > 0)
    assert (tmp_path / "jam-sweep" / "ensemble.nc").exists()

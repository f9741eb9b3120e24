"""``floedem plot``, ``animate`` and ``info`` on the output of a small real run."""

from __future__ import annotations

import re
import shutil
import warnings
from pathlib import Path

import click
import numpy as np
import pytest
import xarray as xr
from click.testing import CliRunner
from matplotlib import animation

from floedem import FloedemWarning, Model, OpenBoundary, ParticleState, UniformField, Walls
from floedem.cli.figures import _floedem_warnings, animate, format_time, info, plot
from floedem.output.netcdf import NetCDFWriter
from floedem.plotting import parse_time
from floedem.setup.initial_ice import lattice_positions
from floedem.simulation import Simulation, TimeInterval

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
GIF_SIGNATURES = (b"GIF87a", b"GIF89a")

group = click.Group("floedem")
for command in (plot, animate, info):
    group.add_command(command)


def invoke(*args: str | Path) -> click.testing.Result:
    return CliRunner().invoke(group, [str(a) for a in args])


@pytest.fixture(scope="module")
def run_file(tmp_path_factory) -> Path:
    """50 particles blown along a walled box for 30 min, output every 5 min.

    The right-hand column crosses an open boundary at x = 10.2 km after about 20 min.
    """
    pos = lattice_positions(0, 10e3, 0, 5e3, 1000.0)
    state = ParticleState.from_floes(pos, 1000.0, 0.8, 0.2)
    model = Model(
        state,
        walls=Walls.box(-1e3, -1e3, 16e3, 6e3),
        open_boundaries=[OpenBoundary(start=(10.2e3, -1e3), end=(10.2e3, 6e3), outward=(1, 0))],
        wind=UniformField(10.0, 2.0),
    )
    path = tmp_path_factory.mktemp("run") / "run.nc"
    sim = Simulation(model, stop_time=1800.0)
    sim.add_writer(NetCDFWriter(path, {"scenario": "figure test"}), TimeInterval(300.0))
    sim.run()
    return path


@pytest.fixture
def run_copy(run_file, tmp_path) -> Path:
    """The run file in a fresh folder, so that default output names land there."""
    copy = tmp_path / "run.nc"
    shutil.copy(run_file, copy)
    return copy


def is_png(path: Path) -> bool:
    data = path.read_bytes()
    return len(data) > 1000 and data.startswith(PNG_SIGNATURE)


def is_gif(path: Path) -> bool:
    data = path.read_bytes()
    return len(data) > 1000 and data.startswith(GIF_SIGNATURES)


# ---------------------------------------------------------------------------------------------
# plot


def test_plot_thickness_at_a_time(run_copy, tmp_path) -> None:
    out = tmp_path / "fig.png"
    r = invoke("plot", run_copy, "--time", "15min", "--field", "thickness", "--out", out)
    assert r.exit_code == 0, r.output
    assert r.stdout.strip() == str(out)
    assert is_png(out)


def test_plot_default_is_the_last_time_and_named_after_it(run_copy) -> None:
    r = invoke("plot", run_copy, "--dpi", "40")
    assert r.exit_code == 0, r.output
    out = run_copy.with_name("run_thickness_30min.png")
    assert r.stdout.strip() == str(out)
    assert is_png(out)
    assert "note" not in r.output


def test_plot_time_picks_the_nearest_snapshot(run_copy) -> None:
    r = invoke("plot", run_copy, "--time", "7min", "--dpi", "40")
    assert r.exit_code == 0, r.output
    assert "nearest" in r.output and "5min" in r.output
    assert is_png(run_copy.with_name("run_thickness_5min.png"))
    # past the end: the last output
    r = invoke("plot", run_copy, "--time", "2d", "--dpi", "40")
    assert r.exit_code == 0, r.output
    assert r.stdout.strip().endswith("run_thickness_30min.png")
    # in seconds, exactly on an output: no note
    r = invoke("plot", run_copy, "--time", "600", "--dpi", "40")
    assert r.exit_code == 0, r.output
    assert "nearest" not in r.output
    assert r.stdout.strip().endswith("run_thickness_10min.png")


def test_plot_concentration_with_velocity(run_copy, tmp_path) -> None:
    out = tmp_path / "sub" / "conc.png"  # the folder is made
    r = invoke(
        "plot", run_copy, "--field", "concentration", "--velocity", "--every", "2",
        "--vmin", "70", "--vmax", "90", "--cmap", "viridis", "--out", out,
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert is_png(out)


def test_plot_contours(run_copy, tmp_path) -> None:
    out = tmp_path / "contours.png"
    r = invoke(
        "plot", run_copy, "--contours", "--field", "concentration", "--grid-spacing", "400",
        "--extent", "-1,12,-1,6", "--velocity", "--out", out, "--dpi", "60",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert is_png(out)


def test_plot_contours_says_how_it_smooths(run_copy, tmp_path) -> None:
    """--help states the kernel and the smoothing of --contours; both radii can be set, are
    refused when not positive and are said to be ignored without --contours."""
    shown = invoke("plot", "--help").output
    for words in ("--kernel-radius", "--smoothing-radius", "Wendland C2", "conserved", "lattice"):
        assert words in shown, words
    out = tmp_path / "smooth.png"
    r = invoke(
        "plot", run_copy, "--contours", "--field", "siconc", "--grid-spacing", "500",
        "--kernel-radius", "1200", "--smoothing-radius", "2500", "--out", out, "--dpi", "60",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert is_png(out) and "warning" not in r.output
    r = invoke("plot", run_copy, "--smoothing-radius", "2500", "--out", tmp_path / "p.png")
    assert r.exit_code == 0 and "--smoothing-radius is ignored without --contours" in r.output
    r = invoke("plot", run_copy, "--contours", "--smoothing-radius", "0")
    assert r.exit_code == 2 and "--smoothing-radius" in r.output


def test_plot_of_a_gridded_map_draws_its_coast_or_says_why_not(tmp_path) -> None:
    """``floedem plot OUT_grid.nc`` of a run on a map reads the coast from OUT.nc beside it;
    a gridded file alone is drawn too, with a warning that the map has no coast."""
    from floedem.output.gridded import GriddedWriter
    from floedem.setup.projection import MapProjection

    walls = Walls.box(-1e3, -1e3, 9e3, 5e3).add_polygon([(4e3, 1e3), (6e3, 1e3), (5e3, 3e3)])
    pos = lattice_positions(0, 3e3, 0, 4e3, 1000.0)
    model = Model(
        ParticleState.from_floes(pos, 1000.0, 0.8, 0.2), walls=walls,
        wind=UniformField(8.0, 0.0), projection=MapProjection(lon_0=121.0, lat_0=40.0),
    )  # fmt: skip
    sim = Simulation(model, stop_time=300.0)
    sim.add_writer(NetCDFWriter(tmp_path / "sea.nc"), TimeInterval(300.0))
    sim.add_writer(GriddedWriter(tmp_path / "sea_grid.nc", 1000.0), TimeInterval(300.0))
    sim.run()
    r = invoke("plot", tmp_path / "sea_grid.nc", "--field", "siconc", "--dpi", "60")
    assert r.exit_code == 0, r.output
    assert "warning" not in r.output and is_png(Path(r.output.split()[-1]))
    shutil.copy(tmp_path / "sea_grid.nc", tmp_path / "lone_grid.nc")
    r = invoke("plot", tmp_path / "lone_grid.nc", "--field", "siconc", "--dpi", "60")
    assert r.exit_code == 0, r.output
    assert "warning: coast: lone.nc" in r.output and "no coastline" in r.output


def test_plot_series(run_copy) -> None:
    r = invoke("plot", run_copy, "--series", "--dpi", "60")
    assert r.exit_code == 0, r.output
    out = run_copy.with_name("run_series.png")
    assert r.stdout.strip() == str(out)
    assert is_png(out)
    r = invoke("plot", run_copy, "--series", "--time", "1h", "--out", out)
    assert r.exit_code == 0, r.output
    assert "--time is ignored with --series" in r.output


def test_plot_pdf(run_copy, tmp_path) -> None:
    out = tmp_path / "fig.pdf"
    r = invoke("plot", run_copy, "--out", out)
    assert r.exit_code == 0, r.output
    assert out.read_bytes().startswith(b"%PDF")


# ---------------------------------------------------------------------------------------------
# animate


def test_animate_gif(run_copy, tmp_path) -> None:
    out = tmp_path / "anim.gif"
    r = invoke(
        "animate", run_copy, "--field", "concentration", "--velocity", "--out", out,
        "--fps", "4", "--dpi", "40", "--max-frames", "4",
    )  # fmt: skip
    assert r.exit_code == 0, r.output
    assert r.stdout.strip() == str(out)
    assert "4 frames" in r.output
    assert is_gif(out)


def test_animate_mp4_without_ffmpeg_writes_a_gif(run_copy, tmp_path, monkeypatch) -> None:
    monkeypatch.setattr(animation.writers, "is_available", lambda name: False)
    out = tmp_path / "anim.mp4"
    r = invoke("animate", run_copy, "--out", out, "--dpi", "40", "--stride", "2")
    assert r.exit_code == 0, r.output
    gif = out.with_suffix(".gif")
    assert r.stdout.strip() == str(gif)
    assert "ffmpeg is not available" in r.output and "GIF instead" in r.output
    assert r.output.count("ffmpeg is not available") == 1  # the library's warning is not repeated
    assert "4 frames" in r.output  # 0, 10, 20, 30 min
    assert "Traceback" not in r.output
    assert is_gif(gif)
    assert not out.exists()


def test_animate_default_name(run_copy) -> None:
    r = invoke("animate", run_copy, "--dpi", "30", "--max-frames", "2", "--contours")
    assert r.exit_code == 0, r.output
    written = Path(r.stdout.strip())
    assert written.parent == run_copy.parent
    if animation.writers.is_available("ffmpeg"):
        assert written.name == "run_thickness.mp4"
    else:
        assert written.name == "run_thickness.gif"
        assert is_gif(written)


# ---------------------------------------------------------------------------------------------
# info


def test_info_summarises_the_run(run_file) -> None:
    r = invoke("info", run_file)
    assert r.exit_code == 0, r.output
    with xr.open_dataset(run_file) as ds:
        steps = int(ds.attrs["number_of_steps"])
        inside = int(np.isfinite(ds.x.values[-1]).sum())
    assert 0 < inside < 50  # the right-hand column has left
    out = r.output
    assert "figure test" in out
    assert f"50 ({inside} still in the model at the last output, {50 - inside} have left)" in out
    assert re.search(rf"^steps: +{steps:,}$", out, re.MULTILINE)
    assert re.search(r"^run status: +finished$", out, re.MULTILINE)
    assert "7, t = 0 to 0.02083 d" in out and "every 5min" in out
    assert "ns per particle-step" in out
    assert "has left through open boundaries" in out
    assert "largest thickness" in out and "0.2 m" in out
    assert "concentration" in out and "80 %" in out
    for line in ("thickness", "mass_left", "kinetic_energy"):
        assert line in out
    assert "m s-1" in out and "kg" in out
    assert "Traceback" not in out


# ---------------------------------------------------------------------------------------------
# mistakes


@pytest.fixture
def foreign_files(tmp_path) -> dict[str, Path]:
    text = tmp_path / "notes.txt"
    text.write_text("not a NetCDF file\n")
    other = tmp_path / "other.nc"
    xr.Dataset({"a": ("t", np.arange(3.0))}).to_netcdf(other)
    empty = tmp_path / "empty.nc"
    names = ("x", "y", "u", "v", "diameter", "concentration", "thickness", "mass")
    xr.Dataset(
        {n: (("time", "particle"), np.zeros((0, 3))) for n in names},
        coords={"time": np.zeros(0)},
    ).to_netcdf(empty)
    broken = tmp_path / "broken.nc"
    return {"text": text, "other": other, "empty": empty, "broken": broken}


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (["info", "{missing}"], "does not exist"),
        (["plot", "{missing}"], "does not exist"),
        (["animate", "{missing}"], "does not exist"),
        (["info", "{dir}"], "is a directory"),
        (["info", "{text}"], "not a NetCDF file"),
        (["plot", "{text}"], "not a NetCDF file"),
        (["info", "{broken}"], "cannot be read as NetCDF"),
        (["info", "{other}"], "not floedem output"),
        (["animate", "{other}"], "not floedem output"),
        (["plot", "{empty}"], "no output times"),
        (["plot", "{run}", "--field", "colour"], "'colour'; allowed: concentration, diameter"),
        (["plot", "{run}", "--field", "area_fraction"], "add --contours"),
        (["plot", "{run}", "--contours", "--field", "mass"], "(with --contours)"),
        (["animate", "{run}", "--field", "colour"], "allowed: concentration"),
        (["plot", "{run}", "--time", "soon"], "'--time'"),
        (["plot", "{run}", "--time", "-1h"], "non-negative"),
        (["plot", "{run}", "--extent", "0,1,2"], "four numbers x0,x1,y0,y1 in km"),
        (["plot", "{run}", "--extent", "0,a,1,2"], "four numbers"),
        (["plot", "{run}", "--extent", "5,1,0,2"], "x0 < x1"),
        (["animate", "{run}", "--extent", "0,1,nan,2"], "four numbers"),
        (["plot", "{run}", "--vmin", "5", "--vmax", "1"], "must be > --vmin"),
        (["plot", "{run}", "--vmin", "inf"], "finite"),
        (["plot", "{run}", "--cmap", "rainbowish"], "colour map"),
        (["plot", "{run}", "--every", "0"], "'--every'"),
        (["plot", "{run}", "--out", "{tmp}/fig.xyz"], "unknown figure format"),
        (["animate", "{run}", "--out", "{tmp}/film.png"], "unknown film format"),
        (["animate", "{run}", "--fps", "0"], "'--fps'"),
        (["plot", "{run}", "--contours", "--grid-spacing", "0.001"], "use larger cells"),
    ],
)
def test_mistakes_end_with_one_message_and_status_2(
    args, expected, run_file, foreign_files, tmp_path
) -> None:
    foreign_files["broken"].write_bytes(run_file.read_bytes()[:3000])
    names = {
        "missing": tmp_path / "missing.nc",
        "dir": tmp_path,
        "run": run_file,
        "tmp": tmp_path,
        **foreign_files,
    }
    r = invoke(*(a.format(**names) for a in args))
    assert r.exit_code == 2, r.output
    assert expected in r.output
    assert "Traceback" not in r.output
    assert not isinstance(r.exception, Exception) or isinstance(r.exception, SystemExit)


def test_unwritable_output(run_file, tmp_path) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("")
    r = invoke("plot", run_file, "--out", blocker / "fig.png")  # a folder that is a file
    assert r.exit_code == 2, r.output
    assert "cannot write" in r.output and "Traceback" not in r.output


# ---------------------------------------------------------------------------------------------
# helpers


@pytest.mark.parametrize(
    ("seconds", "text"),
    [(0.0, "0s"), (90.0, "1.5min"), (300.0, "5min"), (1800.0, "30min"), (3600.0, "1h"),
     (86400.0 * 4.5, "4.5d"), (864.0, "14.4min"), (1.25, "1.25s"), (0.5, "0.5s"),
     (86400.0 * 11.9, "11.9d"), (3601.7, "1.00047h")],
)  # fmt: skip
def test_format_time_is_parsed_back(seconds, text) -> None:
    assert format_time(seconds) == text
    assert parse_time(text) == pytest.approx(seconds, rel=1e-5)


def test_floedem_warnings_are_printed_not_raised(capsys) -> None:
    with _floedem_warnings():
        warnings.warn("coarse step", FloedemWarning, stacklevel=1)
    assert "warning: coarse step" in capsys.readouterr().err


def test_info_and_plot_read_the_gridded_output(tmp_path) -> None:
    """floedem's own _grid.nc is summarised, drawn and animated, not refused."""
    from floedem.cli import main as cli

    from .conftest import tiny

    runner = CliRunner()
    assert runner.invoke(cli, ["run", tiny(tmp_path, days=0.05), "--quiet"]).exit_code == 0
    grid = tmp_path / "tiny_grid.nc"
    info = runner.invoke(cli, ["info", str(grid)])
    assert info.exit_code == 0, info.output
    assert "grid:" in info.output and "cells of 1000 m" in info.output
    assert "siconc" in info.output and "output times:    4," in info.output
    png = tmp_path / "grid.png"
    drawn = runner.invoke(cli, ["plot", str(grid), "--field", "siconc", "--out", str(png)])
    assert drawn.exit_code == 0, drawn.output
    assert png.read_bytes().startswith(b"\x89PNG")
    bad = runner.invoke(cli, ["plot", str(grid), "--field", "diameter"])
    assert bad.exit_code == 2 and "--field diameter: not in" in bad.output
    film = tmp_path / "grid.gif"
    made = runner.invoke(cli, ["animate", str(grid), "--field", "sivol", "--out", str(film)])
    assert made.exit_code == 0, made.output
    from PIL import Image

    with Image.open(film) as gif:
        assert gif.n_frames == 4  # one frame per output time

"""The channel case swept over C_a and the restitution e: one `floedem ensemble`, its section of
REPORT.md and its figures.

    python validation/ensemble_sweep.py            # runs the ensemble (local cluster), writes
                                                   # validation/ensemble_sweep.md and the figures
    python validation/ensemble_sweep.py --report   # only the section, from a finished ensemble

The paper's Table 1 prints C_a = 0.015, which gives a free drift of about 6% of the wind;
C_a = 0.0015 gives about 2% (docs/model.md). The sweep runs the channel's ``ca-0.0015`` preset
geometry (its bell mouth and narrow section are calibrated to the paper's front times for
C_a = 0.0015) with C_a from 0.001 to 0.015 and two values of e, and reports the front times
and the jam thickness (:mod:`floedem.analysis.channel`) against C_a, with the paper's values
marked. The full case (11.9 d, 5,700 particles of 1 km) takes about 30 min per member on two
threads, so the sweep is shortened, and says so in its section: ``DAYS`` days (past the paper's
4.5 d at the boom) and particles of ``DIAMETER`` m (about a quarter as many, and a time step
twice as long). The section is written to validation/ensemble_sweep.md and into REPORT.md
between its markers (report.py keeps it when it rewrites the report).
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import xarray as xr

HERE = Path(__file__).resolve().parent
OUTPUT = HERE / "output" / "ensemble-sweep"
FIGURES = HERE / "figures"
SECTION = HERE / "ensemble_sweep.md"
BEGIN, END = "<!-- ensemble-sweep -->", "<!-- /ensemble-sweep -->"
PRESET = "ca-0.0015"
AIR_DRAG = "0.001,0.0015,0.004,0.008,0.015"
RESTITUTION = "0.2,0.8"
DAYS = 6.0
DIAMETER = 2000.0
OUTPUT_HOURS = 2.4
PAPER_AIR_DRAG = (0.0015, 0.015)
"""C_a as the paper's Table 1 prints it (0.015) and the reading of 2% free drift (0.0015)."""
PAPER_TIMES = {"front_bell_time": 2.1, "front_boom_time": 4.5}
"""The paper's front times (d): the front leaves the bell mouth, reaches the boom."""
PAPER_JAM = 1.4
"""The paper's largest thickness along the channel, about 1.4 m, at 11.9 d."""


def command(workers: int | None) -> list[str]:
    """The `floedem ensemble` command of the sweep."""
    cmd = [
        "floedem", "ensemble", "channel",
        "--set", f'run.preset="{PRESET}"',
        "--set", f"domain.diameter={DIAMETER}",
        "--set", f"output.interval_hours={OUTPUT_HOURS}",
        "--days", f"{DAYS}",
        "--vary", f"drag.air_drag_coefficient={AIR_DRAG}",
        "--vary", f"contact.restitution={RESTITUTION}",
        "--out", str(OUTPUT),
    ]  # fmt: skip
    return cmd + (["--workers", str(workers)] if workers else [])


def _value(v: float, unit: str = "") -> str:
    return f"{v:.2f}{unit}" if math.isfinite(v) else f"not by {DAYS:g} d"


def figure(ds: xr.Dataset) -> str:
    """Front times and jam thickness against C_a, one line per e, the paper's values marked."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 4.0), layout="constrained")
    axes = fig.subplots(1, 2)
    ca = ds.drag_air_drag_coefficient.values
    e = ds.contact_restitution.values
    for value, marker in zip(np.unique(e), "os", strict=False):
        rows = np.argsort(np.where(e == value, ca, np.inf))[: int(np.sum(e == value))]
        for name, colour in (("front_bell_time", "tab:blue"), ("front_boom_time", "tab:red")):
            what = "leaves the bell mouth" if name == "front_bell_time" else "reaches the boom"
            axes[0].plot(ca[rows], ds[name].values[rows], marker + "-", color=colour,
                         label=f"front {what}, e = {value:g}")  # fmt: skip
        axes[1].plot(ca[rows], ds.jam_thickness.values[rows], marker + "-", color="k",
                     label=f"e = {value:g}")  # fmt: skip
    for name, t in PAPER_TIMES.items():
        colour = "tab:blue" if name == "front_bell_time" else "tab:red"
        axes[0].axhline(t, color=colour, ls=":", lw=1)
    axes[1].axhline(PAPER_JAM, color="k", ls=":", lw=1, label="paper, about 1.4 m at 11.9 d")
    for ax in axes:
        for value in PAPER_AIR_DRAG:
            ax.axvline(value, color="0.5", ls="--", lw=1)
        ax.set_xscale("log")
        ax.set_xlabel("C_a (dashed: 0.0015 and Table 1's 0.015)")
        ax.legend(fontsize="x-small")
    axes[0].set_ylabel("time (d); dotted: the paper's 2.1 d and 4.5 d")
    axes[1].set_ylabel(f"largest thickness along the channel at {DAYS:g} d (m)")
    FIGURES.mkdir(exist_ok=True)
    name = "ensemble-sweep-channel.png"
    fig.savefig(FIGURES / name, dpi=110)
    return f"figures/{name}"


def section(workers: int | None) -> list[str]:
    """The REPORT.md section from the finished ensemble."""
    with xr.open_dataset(OUTPUT / "ensemble.nc") as ds:
        ds = ds[[
            "member",
            "drag_air_drag_coefficient", "contact_restitution", "front_bell_time",
            "front_boom_time", "jam_thickness", "final_max_thickness",
        ]].load()  # fmt: skip
    image = figure(ds)
    order = np.lexsort((ds.drag_air_drag_coefficient.values, ds.contact_restitution.values))
    lines = [
        BEGIN,
        "## Ensemble: the channel over C_a and e",
        "",
        "Generated by `python validation/ensemble_sweep.py`: one ensemble on a local Dask cluster,",
        "",
        "```",
        " ".join(command(workers)).replace(str(OUTPUT), str(OUTPUT.relative_to(HERE.parent))),
        "```",
        "",
        f"Shortened to fit a laptop: {DAYS:g} days instead of 11.9 (the fronts the paper reports "
        f"come at 2.1 d and 4.5 d) and particles of {DIAMETER:g} m instead of 1 km (about a "
        "quarter as many); the geometry is the `ca-0.0015` preset's, whose bell mouth and "
        "narrow section are calibrated to the paper's front times at C_a = 0.0015. So the jam "
        f"thickness is the one at {DAYS:g} d, not the paper's steady state at 11.9 d.",
        "",
        "| C_a | e | front leaves the bell mouth | front reaches the boom | "
        f"largest thickness along the channel at {DAYS:g} d | thickest particle |",
        "|---|---|---|---|---|---|",
        "| paper | | 2.1 d | 4.5 d | about 1.4 m (11.9 d) | |",
    ]
    for k in order:
        lines.append(
            f"| {ds.drag_air_drag_coefficient.values[k]:g} | {ds.contact_restitution.values[k]:g} "
            f"| {_value(float(ds.front_bell_time.values[k]), ' d')} "
            f"| {_value(float(ds.front_boom_time.values[k]), ' d')} "
            f"| {float(ds.jam_thickness.values[k]):.2f} m "
            f"| {float(ds.final_max_thickness.values[k]):.2f} m |"
        )
    lines += ["", *_findings(ds), "", f"![{image}]({image})", "", END]
    return lines


def _findings(ds: xr.Dataset) -> list[str]:
    """What the table says, in numbers computed from it, and what the members cost."""
    from floedem.ensemble.members import read_result

    ca, e = ds.drag_air_drag_coefficient.values, ds.contact_restitution.values
    low, high = PAPER_AIR_DRAG
    out = []
    for value in np.unique(e):
        at = {c: k for k, c in enumerate(ca) if e[k] == value}
        if low in at and high in at:
            a, b = at[low], at[high]
            out.append(
                f"- e = {value:g}: from C_a = {low:g} to {high:g} the front reaches the boom "
                f"{float(ds.front_boom_time[a] - ds.front_boom_time[b]):.2f} d earlier and the "
                f"jam at {DAYS:g} d is {float(ds.jam_thickness[b] / ds.jam_thickness[a]):.2f} "
                "times as thick."
            )
    pairs = [
        (k, j) for k in range(ca.size) for j in range(ca.size) if ca[k] == ca[j] and e[k] < e[j]
    ]
    if pairs:
        dt = max(abs(float(ds.front_boom_time[k] - ds.front_boom_time[j])) for k, j in pairs)
        dh = max(abs(float(ds.jam_thickness[j] / ds.jam_thickness[k] - 1)) for k, j in pairs)
        out.append(
            f"- The restitution e ({', '.join(f'{v:g}' for v in np.unique(e))}) moves the "
            f"front times by at most {dt:.2f} d and the jam thickness by at most {dh:.0%}."
        )
    walls = [
        r["run_wall_seconds"] / 60
        for r in (read_result(OUTPUT / str(m)) for m in ds.member.values)
        if r and "run_wall_seconds" in r
    ]
    if walls:
        out.append(
            f"- Each member ran {min(walls):.1f} to {max(walls):.1f} min on one numba thread "
            f"({sum(walls):.0f} min in all, on a 2-core machine shared with other work)."
        )
    return out


def write(lines: list[str]) -> None:
    """The section to ensemble_sweep.md and into REPORT.md (replacing an older one)."""
    text = "\n".join(lines) + "\n"
    SECTION.write_text(text)
    report = HERE / "REPORT.md"
    old = report.read_text()
    if BEGIN in old and END in old:
        head, rest = old.split(BEGIN, 1)
        new = head + text.rstrip("\n") + rest.split(END, 1)[1]
    else:
        new = old.rstrip("\n") + "\n\n" + text
    report.write_text(new)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--workers", type=int, default=None, help="local cluster workers")
    parser.add_argument("--report", action="store_true", help="only write the section")
    args = parser.parse_args()
    if not args.report:
        cmd = [sys.executable, "-m", "floedem.cli", *command(args.workers)[1:]]
        subprocess.run(cmd, check=True)
    lines = section(args.workers)
    write(lines)
    print("\n".join(lines))


if __name__ == "__main__":
    main()

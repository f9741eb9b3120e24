"""Write validation/REPORT.md and its figures from the runs of validation/run_cases.py.

    python validation/run_cases.py    # the runs (see REPORT.md for their wall times)
    python validation/report.py       # this script: numbers and figures from their output

Every number in the report is computed here from the runs' NetCDF output.
"""

from __future__ import annotations

import itertools
import json
import math
import tomllib
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
import xarray as xr
from scipy.integrate import solve_ivp

from floedem import plotting
from floedem.analysis.channel import front_times, thickness_profile
from floedem.analysis.floes import particle_areas
from floedem.forcing.fields import VortexField
from floedem.parameters import (
    ModelParameters,
    plastic_stress_factor,
)
from floedem.timeaxis import elapsed_seconds
from floedem.units import DAY

HERE = Path(__file__).parent
OUTPUT = HERE / "output"
FIGURES = HERE / "figures"
PAPER_TIMES = (2.1, 4.5, 11.9)
STEADY_KE_FRACTION = 0.01
"""Steady state: kinetic energy stays below this fraction of the free-drift kinetic energy."""
PREVIOUS = {
    "date": "2026-12-12",
    "reading": "paper-literal (then the only one)",
    "channel-table1": {"t_bell": 2.09, "t_boom": 4.50, "t_steady": 6.95, "h_profile": 3.74},
    "channel-ca-0.0015": {"t_bell": 2.06, "t_boom": 4.50, "t_steady": 8.90, "h_profile": 2.05},
    "vortex": {5: (0.3, 0.5), 12: (0.3, 1.3), 24: (0.6, 2.1)},
}
"""The report before the continuum reading became the default (its runs, as printed then):
the front times and the vortex edge error are to stay within 5% and unchanged."""
FRONT_TOLERANCE = 0.05
READINGS = {
    "": "`continuum` (default: width, strength split, merge 0.5)",
    "-paper-literal": "`paper-literal`",
    "-facet": "`continuum` with `contact_length = facet`",
    "-cell": "`continuum` with `contact_length = cell`",
}
"""The readings run_cases.py runs the jam and ridging checks with, by case-name suffix."""


def steady_time(t: np.ndarray, energy: np.ndarray, reference: float) -> float:
    """First time after which the kinetic energy stays below STEADY_KE_FRACTION of reference."""
    above = np.flatnonzero(energy > STEADY_KE_FRACTION * reference)
    if len(above) == 0:
        return float(t[0])
    if above[-1] == len(t) - 1:
        return math.nan
    return float(t[above[-1] + 1])


def mass_drift(ds: xr.Dataset) -> float:
    total = ds.mass.fillna(0.0).sum("particle").values + ds.mass_left.values
    return float(np.max(np.abs(total / total[0] - 1.0)))


def save(fig, name: str) -> str:
    FIGURES.mkdir(exist_ok=True)
    fig.savefig(FIGURES / name, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return f"figures/{name}"


# ------------------------------------------------------------------------------- channel --
def channel_section(name: str, ds: xr.Dataset) -> tuple[list[str], dict]:
    t = elapsed_seconds(ds) / DAY
    bell_end = float(ds.attrs["boom_x_m"]) - float(ds.attrs["narrow_length_m"])
    boom = float(ds.attrs["boom_x_m"])
    t_bell, t_boom = front_times(ds)
    mass_total = float(ds.mass.isel(time=0).sum())
    u_fd = float(ds.attrs["free_drift_speed_m_s"])
    ke_ref = 0.5 * mass_total * u_fd**2
    t_steady = steady_time(t, ds.kinetic_energy.values, ke_ref)
    last = ds.isel(time=-1)
    bins, n_prof, h_prof = thickness_profile(ds)
    edge = float(bins[0])
    h_max = float(np.nanmax(last.thickness.values))
    theory = channel_jam_theory(ds, bell_end, boom)
    lines = [
        f"### Channel, preset `{ds.attrs['preset']}` ({ds.attrs['preset_description']})",
        "",
        "| quantity | paper | floedem |",
        "|---|---|---|",
        f"| front leaves the bell mouth | 2.1 d | {t_bell:.2f} d |",
        f"| front reaches the boom | 4.5 d | {t_boom:.2f} d |",
        f"| steady state (KE < {STEADY_KE_FRACTION:.0%} of free drift) | 11.9 d | "
        + (f"{t_steady:.2f} d |" if math.isfinite(t_steady) else f"not by {t[-1]:.1f} d |"),
        f"| concentration, ice edge to boom (end of run) | 80% to 100% | "
        f"{100 * n_prof[0]:.0f}% to {100 * n_prof[-1]:.0f}% |",
        f"| largest thickness of the along-channel profile (end of run) | about 1.4 m | "
        f"{np.nanmax(h_prof):.2f} m |",
        f"| largest thickness of one particle (end of run) | - | {h_max:.2f} m |",
        f"| mass drift (particles + left), max relative | - | {mass_drift(ds):.1e} |",
        "",
        theory["text"],
        "",
        "Thickness and concentration along the channel at the end of the run "
        f"(10 bins from the ice edge at x = {edge / 1e3:.1f} km to the boom at "
        f"{boom / 1e3:.1f} km, particle means):",
        "",
        "| x (km) | "
        + " | ".join(f"{0.5 * (a + b) / 1e3:.0f}" for a, b in itertools.pairwise(bins))
        + " |",
        "|---" * (len(bins)) + "|",
        "| N (%) | " + " | ".join(f"{100 * v:.0f}" for v in n_prof) + " |",
        "| h (m) | " + " | ".join(f"{v:.2f}" for v in h_prof) + " |",
        "",
    ]
    figs = []
    start = bell_end - 40e3
    seg = ds.wall_segments.values
    near = (seg[:, 0] >= start) | (seg[:, 2] >= start)
    half = float(np.abs(seg[near][:, [1, 3]]).max()) + 1e3
    zoom = (start, boom + 5e3, -half, half)
    for day in PAPER_TIMES:
        if day * DAY > elapsed_seconds(ds)[-1] + 1:
            continue
        for field in ("thickness", "concentration"):
            fig = plotting.snapshot_figure(ds, day * DAY, field=field, velocity=True, every=4)
            figs.append(save(fig, f"{name}-{field}-{day:g}d.png"))
            fig = plotting.snapshot_figure(
                ds, day * DAY, field=field, velocity=True, every=4, extent=zoom
            )
            figs.append(save(fig, f"{name}-{field}-{day:g}d-narrow.png"))
    fig = plotting.snapshot_figure(
        ds, elapsed_seconds(ds)[-1], field="thickness", contours=True, grid_spacing=2.0e3
    )
    figs.append(save(fig, f"{name}-thickness-contours.png"))
    fig = plotting.snapshot_figure(
        ds, elapsed_seconds(ds)[-1], field="concentration", contours=True, grid_spacing=2.0e3
    )
    figs.append(save(fig, f"{name}-concentration-contours.png"))
    figs.append(save(plotting.time_series_figure(ds), f"{name}-series.png"))
    lines += [f"![{f}]({f})" for f in figs] + [""]
    summary = {
        "h_eq": theory["h_eq"],
        "h_far": theory["h_far"],
        "jam_length": theory["jam_length"],
        "approach": theory["approach"],
        "h_profile": float(np.nanmax(h_prof)),
        "t_bell": t_bell,
        "t_boom": t_boom,
        "t_steady": t_steady,
        "h_max": h_max,
        "n_edge": n_prof[0],
        "n_boom": n_prof[-1],
    }
    return lines, summary


def lateral_ratio_from_jam() -> float | None:
    """k_0 measured in the jam-with-bank-friction run, if it has been run."""
    path = OUTPUT / "jam-friction.nc"
    if not path.exists():
        return None
    with xr.open_dataset(path) as ds:
        return float(json.loads(ds.attrs["jam_measurement"])["lateral_ratio"])


def channel_jam_theory(ds: xr.Dataset, bell_end: float, boom: float) -> dict:
    """Jam theory for the ice stopped in the narrow section at the end of the run.

    The surface stress is the drag on the stopped ice per channel area (from the output), k_0
    the lateral stress ratio measured in the jam-with-bank-friction run, B the narrow width.
    """
    params = ModelParameters(**json.loads(ds.attrs["parameters"]))
    model = json.loads(ds.attrs["model"])
    wind = model["wind"].get("u", 0.0)
    current = model["current"].get("u", 0.0)
    last = ds.isel(time=-1)
    x, u, d = last.x.values, last.u.values, last.diameter.values
    stopped = np.isfinite(x) & (x > bell_end) & (np.abs(u) < 0.01)
    k0 = lateral_ratio_from_jam()
    if stopped.sum() < 10 or k0 is None:
        return {
            "h_eq": math.nan,
            "text": "Jam theory: no stopped ice in the narrow section.",
            "h_far": math.nan,
            "jam_length": math.nan,
            "approach": math.nan,
        }
    width = 2.0 * float(np.abs(ds.wall_segments.values[:, [1, 3]]).min())
    area = 0.25 * math.pi * d[stopped] ** 2
    rel_a, rel_w = wind - u[stopped], current - u[stopped]
    drag = (
        params.ice.air_density * params.drag.air_drag_coefficient * np.abs(rel_a) * rel_a
        + params.ice.water_density * params.drag.water_drag_coefficient * np.abs(rel_w) * rel_w
    ) * area
    tau = float(drag.sum() / (width * (boom - x[stopped].min())))
    from floedem.analysis.jam_theory import equilibrium_thickness

    h_eq = equilibrium_thickness(tau, width, k0, params.contact.friction_coefficient, params)
    h = last.thickness.values[stopped]
    xs = x[stopped]
    far = xs > 0.5 * (xs.min() + boom)
    text = (
        f"Jam theory for the ice stopped in the narrow section (B = {width / 1e3:.0f} km): "
        f"drag on it per channel area tau_s = {tau:.3f} Pa, k_0 = {k0:.2f} (measured in the "
        f"jam run with bank friction), mu = {params.contact.friction_coefficient}: "
        f"h_eq = {h_eq:.2f} m; floedem's mean particle thickness over the downstream half of "
        f"the stopped ice: {h[far].mean():.2f} m."
    )
    approach = width / (2.0 * params.contact.friction_coefficient * k0)
    return {
        "h_eq": h_eq,
        "text": text,
        "h_far": float(h[far].mean()),
        "jam_length": float(boom - xs.min()),
        "approach": approach,
    }


def compare_presets(summaries: dict) -> list[str]:
    """Which channel preset is closer to the paper's numbers, and by how much."""
    if len(summaries) < 2:
        return []
    paper = {"t_steady": 11.9, "h_profile": 1.4, "h_max": math.nan, "n_edge": 0.8, "h_eq": math.nan}
    lines = [
        "### Which channel preset reproduces the paper",
        "",
        "| quantity | paper | " + " | ".join(summaries) + " |",
        "|---|---|" + "---|" * len(summaries),
    ]
    labels = {
        "t_steady": "steady state (d)",
        "h_profile": "largest thickness of the profile (m)",
        "h_max": "largest thickness of one particle (m)",
        "n_edge": "concentration at the ice edge",
        "h_eq": "jam theory h_eq for the narrow section (m)",
    }
    for key, label in labels.items():
        cells = []
        for s in summaries.values():
            v = s[key]
            cells.append(
                "not reached"
                if not math.isfinite(v)
                else (f"{100 * v:.0f}%" if key == "n_edge" else f"{v:.2f}")
            )
        ref = f"{100 * paper[key]:.0f}%" if key == "n_edge" else f"{paper[key]}"
        ref = "-" if ref == "nan" else ref
        lines.append(f"| {label} | {ref} | " + " | ".join(cells) + " |")
    h_err = {k: abs(s["h_profile"] / paper["h_profile"] - 1) for k, s in summaries.items()}
    best = min(h_err, key=h_err.get)
    lines += [
        "",
        f"Closest in the largest thickness of the profile: `{best}` ({100 * h_err[best]:.0f}% "
        "from the "
        f"paper's 1.4 m; the other: "
        + ", ".join(f"`{k}` {100 * v:.0f}%" for k, v in h_err.items() if k != best)
        + ").",
        "",
    ]
    return lines


def differences_section(summaries: dict) -> list[str]:
    """Where floedem differs from the paper, and why (numbers from the runs above)."""
    if not summaries:
        return []
    rows = []
    for name, s in summaries.items():
        rows.append(
            f"`{name}` front times {s['t_bell']:.2f} d and {s['t_boom']:.2f} d (calibrated to "
            f"2.1 d and 4.5 d), largest profile thickness {s['h_profile']:.2f} m, jam theory's "
            f"h_eq {s['h_eq']:.2f} m"
        )
    return [
        "### Where floedem differs from the paper, and why",
        "",
        "- The channel layout (Fig. 3a) is missing from the paper, and so are the lengths of the "
        "bell mouth and the narrow section. floedem calibrates them to the paper's front times, "
        "so those two times agree by construction: " + "; ".join(rows) + ".",
        "- The concentration at the ice edge: the whole pack drifts into the bell mouth, whose "
        "width halves, so by the time the jam forms the ice everywhere has been compressed to "
        "about N_max; the paper's 80% at the steady ice edge is not reproduced by either preset.",
        "- The thickness: with the printed C_a = 0.015 the ice is driven about twice as fast and "
        "the stress on the stopped ice is about five times larger than with C_a = 0.0015, and "
        "the jam ridges far beyond the paper's 1.4 m. Jam theory with bank friction (k_0 "
        "measured in floedem's own jam run) gives more than 1.4 m for either reading of C_a: "
        + "; ".join(
            f"`{k}`: h_eq = {s['h_eq']:.2f} m, floedem {s['h_far']:.2f} m over the downstream "
            f"half of a jam {s['jam_length'] / 1e3:.0f} km long (theory's approach length "
            f"B/(2 mu k_0) = {s['approach'] / 1e3:.0f} km)"
            for k, s in summaries.items()
        )
        + ". A jam shorter than the approach length has not yet reached h_eq. The paper's "
        "1.4 m is thinner than a Mohr-Coulomb jam of this strength holds against these stresses.",
        "- The time step: the paper's 1.83 s is coarser than T_bc/10 from the start, and once "
        "ridged ice is thick enough it is above the stability limit of one contact (next "
        "section). floedem's runs use the automatic T_bc/20 of Eq. (10), recomputed as the ice "
        "thickens.",
        "",
    ]


def paper_dt_section() -> list[str]:
    """How far the channel runs at the paper's 1.83 s got before the step became unstable."""
    lines = []
    for path in sorted(OUTPUT.glob("channel-*-paper-dt.nc")):
        with xr.open_dataset(path) as ds:
            t = float(elapsed_seconds(ds)[-1]) / DAY
            h = float(ds.thickness.isel(time=-1).max())
            status = ds.attrs.get("run_status", "stopped (see the run's log)")
        lines.append(f"- `{path.stem}`: reached {t:.2f} d, largest thickness {h:.2f} m; {status}")
    if lines:
        lines = [
            "### The paper's time step (1.83 s)",
            "",
            "Runs with the paper's fixed step stop once the ridged ice is so stiff that "
            "1.83 s exceeds the stability limit of one contact (Eq. 10 with the thickest "
            "ice):",
            "",
            *lines,
            "",
        ]
    return lines


# -------------------------------------------------------------------------------- vortex --
def vortex_section(ds: xr.Dataset) -> tuple[list[str], dict]:
    wind = VortexField()
    params = ModelParameters(**json.loads(ds.attrs["parameters"]))
    ratio = math.sqrt(
        params.ice.air_density
        * params.drag.air_drag_coefficient
        / (params.ice.water_density * params.drag.water_drag_coefficient)
    )
    share = ratio / (1 + ratio)
    first = ds.isel(time=0)
    y0 = first.y.values
    # the initial ice edge, away from the side walls (which stop the particles next to them)
    edge = np.flatnonzero(np.isclose(y0, y0.min()) & (np.abs(first.x.values - 250e3) < 150e3))
    lines = ["### Vortex (Flato 1993)", ""]
    rows = ["| time | median edge error | largest edge error |", "|---|---|---|"]
    edge_errors = {}
    for hours in (6, 12, 24):
        k = int(np.argmin(np.abs(elapsed_seconds(ds) - hours * 3600.0)))
        t_k = float(elapsed_seconds(ds)[k])
        errs = []
        for i in edge:
            p0 = np.array([first.x.values[i], y0[i]])
            sol = solve_ivp(
                lambda _, p: share * wind.sample(p[:1], p[1:], 0.0)[0],
                (0, t_k),
                p0,
                rtol=1e-9,
                atol=1e-3,
            )
            expected = sol.y[:, -1]
            got = np.array([ds.x.values[k, i], ds.y.values[k, i]])
            travelled = np.hypot(*(expected - p0))
            errs.append(np.hypot(*(got - expected)) / max(travelled, 1.0))
        rows.append(
            f"| {t_k / 3600:.0f} h | {100 * np.median(errs):.1f}% | {100 * np.max(errs):.1f}% |"
        )
        edge_errors[round(t_k / 3600)] = (100 * np.median(errs), 100 * np.max(errs))
    lines += [
        "Ice edge against the free-drift spiral: each particle of the initial ice edge (the row "
        f"facing the vortex, {len(edge)} particles more than 100 km from the side walls) against "
        "the trajectory of free ice at "
        f"{100 * share:.1f}% of the local wind (still water, f = 0), integrated independently; "
        "error relative to the distance travelled:",
        "",
        *rows,
        "",
    ]
    last = ds.isel(time=-1)
    xs, ys = last.x.values, last.y.values
    n, h = last.concentration.values, last.thickness.values
    regions = {
        "within 50 km of the left wall": xs < 50e3,
        "within 100 km of the vortex centre": np.hypot(xs - 250e3, ys - 200e3) < 100e3,
        "everywhere else": (xs >= 50e3) & (np.hypot(xs - 250e3, ys - 200e3) >= 100e3),
    }
    lines += [
        f"Where the ice piles up, day {float(elapsed_seconds(ds)[-1]) / DAY:.0f}:",
        "",
        "| region | particles | mean N | ridged (h > h0) | mean h | largest h |",
        "|---|---|---|---|---|---|",
    ]
    h0 = float(first.thickness.max())
    for label, mask in regions.items():
        lines.append(
            f"| {label} | {mask.sum()} | {100 * n[mask].mean():.1f}% | "
            f"{100 * (h[mask] > h0 * (1 + 1e-9)).mean():.0f}% | {h[mask].mean():.2f} m | "
            f"{h[mask].max():.2f} m |"
        )
    lines += ["", f"Mass drift (max relative): {mass_drift(ds):.1e}.", ""]
    figs = []
    for day in (1, 3, 5):
        if day * DAY > elapsed_seconds(ds)[-1] + 1:
            continue
        fig = plotting.snapshot_figure(ds, day * DAY, field="concentration", velocity=True, every=4)
        figs.append(save(fig, f"vortex-concentration-{day}d.png"))
    figs.append(save(plotting.time_series_figure(ds), "vortex-series.png"))
    lines += [f"![{f}]({f})" for f in figs] + [""]
    return lines, edge_errors


# ----------------------------------------------------------------------------------- jam --
def jam_section(frictionless: xr.Dataset | None, friction: xr.Dataset | None) -> list[str]:
    from floedem.analysis.jam_theory import equilibrium_thickness, jam_thickness

    params = ModelParameters()
    factor = plastic_stress_factor(params)
    lines = ["### Jam against a boom", "", f"K_p gamma_e = {factor:.0f} N/m^3 (phi = 46 deg)."]
    for label, ds in (("no bank friction", frictionless), ("bank friction mu = 0.5", friction)):
        if ds is None:
            lines.append(f"- {label}: not run.")
            continue
        m = json.loads(ds.attrs["jam_measurement"])
        s = np.array(m["x"]) - m["edge"]
        h = np.array(m["thickness"])
        lines += [
            "",
            f"#### {label}",
            "",
            f"Surface stress on the jammed ice (drag per channel area): "
            f"{m['surface_stress']:.3f} Pa; lateral stress ratio k_0 = sigma_yy/sigma_xx "
            f"from the contact stresses in the middle half of the jam: "
            f"{m['lateral_ratio']:.2f}.",
        ]
        fig, ax = plt.subplots(figsize=(7, 3.5))
        ax.plot(np.array(m["x"]) / 1e3, h, "o", label="floedem, particle thickness")
        ax.plot(
            np.array(m["x"]) / 1e3,
            m["volume_per_area"],
            "s",
            ms=4,
            label="floedem, ice volume per channel area",
        )
        if label == "no bank friction":
            theory = jam_thickness(s, 0.5, m["surface_stress"])
            err = h / theory - 1
            ax.plot(np.array(m["x"]) / 1e3, theory, "-", label="theory (wide channel)")
            lines.append(
                f"Particle thickness against sqrt(h0^2 + tau_s s/(K_p gamma_e)) (default "
                f"reading), every bin: largest difference {100 * np.nanmax(np.abs(err)):.1f}% "
                f"(target 10%), mean {100 * np.nanmean(np.abs(err)):.1f}%; in the bin at the "
                f"boom {100 * err[-1]:+.1f}%. Other readings: the next table ('empty': no "
                "particle centre in the bin)."
            )
        else:
            width = float(ds.attrs["width_m"])
            h_eq = equilibrium_thickness(m["surface_stress"], width, m["lateral_ratio"], 0.5)
            far = h[len(h) // 2 : -1]
            ax.axhline(h_eq, color="k", ls="--", label="h_eq with measured k_0")
            lines.append(
                f"Equilibrium thickness sqrt(tau_s B/(2 k_0 mu K_p gamma_e)) with the "
                f"measured k_0: {h_eq:.2f} m; floedem's mean particle thickness over the "
                f"downstream half of the jam: {far.mean():.2f} m "
                f"({100 * (far.mean() / h_eq - 1):+.0f}%)."
            )
        ax.set_xlabel("x (km, boom at 0)")
        ax.set_ylabel("thickness (m)")
        ax.legend(fontsize=8)
        lines += ["", f"![jam]({save(fig, 'jam-' + label.split()[0] + '.png')})", ""]
        if label == "no bank friction":
            lines += jam_readings_table()
    return lines


def jam_bin_errors(ds: xr.Dataset) -> tuple[float, np.ndarray]:
    """The measured drag per channel area (Pa) and each bin's thickness error against the
    wide-channel jam theory, edge to boom (fractions)."""
    from floedem.analysis.jam_theory import jam_thickness

    m = json.loads(ds.attrs["jam_measurement"])
    s = np.array(m["x"]) - m["edge"]
    theory = jam_thickness(s, 0.5, m["surface_stress"])
    return m["surface_stress"], np.array(m["thickness"]) / theory - 1


def jam_readings_table() -> list[str]:
    """The frictionless jam with each plasticity reading (run_cases.py jam-frictionless-*)."""
    lines = [
        "The same jam with each reading of the plastic law (docs/model.md Sec. 4.1), "
        "particle thickness against theory per bin:",
        "",
        "| reading | tau_s (Pa) | error per bin (%), ice edge to boom | largest | "
        "nearest the boom |",
        "|---|---|---|---|---|",
    ]
    for suffix, label in READINGS.items():
        path = OUTPUT / f"jam-frictionless{suffix}.nc"
        if not path.exists():
            lines.append(f"| {label} | not run | | | |")
            continue
        with xr.open_dataset(path) as ds:
            tau, err = jam_bin_errors(ds)
        bins = " ".join("empty" if np.isnan(e) else f"{100 * e:+.1f}" for e in err)
        boom = next(e for e in err[::-1] if np.isfinite(e))  # the bin nearest the boom with ice
        lines.append(
            f"| {label} | {tau:.3f} | {bins} | {100 * np.nanmax(np.abs(err)):.1f}% | "
            f"{100 * boom:+.1f}% |"
        )
    return [*lines, ""]


# ------------------------------------------------------------------------------ ridging --
RIDGING_CHECKS = (
    # (label, setup, measure: wall row h / h_c or largest h_i / h_c, target)
    ("uniform pack, aligned: wall row h/h_c", "pack-aligned", "row", "within 15%"),
    ("uniform pack, jittered: wall row h/h_c", "pack-jittered", "row", "within 15%"),
    ("chain of ten 1 km particles: wall particle h/h_c", "chain", "row", "within 15%"),
    ("100 m at a wall, 3 km behind: largest h_i/h_c", "small-big", "max", "below 1.5"),
    ("polydisperse 0.3-3 km: largest h_i/h_c", "polydisperse", "max", "below 1.5"),
)


def _ridging_value(setup: dict, measure: str) -> tuple[float, bool]:
    if measure == "row":
        value = setup["wall_row_h_mean"] / setup["h_c_wall_force"]
        return value, abs(value - 1) <= 0.15
    return setup["ratio_max"], setup["ratio_max"] < 1.5


def ridging_section() -> list[str]:
    """validation/ridging.py's checks with each reading (run_cases.py ridging-*)."""
    runs = {}
    for suffix in READINGS:
        path = OUTPUT / f"ridging{suffix}.json"
        if path.exists():
            runs[suffix] = json.loads(path.read_text())
    lines = [
        "## Ridging at walls and between unequal particles",
        "",
        "Each reading of the plastic law (docs/model.md Sec. 4.1) on the setups of "
        "`validation/ridging.py` (run by `run_cases.py ridging[-READING]`): a jam against a wall "
        "against the Mohr-Coulomb continuum h_c = sqrt(P/(K_p gamma_e)), P the force on the "
        "wall per width. Every value is 'yes' or 'no' against the issue's target.",
        "",
    ]
    if not runs:
        return [*lines, "Not run.", ""]
    lines += [
        "| check | " + " | ".join(READINGS[k] for k in runs) + " | target |",
        "|---|" + "---|" * len(runs) + "---|",
    ]
    for label, name, measure, target in RIDGING_CHECKS:
        cells = []
        for run in runs.values():
            setup = next(x for x in run["setups"] if x["setup"] == name)
            value, ok = _ridging_value(setup, measure)
            cells.append(f"{value:.2f} ({'yes' if ok else 'no'})")
        lines.append(f"| {label} | " + " | ".join(cells) + f" | {target} |")
    for key, label in (("mass_drift", "largest mass drift"), ("wrong_side", "centres past a wall")):
        cells = [f"{max(x[key] for x in run['setups']):.2g}" for run in runs.values()]
        lines.append(f"| {label} (all setups) | " + " | ".join(cells) + " | 1e-12, 0 |")
    cells = []
    for run in runs.values():
        x = next(x for x in run["setups"] if x["setup"] == "small-big")
        cells.append(f"{x['steps']:,}, {x['dt_min']:.3g} s")
    lines.append("| 100 m / 3 km: steps, smallest dt | " + " | ".join(cells) + " | - |")
    lines.append("")
    for suffix in runs:
        lines += [f"#### {READINGS[suffix]}", ""]
        table = (OUTPUT / f"ridging{suffix}.md").read_text().splitlines()
        lines += [ln for ln in table if not ln.startswith("### ")] + [""]
    return lines


# ------------------------------------------------------------------------ a winter --
LEVEL_ICE_RANGE = (0.1, 0.4)
"""Level ice thickness (m) reported for Liaodong Bay winters (about 0.1-0.4 m)."""
LEBEDEV = (1.33, 0.58)
"""Lebedev's law h = 1.33 theta^0.58 (cm), theta the freezing degree-days (C days)."""


def freezing_degree_days(
    ds: xr.Dataset, lon: np.ndarray, lat: np.ndarray, start: np.ndarray, days: float
) -> np.ndarray:
    """Freezing degree-days (C days, below 0 C) of the run's air temperature file at the given
    places, from each particle's ``start`` (days: when it formed, 0 for the first cover) to
    ``days`` (hourly records)."""
    files = tomllib.loads(ds.attrs.get("config", ""))["thermodynamics"]["atmosphere_files"]
    with xr.open_dataset(files) as air:
        t = air.t2m.isel(valid_time=slice(0, round(days * 24) + 1)).load()
        lons = xr.DataArray(lon, dims="p")
        lats = xr.DataArray(lat, dims="p")
        celsius = (t.interp(longitude=lons, latitude=lats) - 273.15).values
        hours = (t.valid_time.values - t.valid_time.values[0]) / np.timedelta64(1, "h")
        cold = np.maximum(-celsius[1:], 0.0) * np.diff(hours)[:, None]
        formed = hours[1:, None] > 24.0 * np.asarray(start)[None, :]
        return (cold * formed).sum(axis=0) / 24.0


def winter_section(ds: xr.Dataset | None, run: dict | None) -> list[str]:
    """The bohai-winter season: level ice against the published range and Lebedev's law, the
    ice extent, the budgets and the wall time."""
    lines = ["## A winter: bohai-winter (thermodynamics)", ""]
    if ds is None:
        return [*lines, "Not run.", ""]
    days = float(elapsed_seconds(ds.isel(time=-1)) / DAY)
    last = ds.isel(time=-1)
    active = np.isfinite(last.mass.values)
    undeformed = np.nanmax(ds.diameter.values[0])  # every particle starts or forms at this D
    level = active & np.isclose(last.diameter.values, undeformed, rtol=1e-9)
    h = last.thickness.values[level]
    in_range = np.mean((h >= LEVEL_ICE_RANGE[0]) & (h <= LEVEL_ICE_RANGE[1]))
    first = np.argmax(np.isfinite(ds.mass.values), axis=0)  # the record each particle formed at
    formed = ds_days(ds)[first[level]]
    theta = freezing_degree_days(ds, last.lon.values[level], last.lat.values[level], formed, days)
    lebedev = LEBEDEV[0] * theta ** LEBEDEV[1] / 100.0
    area = np.nansum(particle_areas(ds.concentration.values, ds.diameter.values), axis=1) / 1e6
    counts = np.isfinite(ds.mass.values).sum(axis=1)
    mass = np.nansum(ds.mass.values, axis=1) + ds.mass_left.values
    grown = ds.ice_grown.values
    heat_scale = 3.34e5 * max(float(grown[-1]), 1.0)
    mass_error = np.abs(ds.mass_budget_error.values).max() / mass[0]
    heat_error = np.abs(ds.heat_budget_error.values).max() / heat_scale
    lines += [
        f"`floedem run bohai-winter` ({days:.1f} days from 2026-01-01, the shipped synthetic "
        "ERA5/CMEMS-style files of `tools/make_bohai_winter.py`, thermodynamics hourly, "
        "freeze-up on a 3 km grid). Level ice: particles never ridged (D unchanged).",
        "",
        "| quantity | floedem | reference |",
        "|---|---|---|",
        f"| level ice thickness, median (5-95%) | {np.median(h):.2f} m "
        f"({np.percentile(h, 5):.2f}-{np.percentile(h, 95):.2f}) | 0.1-0.4 m (Liaodong Bay) |",
        f"| level ice within 0.1-0.4 m | {100 * in_range:.0f}% of {level.sum():,} | - |",
        f"| level ice formed (first cover, freeze-up) on day, median | {np.median(formed):.1f} "
        "| - |",
        f"| freezing degree-days since it formed, median | {np.median(theta):.0f} C days | - |",
        f"| Lebedev h = 1.33 theta^0.58, median | {np.median(lebedev):.2f} m | same places |",
        f"| floedem / Lebedev, median over the level ice | {np.median(h / lebedev):.2f} | 1 |",
        f"| ice area at 0, 10, 20, {days:.0f} d | "
        + ", ".join(f"{area[np.argmin(np.abs(ds_days(ds) - d))]:,.0f}" for d in (0, 10, 20, days))
        + " km^2 | - |",
        f"| particles at 0 and {days:.0f} d | {counts[0]:,}, {counts[-1]:,} | - |",
        f"| ice grown, melted, removed, left | {grown[-1] / 1e12:.2f}, "
        f"{ds.ice_melted.values[-1] / 1e12:.2f}, {ds.ice_removed.values[-1] / 1e12:.3f}, "
        f"{ds.mass_left.values[-1] / 1e12:.2f} Gt | - |",
        f"| mass budget, largest error / mass | {mass_error:.1e} | 1e-12 |",
        f"| heat budget, largest error / (L grown) | {heat_error:.1e} | 1e-9 |",
    ]
    if run is not None:
        lines.append(
            f"| wall time, threads | {run['wall_seconds'] / 60:.1f} min, {run['threads']} | - |"
        )
    lines += [
        "",
        f"The level ice left at the end is young (formed on day {np.median(formed):.1f}, "
        "median): the outbreaks ridged most of the earlier cover, whose particles shrank. New "
        "ice forms at the collection thickness h_0 = 0.1 m, so it starts thicker than "
        "Lebedev's law gives for the few freezing degree-days since, which sets the ratio "
        "above 1; the thickness range itself lies mostly in the published 0.1-0.4 m. The ice "
        "area falls after day 20 as ridging turns area into thickness, ice leaves through the "
        "open sea and the sun melts it at the leads. The files are synthetic: this checks "
        "that the model behaves as a winter should, not a hindcast.",
        "",
    ]
    return lines


FSD_OBSERVED = (2.0, 3.0)
"""Exponents of power laws fitted to observed floe size distributions (number density of
floe size), about 2-3 in the literature (docs/floes.md)."""


def _fsd_cell(row) -> str:
    alpha = float(row.fsd_exponent)
    if not np.isfinite(alpha):
        return "- (too few floes)"
    return (
        f"{alpha:.2f} +- {float(row.fsd_exponent_error):.2f} ({int(row.fsd_floes_fitted)} floes "
        f">= {float(row.fsd_diameter_min) / 1e3:.1f} km)"
    )


def winter_bonds_section(ds: xr.Dataset | None) -> list[str]:
    """Bonds in the bohai-winter season: when and where the cover breaks, and the floe size
    distribution's exponent against the observed range."""
    lines = ["### Refreezing and break-up in the winter", ""]
    if ds is None or "bonds_intact" not in ds:
        return [*lines, "Not run (the winter output has no bonds).", ""]
    days = ds_days(ds)
    broken = ds.bonds_broken.values
    lines += [
        f"`floedem run bohai-winter --days {days[-1]:.0f}` (bonds on, the scenario's default "
        "since the bonds were added; `validation/run_cases.py bohai-winter-bonds`). Bonds form "
        "hourly where the air over a gap between particles (or a particle and the coast) is "
        "below the freezing point of sea water, and thicken by Stefan's law (docs/model.md, "
        "Sec. 13). Every 5 days:",
        "",
        "| day | bonds intact | broken in the 5 days (tension / shear / ridging / gone) | "
        "floes (landfast) | largest floe | FSD exponent of floe diameter |",
        "|---|---|---|---|---|---|",
    ]
    marks = [int(np.argmin(np.abs(days - d))) for d in np.arange(0.0, days[-1] + 1e-9, 5.0)]
    previous = None
    for k in marks:
        row = ds.isel(time=k)
        causes = "-"
        if previous is not None:
            parts = [
                int(row[f"bonds_broken_{c}"] - ds[f"bonds_broken_{c}"].isel(time=previous))
                for c in ("tension", "shear", "ridging", "gone")
            ]
            causes = f"{sum(parts):,} ({' / '.join(f'{p:,}' for p in parts)})"
        lines.append(
            f"| {days[k]:.0f} | {int(row.bonds_intact):,} | {causes} | "
            f"{int(row.floe_count):,} ({int(row.landfast_floe_count):,}) | "
            f"{float(row.largest_floe_area) / 1e6:,.0f} km^2 | {_fsd_cell(row)} |"
        )
        previous = k
    # when: the day with most bonds broken; where: the particles that lost bonds that day
    per_day = np.interp(np.arange(0, np.floor(days[-1]) + 1), days, broken)
    daily = np.diff(per_day)
    busiest = int(np.argmax(daily)) if len(daily) else 0
    a = int(np.argmin(np.abs(days - busiest)))
    b = int(np.argmin(np.abs(days - (busiest + 1))))
    lost = ds.bond_count.values[a] - ds.bond_count.values[b]
    where = np.isfinite(lost) & (lost > 0)
    place = "-"
    if where.any() and "lon" in ds:
        lon = ds.lon.values[b][where]
        lat = ds.lat.values[b][where]
        place = (
            f"{np.nanmedian(lon):.2f} E, {np.nanmedian(lat):.2f} N (median of {where.sum():,} "
            f"particles; 10-90%: {np.nanpercentile(lon, 10):.2f}-{np.nanpercentile(lon, 90):.2f} "
            f"E, {np.nanpercentile(lat, 10):.2f}-{np.nanpercentile(lat, 90):.2f} N)"
        )
    alphas = ds.fsd_exponent.values
    fitted = np.isfinite(alphas)
    inside = np.mean((alphas[fitted] >= FSD_OBSERVED[0]) & (alphas[fitted] <= FSD_OBSERVED[1]))
    lines += [
        "",
        f"- Most bonds broke on day {busiest}-{busiest + 1}: {daily[busiest]:,.0f} of "
        f"{broken[-1]:,.0f} over the run, at {place}.",
        f"- FSD exponent (number density of floe diameter): median "
        f"{np.nanmedian(alphas):.2f} over the {fitted.sum()} snapshots with a fit, "
        f"{100 * inside:.0f}% of them within the observed {FSD_OBSERVED[0]:.0f}-"
        f"{FSD_OBSERVED[1]:.0f}.",
        "",
    ]
    return lines


def landfast_section(coast: xr.Dataset | None, head: xr.Dataset | None) -> list[str]:
    """The landfast bay: when the cover breaks out, against the estimate of docs/model.md
    Sec. 13.5, and the floes it breaks into."""
    lines = ["## Landfast ice: break-out of a bonded cover (landfast)", ""]
    if coast is None and head is None:
        return [*lines, "Not run.", ""]
    lines += [
        "| run | break-out estimate U* (head) | whole up to | broken by | bay emptied (ice "
        "inside < 10%) | bonds broken: tension / shear / ridging | most floes | FSD exponent "
        "then |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for name, ds in (("frozen to the head", head), ("frozen to the whole coast", coast)):
        if ds is None:
            continue
        config = tomllib.loads(ds.attrs["config"])
        wind_max = config["forcing"]["wind_max"]
        ramp = config["forcing"]["ramp_days"]
        days = ds_days(ds)
        wind = wind_max * np.minimum(1.0, days / ramp)
        area = particle_areas(ds.concentration.values, ds.diameter.values)
        whole = ds.largest_floe_area.values >= 0.5 * np.nansum(area[0])
        u_star = float(ds.attrs["breakout_wind_head_m_s"])
        split = int(np.argmax(~whole)) if (~whole).any() else None
        held = f"{wind[split - 1]:.1f} m/s ({wind[split - 1] / u_star:.2f} U*)" if split else "-"
        gone = (
            f"{wind[split]:.1f} m/s ({wind[split] / u_star:.2f} U*), day {days[split]:.2f}"
            if split is not None
            else f"whole to the end ({wind[-1]:.1f} m/s)"
        )
        length = float(ds.attrs["bay_length_m"])
        inside = np.nansum(np.where(ds.x.values < length, area, 0.0), axis=1) / np.nansum(area[0])
        empty = int(np.argmax(inside < 0.1)) if (inside < 0.1).any() else None
        emptied = f"day {days[empty]:.2f}" if empty is not None else f"{inside[-1]:.0%} left"
        most = ds.isel(time=int(np.argmax(ds.floe_count.values)))
        causes = " / ".join(
            f"{int(ds[f'bonds_broken_{c}'].values[-1]):,}" for c in ("tension", "shear", "ridging")
        )
        lines.append(
            f"| {name} | {u_star:.1f} m/s | {held} | {gone} | {emptied} | {causes} | "
            f"{int(most.floe_count):,} (day {float(elapsed_seconds(most) / DAY):.2f}) | "
            f"{_fsd_cell(most)} |"
        )
    lines += [
        "",
        '"Whole up to" is the wind at the last snapshot whose largest floe still held half the '
        'cover\'s area, "broken by" the first where none did (snapshots every 1.2 h of a wind '
        "ramping over the run). The head-anchored run has an even cover (the estimate's case); "
        "the default, frozen to the whole coast, has its thickness varied by +-30%, and a bond "
        "is as thick as the thinner particle it joins, so its bonds are weaker on average. Floes "
        "are the clusters still bonded; ice that has left through the open sea beyond the mouth "
        "is no longer counted.",
        "",
    ]
    if coast is not None and "floe_id" in coast:
        most = float(elapsed_seconds(coast.isel(time=int(np.argmax(coast.floe_count.values)))))
        figs = [
            save(plotting.snapshot_figure(coast, t, field="floe_id"), f"landfast-floes-{k}.png")
            for k, t in enumerate((most - 0.15 * DAY, most, most + 0.25 * DAY))
        ]
        lines += [
            "The default bay as it breaks up, coloured by floe (before, at and after the snapshot "
            "with the most floes):",
            "",
            *[f"![landfast floes]({f})" for f in figs],
            "",
        ]
    return lines


def ds_days(ds: xr.Dataset) -> np.ndarray:
    return np.asarray(elapsed_seconds(ds), dtype=float) / DAY


# ------------------------------------------------------------------ against the previous --
def previous_section(summaries: dict, edge_errors: dict | None) -> list[str]:
    """Front times and the vortex edge error against the report before the default changed."""
    lines = [
        "### Against the previous report",
        "",
        f"The report of {PREVIOUS['date']} ran with the {PREVIOUS['reading']} reading; the "
        f"front times are to stay within {FRONT_TOLERANCE:.0%} of it and the vortex edge error "
        "unchanged.",
        "",
        "| case | quantity | previous | now | change |",
        "|---|---|---|---|---|",
    ]
    names = {"t_bell": "front leaves the bell mouth (d)", "t_boom": "front reaches the boom (d)"}
    names |= {"t_steady": "steady state (d)", "h_profile": "largest profile thickness (m)"}
    for case, summary in summaries.items():
        for key, label in names.items():
            before, now = PREVIOUS[case][key], summary[key]
            change = now / before - 1
            mark = ""
            if key in ("t_bell", "t_boom"):
                mark = " (yes)" if abs(change) <= FRONT_TOLERANCE else " (no)"
            lines.append(
                f"| {case} | {label} | {before:.2f} | {now:.2f} | {100 * change:+.1f}%{mark} |"
            )
    for hours, (median, largest) in (edge_errors or {}).items():
        before = PREVIOUS["vortex"].get(hours)
        if before is None:
            continue
        lines.append(
            f"| vortex | edge error at {hours} h, median / largest (%) | "
            f"{before[0]:.1f} / {before[1]:.1f} | {median:.1f} / {largest:.1f} | "
            f"{median - before[0]:+.1f} / {largest - before[1]:+.1f} points |"
        )
    return [*lines, ""]


def main() -> None:
    runs = {
        p.name.removesuffix(".run.json"): json.loads(p.read_text())
        for p in sorted(OUTPUT.glob("*.run.json"))
    }
    lines = [
        "# floedem validation report",
        "",
        "Generated by `python validation/report.py` from the output of "
        "`python validation/run_cases.py`. Every number below is computed from that output.",
        "",
        "## Runs",
        "",
        "| case | particles | steps | dt (s) | threads | wall time | ns per particle-step |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in runs.items():
        lines.append(
            f"| {name} | {r['particles']:,} | {r['steps']:,} | {r['dt_min']:.3g}-"
            f"{r['dt_max']:.3g} | {r['threads']} | {r['wall_seconds'] / 60:.1f} min | "
            f"{r['ns_per_particle_step']:.0f} |"
        )
    lines += ["", "## Results", ""]
    summaries = {}
    for name in ("channel-table1", "channel-ca-0.0015"):
        path = OUTPUT / f"{name}.nc"
        if path.exists():
            with xr.open_dataset(path) as ds:
                section, summaries[name] = channel_section(name, ds.load())
            lines += section
    lines += compare_presets(summaries)
    lines += differences_section(summaries)
    lines += paper_dt_section()
    path = OUTPUT / "vortex.nc"
    edge_errors = None
    if path.exists():
        with xr.open_dataset(path) as ds:
            section, edge_errors = vortex_section(ds.load())
        lines += section
    lines += previous_section(summaries, edge_errors)
    jams = {}
    for key in ("jam-frictionless", "jam-friction"):
        p = OUTPUT / f"{key}.nc"
        jams[key] = xr.open_dataset(p).load() if p.exists() else None
    lines += jam_section(jams["jam-frictionless"], jams["jam-friction"])
    lines += ridging_section()
    winter = OUTPUT / "bohai-winter.nc"
    if winter.exists():
        with xr.open_dataset(winter) as ds:
            lines += winter_section(ds.load(), runs.get("bohai-winter"))
    else:
        lines += winter_section(None, None)
    bonded = OUTPUT / "bohai-winter-bonds.nc"  # a shorter winter run with bonds (run_cases.py)
    if bonded.exists() or winter.exists():
        with xr.open_dataset(bonded if bonded.exists() else winter) as ds:
            lines += winter_bonds_section(ds.load())
    fast = {}
    for key in ("landfast", "landfast-head"):
        p = OUTPUT / f"{key}.nc"
        fast[key] = xr.open_dataset(p).load() if p.exists() else None
    lines += landfast_section(fast["landfast"], fast["landfast-head"])
    sweep = HERE / "ensemble_sweep.md"  # written by ensemble_sweep.py from its own ensemble
    if sweep.exists():
        lines += ["", *sweep.read_text().splitlines()]
    (HERE / "REPORT.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))


if __name__ == "__main__":
    main()

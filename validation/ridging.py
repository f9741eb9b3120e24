"""Ridging checks: a jam against a wall from floedem against a Mohr-Coulomb continuum.

    python validation/ridging.py                                  # every setup, full length
    python validation/ridging.py --setup chain small-big          # some of them
    python validation/ridging.py --plasticity reading=paper-literal
    python validation/ridging.py --quick --markdown ridging.md    # test-length runs, a table

Each setup drives ice along +x with a uniform current (or wind) into a wall across a straight
channel of width B whose side walls are frictionless (``wall_friction_coefficient = 0``: the
walls carry no shear, so the whole drag must reach the end wall and the 1-D continuum
applies). It runs until the jam is steady (kinetic energy; see :func:`run_to_steady`) and then
compares the particles' thickness with references computed here from the state arrays and the
model's parameters only, never from the contact code:

* ``h_c(x) = sqrt(P(x) / (K_p gamma_e))``, the thickness at which a fully packed (N = 1)
  Mohr-Coulomb cover carries the force per unit width ``P(x)`` = (drag on the ice upstream of
  x) / B. The drag on a particle is the one of the momentum equation (docs/model.md, Sec. 2),
  ``A (rho_a C_a |W - V| (W - V) + rho_w C_w |C - V| (C - V))`` with ``A = pi D^2 / 4`` (times N
  when ``drag_area = "floes"``), evaluated at the particle's velocity (0 at steady state).
  For particle i, ``P_i = P(x_i + D_i/2)``: the drag of every particle whose centre lies
  upstream of i's downstream edge, its own included (the load on i's downstream contacts). Its
  reference thickness is ``max(h_i(0), h_c(x_i))``: ice below its yield pressure keeps its
  initial floe thickness.
* ``h_wall_force = sqrt(F_wall / (B K_p gamma_e))`` from the measured normal force on the end
  wall (the contact force of a copy of the model whose only wall is the end wall, minus that of
  a copy without walls: the pair forces are the same in both and cancel). At steady state it
  equals ``h_c`` at the wall (force balance: ``F_wall`` = total drag).
* ``h_wall_volume``: the continuum jam with the same ice volume per width ``V`` and the same drag
  per channel area ``tau`` (total drag / (B L), L the extent of the ice from its upstream edge
  to the wall). Its profile ``h(s)^2 = h_0^2 + tau s / (K_p gamma_e)`` from the upstream edge,
  ``h_0`` the initial ``h N`` (the loose ice spread to N = 1), integrates to V over its length;
  at the wall ``h^3 = h_0^3 + 1.5 tau V / (K_p gamma_e)``.

The forcing rises over the setup's ramp (1 h, in RAMP_STAGES steps of the drag) so that the ice
arrives slowly and the jam forms quasi-statically, as the continuum assumes: with the full
10 m/s wind from the start, the 3 km particle of small-big hits the small one at about 0.5 m/s
and crushes it to h = 96 m instead of the quasi-static 25.5 m (the packs and the chain do not
depend on the ramp: 0.90-0.92 m at the wall with no ramp, 1 h or 3 h). ``--ramp 0`` runs
without it.

The builders take the :class:`~floedem.parameters.ModelParameters` to use and return a
:class:`~floedem.model.Model`; :func:`run_setup` runs one and measures it. ``--plasticity
key=value`` sets fields of ``PlasticityParameters`` (e.g. ``reading=paper-literal``).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time as wallclock
from collections.abc import Callable
from dataclasses import dataclass, field

import numba
import numpy as np
from pydantic import ValidationError

from floedem.boundaries import Walls
from floedem.forcing.fields import UniformField
from floedem.model import Model
from floedem.parameters import (
    ModelParameters,
    PlasticityParameters,
    plastic_stress_factor,
)
from floedem.simulation import Simulation, TimeInterval
from floedem.state import ParticleState
from floedem.units import HOUR

THICKNESS = 0.2
"""Initial floe thickness h of every setup (m), Table 1's."""
CONCENTRATION = 0.8
"""Initial concentration N of every setup (-), Table 1's."""
CURRENT = 0.3
"""Current towards the wall (m/s) of the packs and the chain: tau = rho_w C_w C^2 = 0.41 Pa on
each particle's disk, which gives h_c = 1.09 m at the wall of the 10 x 10 pack."""
WIND = 10.0
"""Wind towards the wall (m/s) of small-big (still water): 1.95 Pa with C_a = 0.015."""
GAP = 10.0
"""Initial distance between the ice and the end wall (m) of the packs and the chain."""
RAMP_STAGES = 30
"""Steps of the forcing ramp: the drag on ice at rest rises by 1/RAMP_STAGES at each."""
CHANNEL_MARGIN = 0.5
"""Side walls extend this fraction of the ice's initial extent beyond its upstream edge."""


# --------------------------------------------------------------------------- parameters --
def ridging_parameters(
    parameters: ModelParameters | None = None, **plasticity: object
) -> ModelParameters:
    """``parameters`` (default: Table 1's) with frictionless walls and the given plasticity.

    ``plasticity`` are fields of :class:`PlasticityParameters` replacing those of
    ``parameters`` (a bad or unknown one raises pydantic's ``ValidationError``).
    """
    p = parameters or ModelParameters()
    fields = {**p.plasticity.model_dump(exclude_unset=True), **plasticity}
    return p.model_copy(
        update={
            "contact": p.contact.model_copy(update={"wall_friction_coefficient": 0.0}),
            "plasticity": PlasticityParameters(**fields),
        }
    )


def _frictionless(parameters: ModelParameters | None) -> ModelParameters:
    p = parameters or ModelParameters()
    if p.contact.wall_friction_coefficient == 0.0:
        return p
    return p.model_copy(
        update={"contact": p.contact.model_copy(update={"wall_friction_coefficient": 0.0})}
    )


# ----------------------------------------------------------------------------- builders --
def _channel(width: float, upstream_x: float, side_walls: bool = True) -> Walls:
    """End wall at x = 0 across y in [-B/2, B/2]; side walls from ``upstream_x`` to it."""
    half = 0.5 * width
    if not side_walls:
        return Walls().add_polyline([(0.0, half), (0.0, -half)])
    return Walls().add_polyline(
        [(upstream_x, half), (0.0, half), (0.0, -half), (upstream_x, -half)]
    )


def _model(
    position: np.ndarray,
    diameter: np.ndarray | float,
    width: float,
    parameters: ModelParameters | None,
    current: float = 0.0,
    wind: float = 0.0,
    side_walls: bool = True,
) -> Model:
    position = np.asarray(position, dtype=np.float64).reshape(-1, 2)
    diameter = np.broadcast_to(np.asarray(diameter, dtype=np.float64), (len(position),)).copy()
    p = _frictionless(parameters)
    state = ParticleState.from_floes(
        position, diameter, CONCENTRATION, THICKNESS, ice_density=p.ice.ice_density
    )
    extent = float(-(position[:, 0] - 0.5 * diameter).min())
    walls = _channel(width, -(1.0 + CHANNEL_MARGIN) * extent - diameter.max(), side_walls)
    _check_layout(state, width)
    return Model(
        state,
        p,
        walls=walls,
        wind=UniformField(wind, 0.0),
        current=UniformField(current, 0.0),
    )


def _check_layout(state: ParticleState, width: float) -> None:
    """No initial overlap with the walls or between particles (touching is allowed)."""
    x, y = state.position.T
    r = 0.5 * state.diameter
    tol = 1e-9 * width
    if (x + r > tol).any() or (np.abs(y) + r > 0.5 * width + tol).any():
        raise ValueError("ridging setup: a particle overlaps a wall")
    dx = x[:, None] - x[None, :]
    dy = y[:, None] - y[None, :]
    gap = np.hypot(dx, dy) - (r[:, None] + r[None, :])
    np.fill_diagonal(gap, np.inf)
    if gap.min() < -tol:
        raise ValueError(f"ridging setup: particles overlap by {-gap.min():.3g} m")


def uniform_pack(
    jitter: bool,
    parameters: ModelParameters | None = None,
    rows: int = 10,
    columns: int = 10,
    diameter: float = 1000.0,
    seed: int = 20140101,
) -> Model:
    """``rows`` x ``columns`` particles of D = 1 km, h = 0.2 m, N = 0.8 in a channel B = columns D.

    Square lattice of spacing D, its front row ``GAP`` from the end wall, driven by a 0.3 m/s
    current (no wind). ``jitter``: seeded diameters 0-5% smaller than D and centres moved by up
    to 90% of the room this leaves in each lattice cell (at most 22.5 m, 2.25% of D) in x and
    y, so that every disk stays inside its cell: no overlaps.
    """
    rng = np.random.default_rng(seed)
    width = columns * diameter
    ix, iy = np.meshgrid(np.arange(rows), np.arange(columns), indexing="ij")
    cx = -GAP - (ix.ravel() + 0.5) * diameter
    cy = -0.5 * width + (iy.ravel() + 0.5) * diameter
    d = np.full(cx.size, diameter)
    if jitter:
        d = diameter * (1.0 - 0.05 * rng.random(cx.size))
        room = 0.5 * (diameter - d) * 0.9
        cx = cx + room * rng.uniform(-1.0, 1.0, cx.size)
        cy = cy + room * rng.uniform(-1.0, 1.0, cx.size)
    return _model(np.column_stack([cx, cy]), d, width, parameters, current=CURRENT)


def chain(
    parameters: ModelParameters | None = None, count: int = 10, diameter: float = 1000.0
) -> Model:
    """``count`` touching 1 km particles in a row in a 1 km-wide strip, ``GAP`` from the wall.

    h = 0.2 m, N = 0.8, driven by a 0.3 m/s current. The particles touch the side walls with
    zero overlap; nothing pushes them sideways, so the strip's walls only keep them in line.
    """
    cx = -GAP - (np.arange(count) + 0.5) * diameter
    return _model(np.column_stack([cx, np.zeros(count)]), diameter, diameter, parameters, CURRENT)


def small_big(
    parameters: ModelParameters | None = None,
    small: float = 100.0,
    big: float = 3000.0,
    side_walls: bool = True,
) -> Model:
    """A 100 m particle touching the wall and a 3 km one touching it from behind, on y = 0.

    h = 0.2 m, N = 0.8, in a 3 km-wide strip (the big particle touches its frictionless side
    walls with zero overlap; by symmetry no force acts sideways, and ``side_walls=False`` gives
    the same run), driven by a 10 m/s wind over still water (1.95 Pa on the big disk, so that
    h_c = 1.30 m over its width).
    """
    position = [[-0.5 * small, 0.0], [-small - 0.5 * big, 0.0]]
    return _model(position, [small, big], big, parameters, wind=WIND, side_walls=side_walls)


def polydisperse_pack(
    parameters: ModelParameters | None = None,
    count: int = 120,
    d_min: float = 300.0,
    d_max: float = 3000.0,
    width: float = 15000.0,
    seed: int = 20140102,
    tries: int = 100,
) -> Model:
    """``count`` particles, D log-uniform in [300 m, 3 km] (seeded), in a 15 km channel.

    Laid by ballistic deposition towards the wall, in random order: a particle moves from far
    upstream along +x at a fixed y until it is ``GAP`` from the wall or 1 m from a particle
    already laid; of ``tries`` random y (clear of the side walls) it keeps the one that gets
    furthest downstream, which fills the holes (area fraction about 0.75 instead of 0.3 for a
    single try). A random, irregular pack without overlaps. h = 0.2 m, N = 0.8, 0.3 m/s current.
    """
    rng = np.random.default_rng(seed)
    d = np.exp(rng.uniform(math.log(d_min), math.log(d_max), count))
    pos = np.zeros((count, 2))
    for k in range(count):
        r = 0.5 * d[k]
        ys = rng.uniform(-0.5 * width + r + 1.0, 0.5 * width - r - 1.0, tries)
        reach = r + 0.5 * d[:k] + 1.0
        dy = np.abs(pos[:k, 1][None, :] - ys[:, None])
        stop = pos[:k, 0][None, :] - np.sqrt(np.maximum(reach**2 - dy**2, 0.0))
        x = np.where(dy < reach, stop, np.inf).min(axis=1, initial=np.inf)
        x = np.minimum(x, -GAP - r)
        best = int(np.argmax(x))
        pos[k] = x[best], ys[best]
    return _model(pos, d, width, parameters, current=CURRENT)


@dataclass(frozen=True)
class Setup:
    """One check: how to build it and how long to run it (full and test length)."""

    name: str
    build: Callable[[ModelParameters | None, bool], Model]
    stop_time: float
    """Longest simulated time of the full run (s); it stops earlier once steady."""
    quick_stop_time: float
    """Longest simulated time of the test-length run (s); only polydisperse has a smaller
    test-length pack, the others are fast enough at full size."""
    check_interval: float
    """Simulated time between steadiness checks (s)."""
    ramp: float
    """The forcing rises in RAMP_STAGES steps over this time (s), so that the ice arrives
    slowly and the jam forms quasi-statically; 0: full forcing from the start."""
    description: str


SETUPS = {
    s.name: s
    for s in (
        Setup(
            "pack-aligned",
            lambda p, quick: uniform_pack(False, p),
            48 * HOUR,
            24 * HOUR,
            0.5 * HOUR,
            1 * HOUR,
            "10 x 10 D = 1 km on a square lattice, B = 10 km, current 0.3 m/s",
        ),
        Setup(
            "pack-jittered",
            lambda p, quick: uniform_pack(True, p),
            48 * HOUR,
            24 * HOUR,
            0.5 * HOUR,
            1 * HOUR,
            "as pack-aligned, D 0-5% smaller and centres moved by up to 2.25% of D (seeded)",
        ),
        Setup(
            "chain",
            lambda p, quick: chain(p),
            48 * HOUR,
            24 * HOUR,
            0.5 * HOUR,
            1 * HOUR,
            "10 x D = 1 km in a row in a 1 km strip, current 0.3 m/s",
        ),
        Setup(
            "small-big",
            lambda p, quick: small_big(p),
            12 * HOUR,
            6 * HOUR,
            0.25 * HOUR,
            1 * HOUR,
            "D = 100 m at the wall, D = 3 km behind, 3 km strip, wind 10 m/s",
        ),
        Setup(
            "polydisperse",
            lambda p, quick: (
                polydisperse_pack(p, 60, width=10e3) if quick else polydisperse_pack(p)
            ),
            48 * HOUR,
            24 * HOUR,
            0.5 * HOUR,
            1 * HOUR,
            "120 x D log-uniform 0.3-3 km, ballistic deposition, B = 15 km, current 0.3 m/s "
            "(test length: 60 in B = 10 km)",
        ),
    )
}


# ----------------------------------------------------------------------------- geometry --
@dataclass(frozen=True)
class Channel:
    """The end wall (x = wall_x, from y = -B/2 to B/2) and the side walls at y = +-B/2."""

    wall_x: float
    width: float
    side_walls: bool


def channel_of(model: Model) -> Channel:
    """Read the channel from the model's walls: the one segment across x (the end wall)."""
    seg = model.walls.segments
    across = np.flatnonzero(seg[:, 0] == seg[:, 2])
    if len(across) != 1:
        raise ValueError("ridging: expected exactly one wall segment across the channel")
    x0, y0, _, y1 = seg[across[0]]
    return Channel(float(x0), float(abs(y1 - y0)), len(seg) > 1)


# --------------------------------------------------------------------------- references --
def strength_factor(parameters: ModelParameters) -> float:
    """K_p gamma_e (N/m^3), the N = 1 plastic pressure per h^2."""
    return plastic_stress_factor(parameters)


def ice_mass(model: Model) -> float:
    """Mass of the active particles recomputed from their floes, sum rho_i h N pi D^2/4 (kg)."""
    s = model.state
    rho = model.parameters.ice.ice_density
    floes = rho * s.thickness * s.concentration * 0.25 * math.pi * s.diameter**2
    return float(floes[s.active].sum())


def drag_on_particles(model: Model, time: float = 0.0) -> np.ndarray:
    """Air plus water drag on each particle (N), (n, 2), as the momentum equation applies it.

    Computed here from the parameters (not from the kernels' constants): A = pi D^2/4 (times N
    for drag_area = "floes"), stress rho C |U - V| (U - V) for wind and current.
    """
    s = model.state
    p = model.parameters
    area = 0.25 * math.pi * s.diameter**2
    if p.drag.drag_area == "floes":
        area = area * s.concentration
    out = np.zeros((s.size, 2))
    for fluid, coefficient in (
        (model.wind, p.ice.air_density * p.drag.air_drag_coefficient),
        (model.current, p.ice.water_density * p.drag.water_drag_coefficient),
    ):
        rel = fluid.sample(*s.position.T, time) - s.velocity
        out += (coefficient * area * np.hypot(*rel.T))[:, None] * rel
    out[~s.active] = 0.0
    return out


def initial_drag(model: Model, initial: ParticleState) -> float:
    """Drag along x on the initial particles at rest under the full forcing (N)."""
    p = model.parameters
    area = 0.25 * math.pi * initial.diameter**2
    if p.drag.drag_area == "floes":
        area = area * initial.concentration
    total = np.zeros(initial.size)
    for fluid, coefficient in (
        (model.wind, p.ice.air_density * p.drag.air_drag_coefficient),
        (model.current, p.ice.water_density * p.drag.water_drag_coefficient),
    ):
        u = fluid.sample(*initial.position.T, 0.0)
        total += coefficient * np.hypot(*u.T) * u[:, 0]
    return float((area * total).sum())


def free_drift_speed(model: Model) -> float:
    """Speed along x at which wind and current drag balance (m/s), by bisection."""
    p = model.parameters
    a = p.ice.air_density * p.drag.air_drag_coefficient
    w = p.ice.water_density * p.drag.water_drag_coefficient
    wind = float(model.wind.sample(np.zeros(1), np.zeros(1), 0.0)[0, 0])
    cur = float(model.current.sample(np.zeros(1), np.zeros(1), 0.0)[0, 0])
    lo, hi = min(wind, cur), max(wind, cur)
    for _ in range(200):
        u = 0.5 * (lo + hi)
        f = a * abs(wind - u) * (wind - u) + w * abs(cur - u) * (cur - u)
        lo, hi = (u, hi) if f > 0 else (lo, u)
    return 0.5 * (lo + hi)


def wall_forces(model: Model) -> np.ndarray:
    """Force of the end wall on each particle (N), (n, 2).

    The contact force of a copy of the state with the end wall as its only wall, minus that of
    a copy with no walls at all: both copies start with the same (zero) tangential springs, so
    their pair forces are identical and the difference is the wall's force (to round-off).
    """
    ch = channel_of(model)
    half = 0.5 * ch.width
    end = Walls().add_polyline([(ch.wall_x, half), (ch.wall_x, -half)])
    a = model.state.active
    with_wall = Model(_active_copy(model.state), model.parameters, walls=end).contact_forces()[0]
    without = Model(_active_copy(model.state), model.parameters).contact_forces()[0]
    out = np.zeros((model.state.size, 2))
    out[a] = with_wall - without
    return out


def _active_copy(state: ParticleState) -> ParticleState:
    """A copy of the active particles only (every per-particle array of the state)."""
    a = state.active
    return ParticleState(
        **{f.name: np.array(getattr(state, f.name)[a]) for f in dataclasses.fields(state)}
    )


def volume_jam_thickness(volume_per_width: float, stress: float, h0: float, factor: float):
    """Wall thickness of the continuum jam of volume V per width under drag stress tau (m).

    h(s)^2 = h0^2 + a s with a = tau / (K_p gamma_e); its integral over the jam length is
    (2 / 3a) (h_wall^3 - h0^3) = V, so h_wall = (h0^3 + 1.5 a V)^(1/3).
    """
    a = stress / factor
    return (h0**3 + 1.5 * a * volume_per_width) ** (1.0 / 3.0)


def measure(model: Model, initial: ParticleState) -> dict:
    """Thickness against the continuum references (see the module docstring); SI units."""
    s = model.state
    p = model.parameters
    ch = channel_of(model)
    a = s.active
    factor = strength_factor(p)
    x = s.position[:, 0]
    drag = drag_on_particles(model)[:, 0]
    total_drag = float(drag[a].sum())
    # P_i: drag of the particles whose centres lie upstream of i's downstream edge, over B
    order = np.argsort(x[a])
    xs = x[a][order]
    cumulative = np.concatenate([[0.0], np.cumsum(drag[a][order])])
    edge = x[a] + 0.5 * s.diameter[a]
    pressure = cumulative[np.searchsorted(xs, edge, side="right")] / ch.width
    h_c = np.sqrt(np.maximum(pressure, 0.0) / factor)
    h_ref = np.maximum(initial.thickness[a], h_c)
    ratio = s.thickness[a] / h_ref

    f_wall = wall_forces(model)
    f_end = float(-f_wall[a, 0].sum())
    touching = a & (x + 0.5 * s.diameter > ch.wall_x)
    row_depth = float((ch.wall_x - (x - 0.5 * s.diameter)[touching]).max())
    row_area = float((s.concentration * 0.25 * math.pi * s.diameter**2)[touching].sum())

    volume = float((s.thickness * s.concentration * 0.25 * math.pi * s.diameter**2)[a].sum())
    extent = float(ch.wall_x - (x - 0.5 * s.diameter)[a].min())
    stress = total_drag / (ch.width * extent)
    h0 = float(np.average(initial.thickness * initial.concentration, weights=initial.mass))

    mass0 = float(initial.mass.sum())
    mass_now = ice_mass(model)
    i_max = int(np.argmax(np.where(a, s.thickness, -np.inf)))
    return {
        "particles": int(a.sum()),
        "width": ch.width,
        "wall_row_count": int(touching.sum()),
        "wall_row_h_mean": float(s.thickness[touching].mean()),
        "wall_row_h_max": float(s.thickness[touching].max()),
        "wall_row_area_fraction": row_area / (ch.width * row_depth),
        "wall_row_n_min": float(s.concentration[touching].min()),
        "h_c_wall_drag": math.sqrt(max(total_drag, 0.0) / (ch.width * factor)),
        "h_c_wall_force": math.sqrt(max(f_end, 0.0) / (ch.width * factor)),
        "h_c_wall_initial": math.sqrt(initial_drag(model, initial) / (ch.width * factor)),
        "h_wall_volume": volume_jam_thickness(volume / ch.width, stress, h0, factor),
        "wall_force": f_end,
        "total_drag": total_drag,
        "force_balance": f_end / total_drag if total_drag else math.nan,
        "drag_stress": stress,
        "ice_extent": extent,
        "ratio_max": float(ratio.max()),
        "ratio_max_index": int(np.flatnonzero(a)[np.argmax(ratio)]),
        "d_min": float(s.diameter[a].min()),
        "h_max": float(s.thickness[i_max]),
        "h_max_d": float(s.diameter[i_max]),
        "h_max_h_c": float(h_ref[np.flatnonzero(a) == i_max][0]),
        "mass_drift": abs(mass_now / mass0 - 1.0),
        "mass_total_drift": abs(float(s.mass.sum()) / mass0 - 1.0),
    }


# ---------------------------------------------------------------------------- running --
def wrong_side(model: Model) -> int:
    """Number of active particle centres on or beyond a wall (beyond the end wall, or
    outside the side walls)."""
    s = model.state
    ch = channel_of(model)
    a = s.active
    bad = s.position[:, 0] >= ch.wall_x
    if ch.side_walls:
        bad |= np.abs(s.position[:, 1]) >= 0.5 * ch.width
    return int((bad & a).sum())


def translational_energy(model: Model) -> float:
    """0.5 sum m |V|^2 over the active particles (J)."""
    s = model.state
    a = s.active
    return float(0.5 * (s.mass[a] * (s.velocity[a] ** 2).sum(axis=1)).sum())


@dataclass
class Run:
    """What :func:`run_to_steady` saw."""

    steady: bool = False
    time: float = 0.0
    kinetic_energy: float = math.nan
    """Translational kinetic energy at the end (J)."""
    spin_energy: float = math.nan
    """Rotational kinetic energy at the end (J)."""
    free_drift_energy: float = math.nan
    peak_energy: float = 0.0
    steps: int = 0
    dt_min: float = math.nan
    wall_seconds: float = 0.0
    batches: int = 0
    wrong_side_max: int = 0
    mass_drift_max: float = 0.0
    inactive: int = 0
    history: list = field(default_factory=list)
    """(t (s), translational kinetic energy (J), largest h (m)) at every check."""


def run_to_steady(
    model: Model,
    stop_time: float,
    check_interval: float,
    ramp: float = 0.0,
    ramp_stages: int = RAMP_STAGES,
    energy_fraction: float = 1e-6,
    thickness_change: float = 1e-3,
) -> Run:
    """Run until steady or ``stop_time`` (s), with the automatic dt.

    Steady: at two consecutive checks ``check_interval`` apart (the first after the forcing
    ramp) the translational kinetic energy is below ``energy_fraction`` of the free-drift
    energy (0.5 sum m u^2, u the free-drift speed) and the largest thickness grew by less than
    ``thickness_change`` (relative) since the previous check. The spin is left out: drag
    exerts no torque, and a small particle spinning in a hole keeps its spin for days without
    pushing anything. After every batch of steps the walls (no centre on or beyond one) and the
    mass (recomputed from h, N, D) are checked.
    """
    s = model.state
    mass0 = float(s.mass.sum())
    out = Run(free_drift_energy=0.5 * float(s.mass.sum()) * free_drift_speed(model) ** 2)
    sim = Simulation(model, stop_time=stop_time)
    last = {"h": float(s.thickness.max()), "quiet": 0}
    wind, current = model.wind, model.current

    def stage(sim: Simulation) -> None:
        k = min(round(sim.clock.time / (ramp / ramp_stages)) + 1, ramp_stages)
        scale = math.sqrt(k / ramp_stages)  # the drag on ice at rest grows linearly
        model.wind = UniformField(wind.u * scale, wind.v * scale)
        model.current = UniformField(current.u * scale, current.v * scale)

    def check(sim: Simulation) -> None:
        if sim.clock.iteration == 0 or sim.clock.time < ramp * (1 + 1e-9):
            return
        ke = translational_energy(model)
        h = float(s.thickness[s.active].max())
        out.history.append((sim.clock.time, ke, h))
        quiet = ke < energy_fraction * out.free_drift_energy and h < last["h"] * (
            1 + thickness_change
        )
        last["quiet"] = last["quiet"] + 1 if quiet else 0
        last["h"] = h
        if last["quiet"] >= 2:
            out.steady = True
            sim.stop_time = sim.clock.time

    def batch(sim: Simulation) -> None:
        out.batches += 1
        out.peak_energy = max(out.peak_energy, translational_energy(model))
        out.wrong_side_max = max(out.wrong_side_max, wrong_side(model))
        out.mass_drift_max = max(out.mass_drift_max, abs(ice_mass(model) / mass0 - 1.0))

    sim.add_callback(check, TimeInterval(check_interval))
    if ramp > 0:
        sim.add_callback(stage, TimeInterval(ramp / ramp_stages))
    start = wallclock.perf_counter()
    stats = sim.run(progress=batch)
    out.wall_seconds = wallclock.perf_counter() - start
    out.time = sim.clock.time
    out.kinetic_energy = translational_energy(model)
    out.spin_energy = model.kinetic_energy() - out.kinetic_energy
    out.steps = stats.steps
    out.dt_min = stats.dt_min
    out.inactive = int((~s.active).sum())
    return out


def run_setup(
    name: str,
    parameters: ModelParameters | None = None,
    quick: bool = False,
    ramp: float | None = None,
) -> dict:
    """Build, run to a steady jam and measure one setup; returns the measures and run facts.

    ``ramp``: the forcing ramp (s); None: the setup's.
    """
    setup = SETUPS[name]
    model = setup.build(parameters, quick)
    initial = model.state.copy()
    ramp = setup.ramp if ramp is None else ramp
    run = run_to_steady(
        model, setup.quick_stop_time if quick else setup.stop_time, setup.check_interval, ramp
    )
    result = measure(model, initial)
    result.update(
        setup=name,
        initial_particles=initial.size,
        ramp_hours=ramp / HOUR,
        steady=run.steady,
        simulated_hours=run.time / HOUR,
        energy_ratio=run.kinetic_energy / run.free_drift_energy,
        steps=run.steps,
        dt_min=run.dt_min,
        wall_seconds=run.wall_seconds,
        wrong_side=run.wrong_side_max,
        mass_drift=max(result["mass_drift"], run.mass_drift_max),
        inactive=run.inactive,
    )
    result["model"] = model
    result["initial"] = initial
    result["run"] = run
    return result


# ------------------------------------------------------------------------------ table --
COLUMNS = (
    ("setup", "setup", "{}"),
    ("particles", ("particles", "initial_particles"), "{:d}/{:d}"),
    ("steady", "steady", "{}"),
    ("t (h)", "simulated_hours", "{:.1f}"),
    ("wall row h mean/max (m)", ("wall_row_h_mean", "wall_row_h_max"), "{:.2f}/{:.2f}"),
    ("h_c wall force/drag (m)", ("h_c_wall_force", "h_c_wall_drag"), "{:.2f}/{:.2f}"),
    ("h_c wall, initial drag (m)", "h_c_wall_initial", "{:.2f}"),
    ("F_wall/drag", "force_balance", "{:.4f}"),
    ("h wall same V (m)", "h_wall_volume", "{:.2f}"),
    ("row h / h_c", "row_over_force", "{:.2f}"),
    ("max h_i/h_c(x_i)", "ratio_max", "{:.2f}"),
    ("min D (m)", "d_min", "{:.1f}"),
    ("max h (m)", "h_max", "{:.2f}"),
    ("row area frac.", "wall_row_area_fraction", "{:.2g}"),
    ("mass drift", "mass_drift", "{:.1e}"),
    ("wrong side", "wrong_side", "{:d}"),
    ("steps", "steps", "{:,}"),
    ("min dt (s)", "dt_min", "{:.3g}"),
    ("wall (s)", "wall_seconds", "{:.1f}"),
)


def _cells(result: dict) -> list[str]:
    result = {**result, "row_over_force": result["wall_row_h_mean"] / result["h_c_wall_force"]}
    out = []
    for _, key, fmt in COLUMNS:
        values = [result[k] for k in key] if isinstance(key, tuple) else [result[key]]
        out.append(fmt.format(*values))
    return out


def text_table(results: list[dict]) -> str:
    rows = [[c[0] for c in COLUMNS]] + [_cells(r) for r in results]
    widths = [max(len(r[k]) for r in rows) for k in range(len(COLUMNS))]
    return "\n".join("  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)) for r in rows)


def markdown_section(results: list[dict], parameters: ModelParameters, quick: bool) -> str:
    settings = ", ".join(f"{k} = {v}" for k, v in parameters.plasticity.model_dump().items())
    threads = numba.get_num_threads()
    lines = [
        "### Ridging against a wall: floedem against a Mohr-Coulomb continuum",
        "",
        f"`python validation/ridging.py{' --quick' if quick else ''}` "
        f"({'test' if quick else 'full'} length, {threads} thread{'s' * (threads > 1)}); "
        f"plasticity: {settings}. Frictionless walls; forcing ramped up over "
        f"{_ramps(results)}. h_c = sqrt(P / (K_p gamma_e)) with P the drag on the ice upstream "
        "per channel width: at the wall from the measured end-wall force ('force') and from "
        "the total drag on the final particles ('drag'), and from the drag on the initial, "
        "unridged particles at rest ('initial drag'; ridged particles shrink and catch less "
        "drag). 'same V': wall thickness of the continuum jam with the same ice volume per "
        "width and drag per channel area. 'row h / h_c': the wall row's mean h over h_c from "
        "the force. 'max h_i/h_c(x_i)': the largest ratio of a particle's h to "
        "max(h_i(0), h_c at its downstream edge). 'wrong side': most particle centres on or "
        "beyond a wall after any batch of steps. 'mass drift': largest relative change of the "
        "total mass recomputed from h, N, D.",
        "",
        "| " + " | ".join(c[0] for c in COLUMNS) + " |",
        "|" + "---|" * len(COLUMNS),
    ]
    lines += ["| " + " | ".join(_cells(r)) + " |" for r in results]
    lines += ["", "Setups:", ""]
    lines += [f"- `{s.name}`: {s.description}." for s in SETUPS.values()]
    return "\n".join(lines) + "\n"


def _ramps(results: list[dict]) -> str:
    ramps = sorted({r["ramp_hours"] for r in results})
    return ", ".join(f"{h:g} h" for h in ramps) if any(ramps) else "0 h (sudden)"


def _value(text: str) -> object:
    if text.lower() in ("none", "null"):
        return None
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    try:
        return json.loads(text)
    except json.JSONDecodeError:
        return text


def parse_plasticity(items: list[str]) -> dict:
    """``key=value`` strings into a dict of PlasticityParameters fields."""
    out = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key:
            raise SystemExit(f"--plasticity: expected key=value, got {item!r}")
        out[key.strip()] = _value(value.strip())
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--setup", nargs="+", choices=list(SETUPS), default=list(SETUPS))
    parser.add_argument("--plasticity", nargs="+", default=[], metavar="KEY=VALUE")
    parser.add_argument("--markdown", metavar="FILE", help="write the table as markdown")
    parser.add_argument("--quick", action="store_true", help="test-length runs")
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        help="numba threads (default 1: with 2 to 120 particles a parallel loop costs more "
        "than it saves, and on a busy machine far more)",
    )
    parser.add_argument(
        "--ramp", type=float, metavar="HOURS", help="forcing ramp (h); 0: sudden; default: 3"
    )
    args = parser.parse_args(argv)
    plasticity = parse_plasticity(args.plasticity)
    if args.threads:
        numba.set_num_threads(args.threads)
    try:
        parameters = ridging_parameters(**plasticity)
    except ValidationError as exc:
        print(
            f"--plasticity {' '.join(args.plasticity)}: not accepted by this floedem's "
            f"PlasticityParameters (fields: {', '.join(PlasticityParameters.model_fields)}):\n"
            f"{exc}",
            file=sys.stderr,
        )
        return 2
    print(f"plasticity: {parameters.plasticity.model_dump()}", flush=True)
    results = []
    for name in args.setup:
        ramp = None if args.ramp is None else args.ramp * HOUR
        result = run_setup(name, parameters, quick=args.quick, ramp=ramp)
        results.append(result)
        print(text_table([result]).splitlines()[-1], flush=True)
    print()
    print(text_table(results))
    if args.markdown:
        with open(args.markdown, "w") as fh:
            fh.write(markdown_section(results, parameters, args.quick))
        print(f"wrote {args.markdown}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

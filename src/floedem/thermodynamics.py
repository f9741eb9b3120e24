"""Thermodynamics: ice that grows, melts and forms in open water, on its own interval.

Units: SI (kg, m, s, J, W/m^2, K). The column physics of one particle is in
:mod:`floedem.physics.thermo`; this module steps every particle's column (compiled, one
independent column per particle, so the result does not depend on the thread count) and keeps
the run's mass and heat budgets.

Operator splitting: the dynamics runs to a time t, then :meth:`Thermodynamics.apply` changes
each particle's mass, N, h, snow and surface temperature for the interval since its last call,
with the atmosphere sampled at the interval's middle. Per particle of disk area A = pi D^2/4:

1. the floes (area N A): the surface temperature from the balance, top melt (snow first) from
   the excess above melting, basal growth or melt from conduction minus the ocean's heat;
2. the open part (1 - N) A, where the mixed layer is at its freezing point: heat lost to the air
   freezes new ice, which spreads at the collection thickness h_0 and raises N (Hibler 1979),
   up to N_max, the rest thickening the floes; heat gained melts the floes laterally (N falls,
   h kept). Where the mixed layer is warmer, the open water's heat goes to the ocean;
3. a particle whose ice per disk area N h falls below ``removal_thickness`` is removed, its
   remaining ice booked as removed (melted without heat).

D never changes; m = rho_i h N A holds after every step. The budgets, in kg and J:
``mass(t) + left + melted + removed = mass(0) + grown`` and
``L (grown - melted - snow melted) + heat into the ice - heat passed to the ocean = 0``
(heat passed to the ocean: what was left after a particle's ice had all melted). Both hold to
round-off by construction of each step; :meth:`Thermodynamics.budget` reports them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as dataclass_field
from typing import TYPE_CHECKING, NamedTuple

import numba
import numpy as np
from pydantic import Field, model_validator

from floedem._jit import parallel_kernel
from floedem.errors import InputError
from floedem.forcing.atmosphere import Atmosphere
from floedem.parameters import ThermodynamicsParameters
from floedem.physics.thermo import (
    ZERO_CELSIUS,
    atmosphere_flux,
    freezing_point,
    friction_velocity,
    new_ice_concentration,
    ocean_heat_flux,
    surface_temperature,
)

if TYPE_CHECKING:
    from floedem.model import Model
    from floedem.simulation import Simulation

DEFAULT_INTERVAL = 3600.0
"""Thermodynamic step (s): one hour, as column models forced by hourly reanalyses use."""

FREEZING_TOLERANCE = 0.01
"""A mixed layer within this (K) of its freezing point is at it (files store it in float32)."""

BUDGET_TERMS = ("grown", "melted", "removed", "snow_fallen", "snow_melted", "heat_in",
                "heat_to_ocean")  # fmt: skip
"""Per-particle sums of one step, in the order of the ``budget`` array's columns (kg, J)."""
GROWN, MELTED, REMOVED, SNOW_FALLEN, SNOW_MELTED, HEAT_IN, HEAT_TO_OCEAN = range(7)


class ThermoConstants(NamedTuple):
    """Flat constants of the column step (SI), from :class:`ThermodynamicsParameters`."""

    k_ice: float
    k_snow: float
    latent_fusion: float
    latent_sublimation: float
    latent_vaporisation: float
    snow_density: float
    ice_albedo: float
    snow_albedo: float
    water_albedo: float
    emissivity: float
    sensible: float
    latent: float
    air_heat_capacity: float
    water_heat_capacity: float
    ocean_transfer: float
    min_friction_velocity: float
    collection_thickness: float
    removal_thickness: float
    min_wind: float
    ice_density: float
    water_density: float
    air_density: float
    water_drag: float
    max_concentration: float


def thermodynamics_of(simulation: Simulation) -> Thermodynamics | None:
    """The thermodynamics attached to ``simulation`` (None if there is none)."""
    for operation, _ in getattr(simulation, "operations", ()):
        if isinstance(operation, Thermodynamics):
            return operation
    return None


def thermo_constants(p: ThermodynamicsParameters, model: Model) -> ThermoConstants:
    """The column step's constants from the thermodynamics and the model's parameters."""
    ice = model.parameters.ice
    return ThermoConstants(
        p.ice_conductivity, p.snow_conductivity, p.latent_heat_fusion,
        p.latent_heat_sublimation, p.latent_heat_vaporisation, p.snow_density, p.ice_albedo,
        p.snow_albedo, p.water_albedo, p.emissivity, p.sensible_coefficient,
        p.latent_coefficient, p.air_heat_capacity, p.water_heat_capacity,
        p.ocean_transfer_coefficient, p.minimum_friction_velocity, p.collection_thickness,
        p.removal_thickness, p.minimum_wind_speed, ice.ice_density, ice.water_density,
        ice.air_density, model.parameters.drag.water_drag_coefficient, ice.max_concentration,
    )  # fmt: skip


# ------------------------------------------------------------------------ the column step --
@parallel_kernel
def column_step(
    mass, diameter, concentration, thickness, active, snow, ts_out, air_t, humidity, shortwave,
    longwave, pressure, snowfall, water_t, salinity, wind, du, dv, dt, c, budget, rates,
):  # fmt: skip
    """One thermodynamic step of every active particle's column (see the module's list).

    ``budget`` (n, 7) receives each particle's terms (BUDGET_TERMS); ``rates`` (n, 3) its
    basal growth, top melt (m/s of floe thickness) and open-water growth (kg/s)."""
    for i in numba.prange(len(mass)):
        for k in range(budget.shape[1]):
            budget[i, k] = 0.0
        for k in range(rates.shape[1]):
            rates[i, k] = 0.0
        if active[i]:
            column(i, mass, diameter, concentration, thickness, active, snow, ts_out, air_t,
                   humidity, shortwave, longwave, pressure, snowfall, water_t, salinity, wind,
                   du, dv, dt, c, budget, rates)  # fmt: skip


@numba.njit(cache=True, inline="always")
def column(
    i, mass, diameter, concentration, thickness, active, snow, ts_out, air_t, humidity,
    shortwave, longwave, pressure, snowfall, water_t, salinity, wind, du, dv, dt, c, budget,
    rates,
):  # fmt: skip
    """The column of particle i (called by :func:`column_step`)."""
    area = 0.25 * math.pi * diameter[i] * diameter[i]
    n, h, m = concentration[i], thickness[i], mass[i]
    ice_area = n * area
    t_f = freezing_point(salinity[i])
    u = max(wind[i], c.min_wind)
    snow_mass = c.snow_density * snow[i] * ice_area + snowfall[i] * ice_area * dt
    budget[i, SNOW_FALLEN] = snowfall[i] * ice_area * dt
    hs = snow_mass / (c.snow_density * ice_area)
    albedo = c.snow_albedo if hs > 0.0 else c.ice_albedo
    guess = ts_out[i] if ts_out[i] > 0.0 else min(air_t[i], ZERO_CELSIUS)
    ts, excess = surface_temperature(
        t_f, h, hs, c.k_ice, c.k_snow, albedo, c.emissivity, shortwave[i], longwave[i],
        air_t[i], humidity[i], u, pressure[i], c.air_density, c.sensible, c.latent,
        c.air_heat_capacity, c.latent_sublimation, ZERO_CELSIUS, guess,
    )  # fmt: skip
    f_atm, _ = atmosphere_flux(
        ts, albedo, c.emissivity, shortwave[i], longwave[i], air_t[i], humidity[i], u,
        pressure[i], c.air_density, c.sensible, c.latent, c.air_heat_capacity,
        c.latent_sublimation, True,
    )  # fmt: skip
    f_c = excess - f_atm  # the conduction that balances the surface (exactly, by construction)
    t_w = water_t[i] if water_t[i] == water_t[i] else t_f
    u_star = friction_velocity(c.water_drag, du[i], dv[i], c.min_friction_velocity)
    f_w = ocean_heat_flux(c.water_density, c.water_heat_capacity, c.ocean_transfer, u_star,
                          t_w, t_f)  # fmt: skip
    budget[i, HEAT_IN] = (f_atm + f_w) * ice_area * dt
    lf = c.latent_fusion
    top = excess * ice_area * dt  # J that melt the top: snow first
    snow_melt = min(top / lf, snow_mass)
    snow_mass -= snow_melt
    budget[i, SNOW_MELTED] = snow_melt
    top_melt = (top - snow_melt * lf) / lf
    basal = (f_c - f_w) * ice_area * dt / lf
    rates[i, 0] = basal / (c.ice_density * ice_area * dt)
    rates[i, 1] = top_melt / (c.ice_density * ice_area * dt)
    grown = max(basal, 0.0)
    melted = top_melt + max(-basal, 0.0)
    m1 = m + grown - melted
    if m1 < 0.0:  # all the ice melted: the rest of the heat goes to the ocean
        budget[i, HEAT_TO_OCEAN] += -m1 * lf
        melted += m1
        m1 = 0.0
    h1 = m1 / (c.ice_density * ice_area)
    n2, m2 = n, m1
    if t_w <= t_f + FREEZING_TOLERANCE and n < 1.0:  # open water at freezing: freezes or melts
        q, _ = atmosphere_flux(
            t_f, c.water_albedo, c.emissivity, shortwave[i], longwave[i], air_t[i], humidity[i],
            u, pressure[i], c.air_density, c.sensible, c.latent, c.air_heat_capacity,
            c.latent_vaporisation, False,
        )  # fmt: skip
        open_heat = q * (1.0 - n) * area * dt
        budget[i, HEAT_IN] += open_heat
        change = -open_heat / lf
        rates[i, 2] = change / dt
        if change > 0.0:
            grown += change
            n2 = new_ice_concentration(n, change / c.ice_density, c.collection_thickness, area,
                                       c.max_concentration)  # fmt: skip
            m2 = m1 + change
        elif m1 > 0.0:
            lost = min(-change, m1)
            budget[i, HEAT_TO_OCEAN] += (-change - lost) * lf
            melted += lost
            m2 = m1 - lost
            n2 = n * m2 / m1  # lateral melt: N falls, h kept
    budget[i, GROWN] = grown
    budget[i, MELTED] = melted
    finish(i, m2, n2, h1, snow_mass, ts, area, mass, concentration, thickness, active, snow,
           ts_out, c, budget)  # fmt: skip


@numba.njit(cache=True, inline="always")
def finish(i, m2, n2, h1, snow_mass, ts, area, mass, concentration, thickness, active, snow,
           ts_out, c, budget):  # fmt: skip
    """Store particle i's new ice (m = rho_i h N A), or remove it if too little is left."""
    if m2 <= 0.0 or n2 <= 0.0 or m2 / (c.ice_density * area) < c.removal_thickness:
        budget[i, REMOVED] = m2
        mass[i] = 0.0
        active[i] = False
        snow[i] = 0.0
        ts_out[i] = ts
        return
    mass[i] = m2
    concentration[i] = n2
    thickness[i] = m2 / (c.ice_density * n2 * area)
    snow[i] = snow_mass / (c.snow_density * n2 * area)
    ts_out[i] = ts


@parallel_kernel
def open_water_heat(air_t, humidity, shortwave, longwave, pressure, wind, salinity, c, out):
    """Heat into open water at its freezing point from the air (W/m^2) at each point."""
    for i in numba.prange(len(out)):
        q, _ = atmosphere_flux(
            freezing_point(salinity[i]), c.water_albedo, c.emissivity, shortwave[i],
            longwave[i], air_t[i], humidity[i], max(wind[i], c.min_wind), pressure[i],
            c.air_density, c.sensible, c.latent, c.air_heat_capacity, c.latent_vaporisation,
            False,
        )  # fmt: skip
        out[i] = q


SWEEP_REACH = 2.0
"""Ice pending in a cell without a free slot joins the nearest particle within this many cell
spacings of its edge."""


SWEEP_CANDIDATES = 8
"""Particles nearest a cell's centre among which the one with the nearest edge is chosen."""


class FreezeUp:
    """Ice forming in open water outside every particle, on a grid of ``spacing`` (m).

    The cells are those of a square grid whose centres lie in ``sea`` (a shapely polygon, m)
    at least spacing/2 inside its edge. A cell is open where a particle of diameter ``spacing``
    at its centre would touch no particle. The heat an open cell of mixed layer at freezing
    loses to the air freezes ice that the cell holds (``pending``) until there is enough for
    a particle of diameter ``spacing``, concentration ``concentration`` and the collection
    thickness h_0; the particle then forms there, in one of the slots the model reserved
    (:meth:`floedem.model.Model.reserve`). Heat gained melts the cell's pending ice first.
    Ice pending in a cell that a particle has drifted over, or for which no slot is left,
    joins the nearest particle (:meth:`_sweep`), so that no ice is stranded.
    """

    def __init__(
        self, sea, spacing: float, concentration: float = 0.5, capacity: int | None = None
    ) -> None:
        import shapely

        if not (math.isfinite(spacing) and spacing > 0):
            raise InputError(f"freeze-up spacing: {spacing!r}; must be > 0 m")
        if not (0 < concentration <= 1):
            raise InputError(f"freeze-up concentration: {concentration!r}; allowed (0, 1]")
        inner = sea.buffer(-0.5 * spacing)
        x0, y0, x1, y1 = sea.bounds
        xs = np.arange(x0 + 0.5 * spacing, x1, spacing)
        ys = np.arange(y0 + 0.5 * spacing, y1, spacing)
        gx, gy = (a.ravel() for a in np.meshgrid(xs, ys))
        keep = shapely.intersects_xy(inner, gx, gy)  # on the inner edge: just touching
        self.centres = np.column_stack([gx[keep], gy[keep]])
        if not len(self.centres):
            raise InputError(
                f"freeze-up: no cell of {spacing:g} m fits in the sea given; choose a finer spacing"
            )
        self.spacing = float(spacing)
        self.concentration = float(concentration)
        self.capacity = len(self.centres) if capacity is None else int(capacity)
        self.pending = np.zeros(len(self.centres))  # ice held by each cell (kg)
        self.slots = np.zeros(0, dtype=np.int64)  # reserved slots, in the order they fill
        self.used = 0
        self.refused = 0  # particles that could not form for want of a slot
        self.swept = 0.0  # pending ice given to particles (kg)

    def open_cells(self, state) -> np.ndarray:
        """Cells where a particle of diameter ``spacing`` would touch no active particle."""
        from scipy.spatial import cKDTree

        a = state.active
        if not a.any():
            return np.ones(len(self.centres), dtype=bool)
        reach = 0.5 * (state.diameter[a].max() + self.spacing)
        tree = cKDTree(state.position[a])
        near = tree.query_ball_point(self.centres, reach)
        pos, radius = state.position[a], 0.5 * state.diameter[a]
        out = np.ones(len(self.centres), dtype=bool)
        for k, partners in enumerate(near):
            if partners:
                d = np.hypot(*(pos[partners] - self.centres[k]).T)
                out[k] = bool((d >= radius[partners] + 0.5 * self.spacing).all())
        return out

    def step(self, model: Model, air, wind, c: ThermoConstants, dt: float) -> np.ndarray:
        """Freeze the open cells for ``dt`` and form particles; returns the budget terms
        (BUDGET_TERMS) of the cells, summed."""
        terms = np.zeros(len(BUDGET_TERMS))
        open_now = self.open_cells(model.state)
        self._sweep(model, np.flatnonzero(~open_now & (self.pending > 0.0)), c, math.inf)
        cells = np.flatnonzero(open_now & freezing(air))
        if not len(cells):
            return terms
        q = np.empty(len(cells))
        open_water_heat(
            *(np.ascontiguousarray(getattr(air, k)[cells]) for k in (
                "air_temperature", "humidity", "shortwave", "longwave", "pressure")),
            np.ascontiguousarray(wind[cells]), np.ascontiguousarray(air.salinity[cells]), c, q,
        )  # fmt: skip
        lf, area = c.latent_fusion, self.spacing**2
        change = -q * area * dt / lf  # kg frozen (> 0) or melted (< 0)
        melt = np.minimum(-np.minimum(change, 0.0), self.pending[cells])
        growth = np.maximum(change, 0.0)
        terms[GROWN] = growth.sum()
        terms[MELTED] = melt.sum()
        terms[HEAT_IN] = (-(growth - melt) * lf).sum()
        self.pending[cells] += growth - melt
        self._form(model, cells, c)
        return terms

    def _form(self, model: Model, cells: np.ndarray, c: ThermoConstants) -> None:
        s = model.state
        d = self.spacing
        mass = c.ice_density * c.collection_thickness * self.concentration * math.pi / 4 * d * d
        ready = cells[self.pending[cells] >= mass]
        formed = False
        for k in ready:
            if self.used >= len(self.slots):
                self.refused += 1
                continue
            i = int(self.slots[self.used])
            self.used += 1
            self.pending[k] -= mass
            s.position[i] = self.centres[k]
            s.velocity[i] = 0.0
            s.angular_velocity[i] = 0.0
            s.mass[i] = mass
            s.diameter[i] = s.width[i] = d
            s.concentration[i] = self.concentration
            s.thickness[i] = c.collection_thickness
            s.snow_depth[i] = 0.0
            s.surface_temperature[i] = np.nan
            s.active[i] = True
            formed = True
        if formed:
            model.rebuild()
        unplaced = ready[self.pending[ready] >= mass]  # no slot was left for them
        self._sweep(model, unplaced, c, SWEEP_REACH * d)

    def _sweep(self, model: Model, cells: np.ndarray, c: ThermoConstants, reach: float) -> None:
        """Give the ice pending in ``cells`` to the nearest particle (within ``reach`` of its
        edge, m): ice covered by a particle that drifted over it, or for which no slot was
        left. It joins the particle as new ice at the collection thickness (N up to N_max,
        the rest thickening the floes), mass kept."""
        s = model.state
        a = np.flatnonzero(s.active)
        if not len(cells) or not len(a):
            return
        from scipy.spatial import cKDTree

        count = min(SWEEP_CANDIDATES, len(a))
        distance, nearest = cKDTree(s.position[a]).query(self.centres[cells], k=count)
        distance, nearest = distance.reshape(len(cells), count), nearest.reshape(len(cells), count)
        edge = distance - 0.5 * s.diameter[a][nearest]  # the nearest edge, not centre
        best = np.argmin(edge, axis=1)
        rows = np.arange(len(cells))
        for k, gap, j in zip(cells, edge[rows, best], a[nearest[rows, best]], strict=True):
            if gap > reach:
                continue
            added, self.pending[k] = self.pending[k], 0.0
            area = 0.25 * math.pi * s.diameter[j] ** 2
            n = s.concentration[j]
            s.concentration[j] = new_ice_concentration(
                n, added / c.ice_density, c.collection_thickness, area, c.max_concentration
            )
            s.mass[j] += added
            s.thickness[j] = s.mass[j] / (c.ice_density * s.concentration[j] * area)
            s.snow_depth[j] *= n / s.concentration[j]  # the snow spreads over the new ice
            self.swept += added

    def pending_mass(self) -> float:
        """Ice frozen in open cells, not yet in a particle (kg)."""
        return float(self.pending.sum())


def freezing(air) -> np.ndarray:
    """Where the mixed layer is at its freezing point (no temperature given there, or one at
    or below freezing)."""
    water = air.water_temperature
    limit = np.array([freezing_point(s) for s in air.salinity])
    return np.isnan(water) | (water <= limit + FREEZING_TOLERANCE)


# ----------------------------------------------------------------------- the operation --
@dataclass
class Budget:
    """Totals since the run began (kg, J) and the mass at its start (kg)."""

    initial_mass: float = 0.0
    totals: np.ndarray = dataclass_field(default_factory=lambda: np.zeros(len(BUDGET_TERMS)))

    def as_dict(self) -> dict[str, float]:
        return {name: float(v) for name, v in zip(BUDGET_TERMS, self.totals, strict=True)}


class Thermodynamics:
    """Column thermodynamics of every particle, attached to a Simulation as an operation:
    ``simulation.add_operation(Thermodynamics(atmosphere), TimeInterval(3600.0))``.

    Args:
        atmosphere: the air and mixed-layer values (:class:`floedem.forcing.atmosphere.Atmosphere`).
        parameters: the column's parameters; default :class:`ThermodynamicsParameters`.
        freeze_up: ice forming in open water between the particles (:class:`FreezeUp`);
            default none.
    """

    name = "thermodynamics"

    def __init__(
        self,
        atmosphere: Atmosphere,
        parameters: ThermodynamicsParameters | None = None,
        freeze_up: FreezeUp | None = None,
    ) -> None:
        if not isinstance(atmosphere, Atmosphere):
            raise InputError(
                f"thermodynamics: atmosphere must be a floedem Atmosphere, not "
                f"{type(atmosphere).__name__}"
            )
        self.atmosphere = atmosphere
        self.parameters = parameters or ThermodynamicsParameters()
        self.last_time: float | None = None
        self.budget = Budget()
        self.freeze_up = freeze_up
        self.rates: np.ndarray | None = None
        """Per particle, the last step's basal growth and top melt (m/s of floe thickness) and
        open-water growth (kg/s)."""

    def start(self, simulation: Simulation) -> None:
        """Called when the run starts: the clock and the mass the budget starts from (a resumed
        run keeps the checkpoint's)."""
        self.reserve(simulation.model)
        if self.last_time is None:
            self.start_budget(simulation.model, simulation.clock.time)
        self.compile_kernels(simulation.model)

    def reserve(self, model: Model) -> None:
        """Give the model the empty slots the freeze-up fills (once; before a resumed run
        restores its checkpoint, whose state has them)."""
        if self.freeze_up is not None and not len(self.freeze_up.slots):
            self.freeze_up.slots = model.reserve(self.freeze_up.capacity)

    def compile_kernels(self, model: Model) -> None:
        """Compile (or load from the cache) the column step, changing nothing: a call on no
        particles, so that a run times its steps without the compilation."""
        s = model.state
        empty = np.zeros(0)
        column_step(
            s.mass[:0], s.diameter[:0], s.concentration[:0], s.thickness[:0], s.active[:0],
            s.snow_depth[:0], s.surface_temperature[:0], *([empty] * 11), 1.0,
            thermo_constants(self.parameters, model), np.zeros((0, len(BUDGET_TERMS))),
            np.zeros((0, 3)),
        )  # fmt: skip

    def start_budget(self, model: Model, time: float = 0.0) -> None:
        """Start the budget from ``model``'s mass now, and the clock at ``time`` (s)."""
        self.last_time = float(time)
        self.budget = Budget(initial_mass=model.total_mass() + model.mass_left())
        self.rates = np.zeros((model.state.size, 3))

    def apply(self, simulation: Simulation) -> None:
        """Step every column over the interval since the last call (operator split)."""
        if self.last_time is None:
            self.start(simulation)
        t = simulation.clock.time
        dt = t - self.last_time
        if dt <= 0.0:
            return
        self.step(simulation.model, self.last_time, dt)
        self.last_time = t

    def step(self, model: Model, t0: float, dt: float) -> np.ndarray:
        """One column step of ``model``'s particles over [t0, t0 + dt]; returns the per-particle
        budget terms (n, 7)."""
        s = model.state
        mid = t0 + 0.5 * dt
        x, y = s.position[:, 0], s.position[:, 1]
        air = self.atmosphere.sample(x, y, mid)
        wind = np.hypot(*model.forcing.velocity("wind", s.position, mid).T)
        current = model.forcing.velocity("current", s.position, mid)
        relative = s.velocity - current
        budget = np.zeros((s.size, len(BUDGET_TERMS)))
        if self.rates is None or len(self.rates) != s.size:
            self.rates = np.zeros((s.size, 3))
        constants = thermo_constants(self.parameters, model)
        column_step(
            s.mass, s.diameter, s.concentration, s.thickness, s.active, s.snow_depth,
            s.surface_temperature, air.air_temperature, air.humidity, air.shortwave,
            air.longwave, air.pressure, air.snowfall, air.water_temperature, air.salinity,
            wind, np.ascontiguousarray(relative[:, 0]), np.ascontiguousarray(relative[:, 1]),
            float(dt), constants, budget, self.rates,
        )  # fmt: skip
        self.budget.totals += budget.sum(axis=0)
        if self.freeze_up is not None:
            cells = self.freeze_up.centres
            air_cells = self.atmosphere.sample(cells[:, 0], cells[:, 1], mid)
            wind_cells = np.hypot(*model.forcing.velocity("wind", cells, mid).T)
            self.budget.totals += self.freeze_up.step(model, air_cells, wind_cells, constants, dt)
        return budget

    # ------------------------------------------------------------------- budgets --
    def mass_error(self, model: Model) -> float:
        """mass(t) + left + pending (frozen in open cells) + melted + removed - mass(0) - grown
        (kg)."""
        b = self.budget.as_dict()
        pending = self.freeze_up.pending_mass() if self.freeze_up is not None else 0.0
        return (
            model.total_mass() + model.mass_left() + pending + b["melted"] + b["removed"]
            - self.budget.initial_mass - b["grown"]
        )  # fmt: skip

    def heat_error(self) -> float:
        """L (grown - melted - snow melted) + heat in - heat to the ocean (J)."""
        b = self.budget.as_dict()
        lf = self.parameters.latent_heat_fusion
        return (
            lf * (b["grown"] - b["melted"] - b["snow_melted"]) + b["heat_in"] - b["heat_to_ocean"]
        )

    def output_fields(self, model: Model) -> dict[str, np.ndarray]:
        """The per-particle fields the particle file gets (schema THERMO_PARTICLE_VARIABLES),
        NaN for particles no longer in the model."""
        s = model.state
        rates = self.rates if self.rates is not None else np.zeros((s.size, 3))
        fields = {
            "snow_depth": s.snow_depth,
            "surface_temperature": s.surface_temperature,
            "basal_growth_rate": rates[:, 0],
            "top_melt_rate": rates[:, 1],
        }
        return {k: np.where(s.active, v, np.nan) for k, v in fields.items()}

    def output_series(self, model: Model) -> dict[str, float]:
        """The budget now (schema THERMO_RUN_VARIABLES)."""
        b = self.budget.as_dict()
        return {
            "ice_grown": b["grown"],
            "ice_melted": b["melted"],
            "ice_removed": b["removed"],
            "ice_pending": self.freeze_up.pending_mass() if self.freeze_up is not None else 0.0,
            "snow_fallen": b["snow_fallen"],
            "snow_melted": b["snow_melted"],
            "heat_into_ice": b["heat_in"],
            "heat_to_ocean": b["heat_to_ocean"],
            "mass_budget_error": self.mass_error(model),
            "heat_budget_error": self.heat_error(),
        }

    # ---------------------------------------------------------------- checkpoints --
    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        """What a checkpoint keeps of this operation (the clock and the budget)."""
        kept = {
            "last_time": np.array(np.nan if self.last_time is None else self.last_time),
            "initial_mass": np.array(self.budget.initial_mass),
            "totals": self.budget.totals.copy(),
        }
        if self.freeze_up is not None:
            f = self.freeze_up
            kept |= {"pending": f.pending.copy(), "slots": f.slots.copy(),
                     "used": np.array([f.used, f.refused]), "swept": np.array(f.swept)}  # fmt: skip
        return kept

    def restore_arrays(self, data: dict[str, np.ndarray]) -> None:
        """Put back what :meth:`checkpoint_arrays` kept."""
        last = float(data["last_time"])
        self.last_time = None if math.isnan(last) else last
        self.budget.initial_mass = float(data["initial_mass"])
        self.budget.totals = np.array(data["totals"], dtype=np.float64)
        if self.freeze_up is not None:
            f = self.freeze_up
            if "pending" not in data or len(data["pending"]) != len(f.pending):
                raise InputError(
                    "checkpoint: its freeze-up cells differ from the configuration's (another "
                    "spacing or sea); resume with the settings it was written with"
                )
            f.pending = np.array(data["pending"], dtype=np.float64)
            f.slots = np.array(data["slots"], dtype=np.int64)
            f.used, f.refused = (int(v) for v in data["used"])
            f.swept = float(data["swept"])

    def describe(self) -> dict:
        """JSON-serialisable description, for output metadata."""
        return {
            "thermodynamics": self.parameters.model_dump(),
            "atmosphere": self.atmosphere.describe(),
        }


# ------------------------------------------------------------------- the configuration --
class ThermodynamicsSettings(ThermodynamicsParameters):
    """Thermodynamics: off by default, as the paper's cases are dynamics only.

    The column's parameters, its interval, and a uniform, steady atmosphere (SI: K, W/m^2, Pa,
    kg m^-2 s^-1 of snowfall as water equivalent, g/kg). The wind is the run's own."""

    enabled: bool = Field(False, description="Run the thermodynamics (off: dynamics only).")
    interval_hours: float = Field(
        DEFAULT_INTERVAL / 3600.0, gt=0, description="Hours between thermodynamic steps."
    )
    air_temperature: float = Field(258.15, description="2 m air temperature (K).")
    dew_point: float | None = Field(
        None, description="2 m dew point (K); or give specific_humidity (one of the two)."
    )
    specific_humidity: float | None = Field(
        None, description="2 m specific humidity (kg/kg), instead of dew_point."
    )
    shortwave: float = Field(0.0, ge=0, description="Downward shortwave radiation (W/m^2).")
    longwave: float = Field(250.0, ge=0, description="Downward longwave radiation (W/m^2).")
    pressure: float = Field(101325.0, gt=0, description="Sea-level pressure (Pa).")
    snowfall: float = Field(
        0.0, ge=0, description="Snowfall (kg m^-2 s^-1, water equivalent; 1e-4 is 8.6 mm/day)."
    )
    water_temperature: float | None = Field(
        None, description="Mixed-layer temperature (K); unset: at its freezing point."
    )
    salinity: float = Field(32.0, ge=0, description="Mixed-layer salinity (g/kg).")
    atmosphere_files: str | list[str] | None = Field(
        None,
        description="Reanalysis files (ERA5 single levels: t2m, d2m, msl, ssrd, strd, sf, ...; a "
        "glob or a list) whose quantities replace the numbers above; unset: the numbers.",
    )
    ocean_files: str | list[str] | None = Field(
        None,
        description="Ocean files (CMEMS thetao, so) for the mixed layer; unset: the numbers.",
    )
    atmosphere_names: dict[str, str] | None = Field(
        None,
        description="Variable of each quantity where the usual names are not found, e.g. "
        "{air_temperature = 'T2'}.",
    )
    accumulation_hours: float | None = Field(
        None,
        gt=0,
        description="Accumulation period of accumulated fields (J m-2, m of water equivalent); "
        "unset: the records' spacing (ERA5 hourly: 1 h).",
    )
    freeze_up_spacing: float | None = Field(
        None,
        gt=0,
        description="Grid spacing (m) on which open water between the particles freezes into "
        "new particles of this diameter; unset: no ice forms there.",
    )
    freeze_up_concentration: float = Field(
        0.5, gt=0, le=1, description="Concentration N of a particle formed in open water."
    )
    freeze_up_capacity: int | None = Field(
        None, ge=1, description="Most particles that may form; unset: one per freeze-up cell."
    )

    @model_validator(mode="after")
    def _atmosphere_is_whole(self) -> ThermodynamicsSettings:
        if self.enabled and self.atmosphere_files is None and self.ocean_files is None:
            try:
                self.atmosphere()
            except InputError as exc:
                raise ValueError(str(exc).replace("atmosphere.", "")) from None
        return self

    def column_parameters(self) -> ThermodynamicsParameters:
        """The column's parameters alone."""
        names = ThermodynamicsParameters.model_fields
        return ThermodynamicsParameters(**{k: getattr(self, k) for k in names})

    def atmosphere(self, projection=None, origin=None) -> Atmosphere:
        """The atmosphere of this section: its files' quantities where it names files (they
        need the model's ``projection`` and the date of model time 0, ``origin``), else its
        numbers."""
        if self.atmosphere_files is not None or self.ocean_files is not None:
            from floedem.forcing.atmosphere import atmosphere_from_files

            return atmosphere_from_files(
                self.atmosphere_files, self.ocean_files, projection=projection, origin=origin,
                defaults=self._numbers(), names=self.atmosphere_names,
                accumulation_hours=self.accumulation_hours,
            )  # fmt: skip
        return Atmosphere(**self._numbers())

    def _numbers(self) -> dict:
        """The section's numbers as Atmosphere arguments (one humidity)."""
        humidity = (
            {"specific_humidity": self.specific_humidity}
            if self.specific_humidity is not None
            else {"dew_point": self.dew_point}
        )
        return dict(
            air_temperature=self.air_temperature, shortwave=self.shortwave,
            longwave=self.longwave, pressure=self.pressure, snowfall=self.snowfall,
            water_temperature=self.water_temperature, salinity=self.salinity, **humidity,
        )  # fmt: skip

    def build(self, model: Model | None = None, sea=None, origin=None) -> Thermodynamics | None:
        """The operation this section describes (None when it is off); freeze-up needs the
        ``sea`` (a polygon, m), or walls that enclose the ``model``'s ice; files need the
        date of model time 0, ``origin`` (default their first record)."""
        if not self.enabled:
            return None
        freeze_up = None
        if self.freeze_up_spacing is not None:
            if sea is None:
                sea = enclosed_sea(model)
            freeze_up = FreezeUp(
                sea, self.freeze_up_spacing, self.freeze_up_concentration,
                self.freeze_up_capacity,
            )  # fmt: skip
        projection = getattr(model, "projection", None)
        atmosphere = self.atmosphere(projection, origin)
        return Thermodynamics(atmosphere, self.column_parameters(), freeze_up)

    @property
    def interval(self) -> float:
        """Seconds between thermodynamic steps."""
        return self.interval_hours * 3600.0


def enclosed_sea(model: Model | None):
    """The region the model's walls close around most of its ice, less any land they carry."""
    if model is None:
        raise InputError("thermodynamics.freeze_up_spacing: needs the model's sea")
    s = model.state
    faces, regions = model.walls.regions_of(s.position[s.active])
    best = int(np.argmax(regions.sum(axis=1))) if faces else len(faces)
    if best == len(faces):
        raise InputError(
            "thermodynamics.freeze_up_spacing: the walls do not close a sea around the ice, so "
            "where open water may freeze is not known; this scenario cannot form new ice"
        )
    sea = faces[best]
    land = getattr(model.walls, "land", None)
    return sea.difference(land) if land is not None else sea

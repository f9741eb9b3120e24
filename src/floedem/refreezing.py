"""Refreezing: bonds of new ice form between particles (and to coasts) where the water between
them freezes, and thicken while it stays cold. Units: SI (m, s, K).

An operation (:meth:`floedem.simulation.Simulation.add_operation`) on its own interval, like
the thermodynamics. At each call, over the interval dt since the last:

1. broken bonds are dropped from the table (counted by cause, and per particle for the damage
   field);
2. every intact bond thickens by Stefan's law with its surface at the air temperature T_a of
   its midpoint, t_b^2 += 2 k_i (T_f - T_a) dt / (rho_i L_f), up to the thinner particle's h
   (a bond is no thicker than the ice it joins);
3. where T_a < T_f (the sea water's freezing point), every pair of the neighbour rows whose gap
   is at most ``formation_gap`` of its mean diameter, and every particle that close to a coast
   segment, gets a new bond of thickness ``new_thickness``, unless it already has one.

T_a is the thermodynamics' atmosphere where the run has one (ERA5 files or numbers), else the
``air_temperature`` of the ``[refreezing]`` section. The bond law (forces, strength, breaking) is in
:mod:`floedem.physics.bonds` and :mod:`floedem.bonds`; docs/model.md, Sec. 13.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from pydantic import Field

from floedem.bonds import (
    B_LENGTH,
    B_THICK,
    B_WIDTH,
    BOND_VALUE_NAMES,
    INTACT,
    other_ends,
    pair_key,
)
from floedem.errors import InputError
from floedem.neighbours import point_segment_distance
from floedem.parameters import MAX_SALINITY, Settings
from floedem.physics.bonds import stefan_thickness
from floedem.physics.thermo import freezing_point

if TYPE_CHECKING:
    from floedem.model import Model
    from floedem.simulation import Simulation

DEFAULT_INTERVAL_HOURS = 1.0
MAX_NEW_BOND_THICKNESS = 1.0
"""Thickest new bond accepted (m): more than a winter's growth in one formation step is not new
ice (a bond is also never thicker than its ends, ``end_caps``)."""
ICE_CONDUCTIVITY = 2.03
"""k_i (W m^-1 K^-1), as the thermodynamics' default (Untersteiner)."""
LATENT_HEAT = 3.34e5
"""L_f (J/kg)."""


class RefreezingSettings(Settings):
    """Where and when bonds of refrozen ice form (the ``[refreezing]`` section); the bond law
    (stiffness, strength) is the ``[bonds]`` section's."""

    enabled: bool = Field(False, description="Form bonds where the water between ice freezes.")
    interval_hours: float = Field(
        DEFAULT_INTERVAL_HOURS, gt=0, description="Hours between formation and growth steps."
    )
    formation_gap: float = Field(
        0.02,
        ge=0,
        le=0.5,
        description="Largest gap between two particles (or a particle and a coast) that "
        "freezes over, as a fraction of their mean diameter (-).",
    )
    new_thickness: float = Field(
        0.02,
        gt=0,
        le=MAX_NEW_BOND_THICKNESS,
        description="Thickness t_b of a newly formed bond (m), thin new ice.",
    )
    air_temperature: float = Field(
        258.15,
        gt=150,
        lt=330,
        description="Air temperature T_a (K) over the bonds where the run has no "
        "thermodynamics; with it, its atmosphere's.",
    )
    water_salinity: float = Field(
        32.0,
        ge=0,
        le=MAX_SALINITY,
        description="Sea-water salinity (g/kg) for its freezing point T_f.",
    )
    grow: bool = Field(True, description="Thicken bonds by Stefan's law while T_a < T_f.")
    form: bool = Field(
        True, description="Form new bonds while T_a < T_f (false: only the initial ones)."
    )
    coasts: bool = Field(True, description="Bond particles to coast segments (landfast ice).")
    initial: bool = Field(
        False,
        description="Bond the starting cover at the start: every pair and coast within the gap, "
        "at initial_thickness, whatever the air temperature.",
    )
    initial_thickness: float | None = Field(
        None, gt=0, description="t_b of the initial bonds (m); unset: the thinner particle's h."
    )
    floe_ids: bool = Field(False, description="Write each particle's floe number to the output.")

    @property
    def interval(self) -> float:
        return 3600.0 * self.interval_hours

    def build(self, atmosphere=None) -> Refreezing | None:
        """The operation, or None when bonds are off."""
        if not self.enabled:
            return None
        return Refreezing(self, atmosphere)


class Refreezing:
    """Forms and thickens bonds on its schedule (see the module's docstring)."""

    name = "refreezing"

    def __init__(self, settings: RefreezingSettings | None = None, atmosphere=None) -> None:
        self.settings = settings or RefreezingSettings(enabled=True)
        self.atmosphere = atmosphere
        self.last_time: float | None = None

    # ------------------------------------------------------------------------- schedule --
    def start(self, simulation: Simulation) -> None:
        """At the start of a run (not a resumed one, whose checkpoint has the bonds)."""
        if self.last_time is not None:
            return
        self.last_time = float(simulation.clock.time)
        if self.settings.initial:
            self.bond_cover(simulation.model, self.settings.initial_thickness)

    def apply(self, simulation: Simulation) -> None:
        """Drop broken bonds, thicken the intact ones, form new ones (module docstring)."""
        if self.last_time is None:
            self.start(simulation)
        t = simulation.clock.time
        dt = t - self.last_time
        if dt <= 0.0:
            return
        self.step(simulation.model, self.last_time, dt)
        self.last_time = t

    def air_temperature(self, x: np.ndarray, y: np.ndarray, t: float) -> np.ndarray:
        """T_a (K) at the points at time t: the atmosphere's, or the settings' number."""
        if self.atmosphere is None or len(x) == 0:
            return np.full(len(x), self.settings.air_temperature)
        return self.atmosphere.sample(x, y, t).air_temperature

    def step(self, model: Model, t0: float, dt: float) -> None:
        """One formation and growth step over [t0, t0 + dt]."""
        table = model.bonds
        table.compact()
        mid = t0 + 0.5 * dt
        t_f = freezing_point(self.settings.water_salinity)
        density = model.parameters.ice.ice_density
        if self.settings.grow and len(table):
            x, y = bond_midpoints(model)
            below = t_f - self.air_temperature(x, y, mid)
            cap = bond_caps(model)
            v = table.values
            for b in range(len(table)):
                v[b, B_THICK] = min(
                    cap[b],
                    stefan_thickness(v[b, B_THICK], below[b], ICE_CONDUCTIVITY, density,
                                     LATENT_HEAT, dt),
                )  # fmt: skip
        if self.settings.form:
            ends = candidates(model, self.settings.formation_gap, self.settings.coasts)
            if len(ends):
                x, y = midpoints(model, ends)
                cold = self.air_temperature(x, y, mid) < t_f
                ends = ends[cold]
                thickness = np.minimum(self.settings.new_thickness, end_caps(model, ends))
                table.add(ends, new_values(model, ends, thickness))

    def bond_cover(self, model: Model, thickness: float | None = None) -> int:
        """Bond every pair (and coast) within the formation gap now; returns how many formed."""
        model.rebuild()
        ends = candidates(model, self.settings.formation_gap, self.settings.coasts)
        caps = end_caps(model, ends)
        t_b = caps if thickness is None else np.minimum(thickness, caps)
        model.bonds.add(ends, new_values(model, ends, t_b))
        return len(ends)

    # ----------------------------------------------------------------------- checkpoints --
    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        """The clock of this operation; the table itself is the model's (checkpoint.py)."""
        return {"last_time": np.array(np.nan if self.last_time is None else self.last_time)}

    def restore_arrays(self, data: dict[str, np.ndarray]) -> None:
        last = float(data["last_time"])
        self.last_time = None if math.isnan(last) else last

    def describe(self) -> dict:
        return {"bonds": self.settings.model_dump()}


def refreezing_of(simulation: Simulation) -> Refreezing | None:
    """The simulation's refreezing operation, if it has one."""
    for operation, _ in simulation.operations:
        if isinstance(operation, Refreezing):
            return operation
    return None


# --------------------------------------------------------------------- geometry, numpy --
def candidates(model: Model, gap_fraction: float, coasts: bool) -> np.ndarray:
    """(k, 2) ends of unbonded pairs of the rows (i < j) and particle-coast pairs within the
    gap; pairs that already have an intact bond are left out."""
    s = model.state
    reach = model.contacts.skin
    if gap_fraction * float(s.diameter.max()) > reach:
        raise InputError(
            f"refreezing.formation_gap = {gap_fraction}: a gap of {gap_fraction} of the largest "
            f"diameter ({gap_fraction * float(s.diameter.max()):.4g} m) is beyond the neighbour "
            f"rows' skin ({reach:.4g} m), where pairs are not searched; lower it or raise "
            "run.skin"
        )
    partners, counts = model.contacts.partners, model.contacts.counts
    n = s.size
    rows = np.repeat(np.arange(n), counts)
    cols = partners[np.arange(partners.shape[1])[None, :] < counts[:, None]].astype(np.int64)
    keep = (rows < cols) & s.active[rows] & s.active[cols]
    i, j = rows[keep], cols[keep]
    mean_d = 0.5 * (s.diameter[i] + s.diameter[j])
    dist = np.hypot(*(s.position[j] - s.position[i]).T)
    close = dist - mean_d <= gap_fraction * mean_d
    ends = [np.column_stack([i[close], j[close]])]
    if coasts and len(model.segments):
        allowed = model.bondable_walls
        idx = np.nonzero(s.active)[0]
        for k, (x0, y0, x1, y1) in enumerate(model.segments):
            if allowed is not None and k not in allowed:
                continue
            d = np.array([point_segment_distance(*s.position[p], x0, y0, x1, y1)[0] for p in idx])
            r = 0.5 * s.diameter[idx]
            near = idx[d - r <= gap_fraction * s.diameter[idx]] if len(idx) else idx
            ends.append(np.column_stack([near, np.full(len(near), -(k + 1))]))
    ends = np.concatenate(ends).astype(np.int64) if ends else np.zeros((0, 2), np.int64)
    table = model.bonds
    if len(table) and len(ends):
        existing = table.pair_keys()[table.status == INTACT]
        ends = ends[~np.isin(pair_key(ends[:, 0], ends[:, 1], n), existing)]
    return ends


def _other_point(model: Model, ends: np.ndarray) -> np.ndarray:
    """The partner's centre, or the coast's nearest point, of each pair of ends."""
    s = model.state
    return other_ends(np.asarray(ends, dtype=np.int64), s.position, s.diameter, model.segments)


def midpoints(model: Model, ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """x, y of the middle of each pair of ends (m)."""
    mid = 0.5 * (model.state.position[ends[:, 0]] + _other_point(model, ends))
    return mid[:, 0], mid[:, 1]


def bond_midpoints(model: Model) -> tuple[np.ndarray, np.ndarray]:
    """x, y of each bond's middle (m)."""
    return midpoints(model, model.bonds.ends)


def end_caps(model: Model, ends: np.ndarray) -> np.ndarray:
    """The thinner particle's thickness h of each pair of ends (the particle's for a coast)."""
    h = model.state.thickness
    i, j = ends[:, 0], ends[:, 1]
    return np.where(j >= 0, np.minimum(h[i], h[np.maximum(j, 0)]), h[i])


def bond_caps(model: Model) -> np.ndarray:
    """:func:`end_caps` of the table's bonds."""
    return end_caps(model, model.bonds.ends)


def new_values(model: Model, ends: np.ndarray, thickness: np.ndarray | float) -> np.ndarray:
    """Values of new, unloaded bonds: thickness, width lambda min(D) (lambda D_i at a coast)
    and length (the distance now), forces zero."""
    s = model.state
    lam = model.parameters.bonds.width_fraction
    i, j = ends[:, 0], ends[:, 1]
    d_i = s.diameter[i]
    width = lam * np.where(j >= 0, np.minimum(d_i, s.diameter[np.maximum(j, 0)]), d_i)
    length = np.hypot(*(_other_point(model, ends) - s.position[i]).T)
    if np.any(length <= 0.0):
        raise InputError("bonds: a bond would join two ends at the same point")
    values = np.zeros((len(ends), len(BOND_VALUE_NAMES)))
    values[:, B_THICK] = thickness
    values[:, B_WIDTH] = width
    values[:, B_LENGTH] = length
    return values

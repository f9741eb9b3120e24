"""The bond table: bonds of refrozen ice between particles and to coasts, and the step's loops
over them. Units: SI.

A bond joins particle i to a particle j or to wall segment k (stored as j = -(k + 1)). The
table (:class:`BondTable`) holds, per bond, its ends, its values (``BOND_VALUE_NAMES``: the
refrozen thickness t_b, width w, length L, and the normal force, shear force and moment it
carries) and a status: ``INTACT``, or how it broke (``BROKEN_*``). It is a list of pairs, not a
part of the neighbour rows, so that a bond outlives any rebuild of the rows and its forces are
kept once per pair; each particle's bonds are listed in bond order (``starts``, ``members``: a
compressed row per particle), so that the gather of :func:`gather_bond_forces` sums them in a
fixed order and the bits do not depend on the thread count.

In a step (``integrate.run_steps``, after the contacts): :func:`bond_forces` advances every
intact bond by the relative motion of its ends (physics/bonds.py), breaks it where a failure
index reaches 1, where its pair is in contact and either particle yields in that step (ridging,
``bond_ridging_breaks``), or where an end has left the model, and stores the force and torques
on its ends; :func:`gather_bond_forces` adds them to each particle's force and torque. Broken
bonds keep their slot (with status) until :meth:`BondTable.compact` drops them between
batches. Bonds are formed and thickened by :class:`floedem.refreezing.Refreezing`.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from floedem._jit import inline_kernel, kernel, parallel_kernel
from floedem.neighbours import point_segment_distance
from floedem.physics.bonds import (
    bond_energy,
    bond_increments,
    bond_section,
    bond_stresses,
    failure_index,
    scaled_strength,
)
from floedem.physics.contact import concentration_factor, normal_damping, reduced_mass

BOND_VALUE_NAMES = ("thickness", "width", "length", "normal_force", "shear_force", "moment")
"""Per bond: refrozen thickness t_b (m), width w (m), length L (m), normal force F_n (N, tension
positive), shear force F_s (N, on i along t) and moment M (N m, on i)."""
B_THICK, B_WIDTH, B_LENGTH, B_FN, B_FS, B_M = range(len(BOND_VALUE_NAMES))
FORCE_NAMES = ("force_x", "force_y", "torque_i", "torque_j")
"""What :func:`bond_forces` leaves per bond for the gather: the force on i (on j its opposite)
and the torques on i and j."""

INTACT = 1
BROKEN_TENSION = -1  # tension and bending
BROKEN_SHEAR = -2
BROKEN_RIDGING = -3
BROKEN_GONE = -4  # an end left the model (open boundary, merged, melted)
BREAK_CAUSES = {
    BROKEN_TENSION: "tension",
    BROKEN_SHEAR: "shear",
    BROKEN_RIDGING: "ridging",
    BROKEN_GONE: "gone",
}
"""Status codes of broken bonds and their names in the output."""


@inline_kernel
def bond_geometry(i, j, position, diameter, segments):
    """Unit normal from i to the other end, the distance, and the arms of the two ends: the
    distance split in proportion to the diameters (the whole of it for i at a wall), so that a
    pair turning as one rigid body does not shear its bond."""
    xi = position[i, 0]
    yi = position[i, 1]
    if j >= 0:
        dx = position[j, 0] - xi
        dy = position[j, 1] - yi
    else:
        k = -j - 1
        x0 = segments[k, 0]
        y0 = segments[k, 1]
        x1 = segments[k, 2]
        y1 = segments[k, 3]
        _, s = point_segment_distance(xi, yi, x0, y0, x1, y1)
        dx = x0 + s * (x1 - x0) - xi
        dy = y0 + s * (y1 - y0) - yi
    dist = math.sqrt(dx * dx + dy * dy)
    if j >= 0:
        r_i = dist * diameter[i] / (diameter[i] + diameter[j])
        r_j = dist - r_i
    else:
        r_i = dist
        r_j = 0.0
    return dx / dist, dy / dist, dist, r_i, r_j


@kernel
def other_ends(ends, position, diameter, segments):
    """(B, 2) the partner's centre, or the coast's nearest point, of each pair of ends (m)."""
    points = np.zeros((len(ends), 2))
    for b in range(len(ends)):
        i = np.int64(ends[b, 0])
        j = np.int64(ends[b, 1])
        if j >= 0:
            points[b, 0] = position[j, 0]
            points[b, 1] = position[j, 1]
            continue
        nx, ny, dist, _, _ = bond_geometry(i, j, position, diameter, segments)
        points[b, 0] = position[i, 0] + dist * nx
        points[b, 1] = position[i, 1] + dist * ny
    return points


@inline_kernel
def bond_stiffness(c, i, j, length, concentration):
    """k_n, k_s (Pa/m) of a bond of length L: E_b (N/N_max)^j / L and G_b (N/N_max)^j / L, at
    the pair's mean concentration (the particle's at a coast), as the contacts' K_n of Eq. (5):
    a bond is no stiffer than the contact of the particles it joins."""
    n_c = concentration[i] if j < 0 else 0.5 * (concentration[i] + concentration[j])
    factor = concentration_factor(n_c, c.max_concentration, c.stiffness_exponent)
    return factor * c.bond_modulus / length, factor * c.bond_shear_modulus / length


@inline_kernel
def bond_load(c, f_n, f_s, moment, width, area, inertia):
    """The tension-bending and shear failure indices of a bond carrying F_n, F_s, M (failed at
    >= 1, with the strengths at its width) and its edge stress F_n/A + |M| w/2I (Pa)."""
    axial, bending, shear = bond_stresses(f_n, f_s, moment, area, inertia, width)
    scale = scaled_strength(1.0, width, c.bond_reference_length, c.bond_scale_exponent)
    tension_index, shear_index = failure_index(
        axial, bending, shear, scale * c.bond_tensile_strength,
        scale * c.bond_flexural_strength, scale * c.bond_shear_strength,
    )  # fmt: skip
    return tension_index, shear_index, axial + bending


@parallel_kernel
def bond_forces(
    position, velocity, spin, mass, diameter, concentration, active, shrink, segments, ends,
    values, status, out, c, dt,
):  # fmt: skip
    """Advance every intact bond over dt, break it where it fails, and store its forces in
    ``out`` (``FORCE_NAMES``, zero for a broken bond); returns the number broken now."""
    broken = 0
    for b in numba.prange(len(status)):
        out[b, 0] = 0.0
        out[b, 1] = 0.0
        out[b, 2] = 0.0
        out[b, 3] = 0.0
        if status[b] != INTACT:
            continue
        i = np.int64(ends[b, 0])
        j = np.int64(ends[b, 1])
        if not active[i] or (j >= 0 and not active[j]):
            status[b] = BROKEN_GONE
            broken += 1
            continue
        nx, ny, dist, r_i, r_j = bond_geometry(i, j, position, diameter, segments)
        tx = -ny
        ty = nx
        if j >= 0:
            dvx = velocity[j, 0] - velocity[i, 0]
            dvy = velocity[j, 1] - velocity[i, 1]
            w_j = spin[j]
        else:
            dvx = -velocity[i, 0]
            dvy = -velocity[i, 1]
            w_j = 0.0
        w_i = spin[i]
        v_n = dvx * nx + dvy * ny
        v_s = dvx * tx + dvy * ty - (w_i * r_i + w_j * r_j)
        rel_spin = w_j - w_i
        thickness = values[b, B_THICK]
        width = values[b, B_WIDTH]
        area, inertia = bond_section(width, thickness)
        k_n, k_s = bond_stiffness(c, i, j, values[b, B_LENGTH], concentration)
        d_n, d_s, d_m = bond_increments(k_n, k_s, area, inertia, v_n, v_s, rel_spin, dt)
        f_n = values[b, B_FN] + d_n
        f_s = values[b, B_FS] + d_s
        moment = values[b, B_M] + d_m
        values[b, B_FN] = f_n
        values[b, B_FS] = f_s
        values[b, B_M] = moment
        tension_index, shear_index, _ = bond_load(c, f_n, f_s, moment, width, area, inertia)
        cause = INTACT
        if tension_index >= 1.0:
            cause = BROKEN_TENSION
        elif shear_index >= 1.0:
            cause = BROKEN_SHEAR
        elif (
            c.bond_ridging_breaks
            and c.plastic
            and dist < 0.5 * (diameter[i] + (diameter[j] if j >= 0 else 0.0))
            and (shrink[i] > 0.0 or (j >= 0 and shrink[j] > 0.0))
        ):
            cause = BROKEN_RIDGING
        if cause != INTACT:
            status[b] = cause
            broken += 1
            continue
        m_i = mass[i]
        inertia_i = 0.125 * m_i * diameter[i] * diameter[i]
        if j >= 0:
            m_eff = reduced_mass(m_i, mass[j])
            inertia_j = 0.125 * mass[j] * diameter[j] * diameter[j]
            i_eff = inertia_i * inertia_j / (inertia_i + inertia_j)
        else:
            m_eff = m_i
            i_eff = inertia_i
        zeta = c.bond_damping_ratio
        c_n = normal_damping(zeta, m_eff, k_n * area)
        f_n_total = f_n + c_n * v_n
        f_s_total = f_s + c_n * math.sqrt(k_s / k_n) * v_s
        m_total = moment + normal_damping(zeta, i_eff, k_n * inertia) * rel_spin
        out[b, 0] = f_n_total * nx + f_s_total * tx
        out[b, 1] = f_n_total * ny + f_s_total * ty
        out[b, 2] = r_i * f_s_total + m_total
        out[b, 3] = r_j * f_s_total - m_total
    return broken


@parallel_kernel
def gather_bond_forces(ends, out, starts, members, force, torque):
    """Add each particle's bond forces and torques to ``force`` and ``torque``, in bond order."""
    for i in numba.prange(len(starts) - 1):
        fx = 0.0
        fy = 0.0
        tq = 0.0
        for a in range(starts[i], starts[i + 1]):
            b = members[a]
            if np.int64(ends[b, 0]) == i:
                fx += out[b, 0]
                fy += out[b, 1]
                tq += out[b, 2]
            else:
                fx -= out[b, 0]
                fy -= out[b, 1]
                tq += out[b, 3]
        force[i, 0] += fx
        force[i, 1] += fy
        torque[i] += tq


@kernel
def bond_pass(state, bonds, segments, c, dt, work):
    """Bond forces of one step on the model's tuples (after the contacts, which fill the
    plastic demand ``work[2]``); returns the number of bonds broken in it."""
    ends, values, status, out, starts, members = bonds
    if len(status) == 0:
        return 0
    force, torque, shrink = work[0], work[1], work[2]
    position, velocity, spin, mass, diameter, concentration, active = (
        state[0], state[1], state[2], state[3], state[4], state[5], state[7]
    )  # fmt: skip
    broken = bond_forces(
        position, velocity, spin, mass, diameter, concentration, active, shrink, segments, ends,
        values, status, out, c, dt,
    )  # fmt: skip
    gather_bond_forces(ends, out, starts, members, force, torque)
    return broken


@kernel
def bond_energies(ends, values, status, concentration, c):
    """Elastic energy of each bond (J), 0 for broken ones."""
    energy = np.zeros(len(status))
    for b in range(len(status)):
        if status[b] != INTACT:
            continue
        area, inertia = bond_section(values[b, B_WIDTH], values[b, B_THICK])
        i = np.int64(ends[b, 0])
        j = np.int64(ends[b, 1])
        k_n, k_s = bond_stiffness(c, i, j, values[b, B_LENGTH], concentration)
        energy[b] = bond_energy(
            values[b, B_FN], values[b, B_FS], values[b, B_M], k_n, k_s, area, inertia
        )
    return energy


@kernel
def bond_failure(values, status, c):
    """Each bond's largest failure index (1: failing) and its edge stress (Pa, tension
    positive: F_n/A + |M| w / 2I); NaN for broken bonds."""
    index = np.full(len(status), np.nan)
    stress = np.full(len(status), np.nan)
    for b in range(len(status)):
        if status[b] != INTACT:
            continue
        width = values[b, B_WIDTH]
        area, inertia = bond_section(width, values[b, B_THICK])
        t_index, s_index, edge = bond_load(
            c, values[b, B_FN], values[b, B_FS], values[b, B_M], width, area, inertia
        )
        index[b] = max(t_index, s_index)
        stress[b] = edge
    return index, stress


def particle_ends(ends: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Every particle end of the bonds ``ends`` and the row it comes from: each i, then each j
    that is a particle (a coast end is not a particle)."""
    rows = np.arange(len(ends), dtype=np.int64)
    j = ends[:, 1]
    return np.concatenate([ends[:, 0], j[j >= 0]]), np.concatenate([rows, rows[j >= 0]])


def empty_bonds(n: int) -> tuple[np.ndarray, ...]:
    """The bond tuple of a model without bonds: no bonds, every particle's list empty."""
    return (
        np.zeros((0, 2), dtype=np.int64),
        np.zeros((0, len(BOND_VALUE_NAMES))),
        np.zeros(0, dtype=np.int8),
        np.zeros((0, len(FORCE_NAMES))),
        np.zeros(n + 1, dtype=np.int64),
        np.zeros(0, dtype=np.int64),
    )


class BondTable:
    """The model's bonds (see the module's docstring).

    Attributes:
        ends: (B, 2) int64 particle i and partner j (j = -(k + 1): wall segment k).
        values: (B, 6) ``BOND_VALUE_NAMES``.
        status: (B,) int8 ``INTACT`` or a ``BROKEN_*`` code.
        broken: bonds broken so far, by cause name (counts since the run started).
    """

    def __init__(self, n: int) -> None:
        self.n = n
        self.ends, self.values, self.status, self._out, self.starts, self.members = empty_bonds(n)
        self.broken = dict.fromkeys(BREAK_CAUSES.values(), 0)
        self.formed = 0
        self.broken_per_particle = np.zeros(n, dtype=np.int64)
        """Bonds each particle has lost so far (both ends of a pair count), for the damage."""

    # ------------------------------------------------------------------------------ tuple --
    @property
    def arrays(self) -> tuple[np.ndarray, ...]:
        """(ends, values, status, forces scratch, starts, members): what the step takes."""
        return self.ends, self.values, self.status, self._out, self.starts, self.members

    def __len__(self) -> int:
        return len(self.status)

    @property
    def intact(self) -> np.ndarray:
        """Mask of the intact bonds."""
        return self.status == INTACT

    def count(self) -> int:
        """Number of intact bonds."""
        return int(np.count_nonzero(self.status == INTACT))

    # -------------------------------------------------------------------------- changes --
    def _index(self) -> None:
        """Each particle's bonds in bond order (``starts``, ``members``)."""
        owner, bond = particle_ends(self.ends)
        order = np.lexsort((bond, owner))
        self.members = np.ascontiguousarray(bond[order])
        self.starts = np.zeros(self.n + 1, dtype=np.int64)
        np.cumsum(np.bincount(owner, minlength=self.n), out=self.starts[1:])
        self._out = np.zeros((len(self.status), len(FORCE_NAMES)))

    def add(self, ends: np.ndarray, values: np.ndarray) -> None:
        """Append new intact bonds (``ends`` (k, 2), ``values`` (k, 6), forces 0 or given)."""
        ends = np.asarray(ends, dtype=np.int64).reshape(-1, 2)
        if len(ends) == 0:
            return
        values = np.asarray(values, dtype=np.float64).reshape(len(ends), len(BOND_VALUE_NAMES))
        self.ends = np.concatenate([self.ends, ends])
        self.values = np.concatenate([self.values, values])
        self.status = np.concatenate([self.status, np.full(len(ends), INTACT, dtype=np.int8)])
        self.formed += len(ends)
        self._index()

    def compact(self) -> dict[str, int]:
        """Drop broken bonds, adding them to ``broken`` by cause; returns this call's counts."""
        dead = self.status != INTACT
        counts = {name: int(np.count_nonzero(self.status == code)) for code, name in
                  BREAK_CAUSES.items()}  # fmt: skip
        if dead.any():
            lost, _ = particle_ends(self.ends[dead])
            self.broken_per_particle += np.bincount(lost, minlength=self.n)
            keep = ~dead
            self.ends = np.ascontiguousarray(self.ends[keep])
            self.values = np.ascontiguousarray(self.values[keep])
            self.status = np.ascontiguousarray(self.status[keep])
            self._index()
        for name, k in counts.items():
            self.broken[name] += k
        return counts

    def broken_total(self) -> int:
        """Bonds broken so far, those not yet dropped from the table included."""
        return sum(self.broken.values()) + int(np.count_nonzero(self.status < 0))

    def damage(self) -> np.ndarray:
        """Per particle, bonds lost / (bonds lost + intact bonds), NaN where it never had one
        (counted as of the last :meth:`compact`, intact ones now)."""
        lost = self.broken_per_particle.astype(np.float64)
        total = lost + self.per_particle_count()
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(total > 0, lost / total, np.nan)

    def pair_keys(self) -> np.ndarray:
        """A key per bond, unique per pair of ends (for finding existing bonds)."""
        i = self.ends[:, 0]
        j = self.ends[:, 1]
        return pair_key(i, j, self.n)

    # ------------------------------------------------------------------------ per particle --
    def per_particle_count(self) -> np.ndarray:
        """Intact bonds of each particle (a wall bond counts once, for its particle)."""
        owners, _ = particle_ends(self.ends[self.status == INTACT])
        return np.bincount(owners, minlength=self.n).astype(np.int64)

    # -------------------------------------------------------------------------- checkpoint --
    def checkpoint_arrays(self) -> dict[str, np.ndarray]:
        """What a checkpoint keeps of the table."""
        return {
            "ends": self.ends,
            "values": self.values,
            "status": self.status,
            "broken": np.array([self.broken[name] for name in BREAK_CAUSES.values()]),
            "formed": np.array(self.formed),
            "broken_per_particle": self.broken_per_particle,
        }

    def restore_arrays(self, data: dict[str, np.ndarray]) -> None:
        """Put a checkpoint's table back."""
        self.ends = np.ascontiguousarray(data["ends"], dtype=np.int64).reshape(-1, 2)
        self.values = np.ascontiguousarray(data["values"], dtype=np.float64).reshape(
            -1, len(BOND_VALUE_NAMES)
        )
        self.status = np.ascontiguousarray(data["status"], dtype=np.int8)
        for name, k in zip(BREAK_CAUSES.values(), data["broken"], strict=True):
            self.broken[name] = int(k)
        self.formed = int(data["formed"])
        lost = np.asarray(data["broken_per_particle"], dtype=np.int64)
        self.broken_per_particle = np.zeros(self.n, dtype=np.int64)
        self.broken_per_particle[: len(lost)] = lost
        self._index()


def pair_key(i: np.ndarray, j: np.ndarray, n: int) -> np.ndarray:
    """One int64 per unordered pair of ends (i, j), j a particle or -(k + 1) a wall."""
    i = np.asarray(i, dtype=np.int64)
    j = np.asarray(j, dtype=np.int64)
    lo = np.where(j >= 0, np.minimum(i, j), i)
    hi = np.where(j >= 0, np.maximum(i, j), j)
    return lo * (2 * n + 2) + (hi + n + 1)


@kernel
def bond_rates(ends, values, status, mass, diameter, concentration, active, c):
    """Each bond's largest stiffness rate (1/s^2) over its three modes (:func:`stiffest_bond`),
    0 for broken bonds and bonds with an end no longer in the model."""
    rates = np.zeros(len(status))
    for b in range(len(status)):
        i = np.int64(ends[b, 0])
        j = np.int64(ends[b, 1])
        if status[b] != INTACT or not active[i] or (j >= 0 and not active[j]):
            continue
        area, second = bond_section(values[b, B_WIDTH], values[b, B_THICK])
        k_n, k_s = bond_stiffness(c, i, j, values[b, B_LENGTH], concentration)
        inv_m = 1.0 / mass[i]
        inertia_i = 0.125 * mass[i] * diameter[i] * diameter[i]
        inv_i = 1.0 / inertia_i
        arms = 0.25 * diameter[i] * diameter[i] / inertia_i
        if j >= 0:
            inertia_j = 0.125 * mass[j] * diameter[j] * diameter[j]
            inv_m += 1.0 / mass[j]
            inv_i += 1.0 / inertia_j
            arms += 0.25 * diameter[j] * diameter[j] / inertia_j
        stretch = k_n * area * inv_m
        shear = k_s * area * (inv_m + arms)
        bend = k_n * second * inv_i
        rates[b] = max(stretch, shear, bend)
    return rates


def stiffest_bond(
    table: BondTable, mass: np.ndarray, diameter: np.ndarray, concentration: np.ndarray,
    active: np.ndarray, c,
) -> tuple:  # fmt: skip
    """Largest stiffness rate (1/s^2) of the intact bonds, over their three modes, in the units
    of K_n/m* of Eq. (10), and its ends (rate 0, -1, -1 without bonds): the stretch k_n A/m*,
    the shear with the spins it drives k_s A (1/m_i + 1/m_j + r_i^2/I_i + r_j^2/I_j) and the
    bending k_n I (1/I_i + 1/I_j) (a coast: 1/m_j = 1/I_j = 0; arms D/2). A bond with an end
    no longer in the model (it breaks in the next step) is left out."""
    if len(table) == 0:
        return 0.0, -1, -1
    rates = bond_rates(
        table.ends, table.values, table.status, mass, diameter, concentration, active, c
    )
    b = int(np.argmax(rates))
    if rates[b] <= 0.0:
        return 0.0, -1, -1
    return float(rates[b]), int(table.ends[b, 0]), int(table.ends[b, 1])

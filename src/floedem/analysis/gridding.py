"""Particle fields on a regular Eulerian grid, for contour plots and comparison with grid models.

**Units.** SI throughout: positions, grid spacings and diameters in m, thickness in m, velocity
in m s-1, mass in kg, concentrations and area fractions as fractions (1 = fully ice-covered).

A floedem particle is a disk of diameter D that stands for a patch of floes covering the fraction
N of the disk with ice of mean thickness h, so it carries the ice area N pi D^2/4 and the ice
volume h N pi D^2/4 (its mass divided by rho_i). Two kinds of grid field are made from the
particles:

**Conservative fields** (:func:`ice_volume_per_area`, :func:`ice_area_fraction`). Each particle's
ice volume (or ice area) is spread over the cells its disk covers, in proportion to the area of
overlap. The overlap is approximated by a fixed pattern of ``SAMPLE_POINTS`` points that divide
the disk into rings of equal area (the centre plus a sunflower pattern); each point carries the
same share. The shares of one particle add up to exactly its whole volume, and points of a
particle near the grid edge that fall outside the grid are moved to the nearest cell, so the
grid holds every particle's whole amount: sum(value * cell_area) equals the total to round-off.
A particle belongs to the grid when its centre lies in the grid's extent (cell edges included
on the low side only, so adjacent grids share no particle); particles whose centre is outside
are left out whole. The fields are

- ``sivol`` (m; SIMIP sivol, CICE hi): ice volume per unit cell area, the grid-mean ice
  thickness (what a grid model calls the ice "volume per area" or "effective thickness");
- ``siconc`` (1; SIMIP siconc, CICE aice): ice area per unit cell area, the true ice area
  fraction. A square lattice of touching disks of concentration N covers only N pi/4 of the
  plane, because the gaps between disks are open water;
- ``sithick`` (m; SIMIP sithick): sivol / siconc, the thickness of the ice where there is ice.

**Kernel fields** (:func:`concentration_and_thickness`, :func:`velocity_field`), the fields as
Li et al. (2014) contour them. Particle values are interpolated to the cell centres with a
normalised smooth kernel (a Shepard / SPH-like mean): a cell's value is
sum_i W_i w_i q_i / sum_i W_i w_i over the particles i whose centre is within the kernel radius
H of the cell centre, where W_i = W(r_i / H) is the Wendland C2 kernel
W(q) = (1 - q)^4 (1 + 4 q) for q < 1 (0 beyond) and w_i a per-particle weight:

- ``concentration`` (1): mean of the particle concentrations N weighted by disk area
  (w = pi D^2/4), i.e. kernel-weighted ice area over kernel-weighted disk area. This is the
  paper's reading: a lattice of particles with N = 0.8 reads 0.8 (80%) whatever the gaps
  between the disks. Cells with no particle within reach read 0 (open water).
- ``thickness`` (m): mean of the particle thicknesses h weighted by ice area
  (w = N pi D^2/4), the mean thickness of the ice that is there (CF's ``sea_ice_thickness``);
  NaN where no particle is within reach.
- ``u``, ``v`` (m s-1): mass-weighted means (w = m) of the particle velocities, the velocity of
  the ice's centre of mass near the cell; NaN where no particle is within reach.

**Derived fields.** ``sidivvel`` and ``sishevel`` (s-1; :func:`velocity_divergence_shear`)
are the divergence and the maximum shear of the gridded (u, v); ``siu``, ``siv``
(:func:`east_north_velocity`) its east and north components when the model has a map
projection. ``sistressave`` and ``sistressmax`` (N m-1; :func:`contact_stress_fields`) are the
invariants of the Love-Weber contact stress of each cell, made by the gridded writer from the
model's contact forces. ``docs/output.md`` maps every field to its SIMIP and CICE names.

The default kernel radius is the largest particle diameter, which reaches at least one particle
from every point inside a square or hexagonal lattice of touching disks.

:func:`grid_snapshot` makes all of these from a floedem output dataset (one time or every time)
as an :class:`xarray.Dataset` with CF attributes.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from floedem._jit import kernel
from floedem.analysis.floes import particle_areas
from floedem.errors import InputError
from floedem.output.schema import GRID_VARIABLES
from floedem.parameters import ICE_DENSITY
from floedem.timeaxis import ORIGIN_ATTRIBUTES

if TYPE_CHECKING:
    import xarray as xr

SAMPLE_POINTS = 65
"""Points per disk used to spread a particle's volume over the cells it overlaps."""

MAX_CELLS = 100_000_000
"""Largest number of cells a :class:`RegularGrid` may have."""


_GOLDEN_ANGLE = math.pi * (3.0 - math.sqrt(5.0))


def disk_pattern(n: int = SAMPLE_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """Offsets (px, py) of ``n`` points on the unit disk, each standing for 1/n of its area.

    The first point is the centre, standing for the central disk of radius sqrt(1/n); point k
    (k = 1..n-1) lies at radius sqrt((k + 1/2)/n), the middle (by area) of the ring between
    radii sqrt(k/n) and sqrt((k+1)/n), at the angle k times the golden angle (a sunflower).
    """
    if n < 1:
        raise InputError(f"disk pattern points: {n!r}; must be >= 1")
    k = np.arange(1, n, dtype=np.float64)
    r = np.sqrt((k + 0.5) / n)
    theta = k * _GOLDEN_ANGLE
    px = np.concatenate([[0.0], r * np.cos(theta)])
    py = np.concatenate([[0.0], r * np.sin(theta)])
    return px, py


_PATTERN_X, _PATTERN_Y = disk_pattern()


def _finite_number(name: str, value: Any) -> float:
    if isinstance(value, bool):
        raise InputError(f"{name}: {value!r}; must be a finite number (m)")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{name}: {value!r}; must be a finite number (m)") from None
    if not math.isfinite(out):
        raise InputError(f"{name}: {value!r}; must be a finite number (m)")
    return out


def _positive(name: str, value: Any) -> float:
    out = _finite_number(name, value)
    if not out > 0:
        raise InputError(f"{name}: {value!r}; allowed range > 0 m (finite)")
    return out


def _count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        if isinstance(value, float | np.floating) and float(value).is_integer():
            value = int(value)
        else:
            raise InputError(f"{name}: {value!r}; must be an integer >= 1")
    if value < 1:
        raise InputError(f"{name}: {value!r}; allowed range >= 1 (integer)")
    return int(value)


@dataclass(frozen=True)
class RegularGrid:
    """A regular grid of nx by ny rectangular cells.

    Attributes:
        x0, y0: centre of the first cell (lowest x, lowest y) (m).
        dx, dy: cell sizes (m), > 0.
        nx, ny: numbers of cells along x and y, >= 1.

    Fields on the grid are arrays of shape (ny, nx): row j, column i is the cell centred at
    (x0 + i dx, y0 + j dy).
    """

    x0: float
    y0: float
    dx: float
    dy: float
    nx: int
    ny: int

    def __post_init__(self) -> None:
        object.__setattr__(self, "x0", _finite_number("x0", self.x0))
        object.__setattr__(self, "y0", _finite_number("y0", self.y0))
        object.__setattr__(self, "dx", _positive("dx", self.dx))
        object.__setattr__(self, "dy", _positive("dy", self.dy))
        object.__setattr__(self, "nx", _count("nx", self.nx))
        object.__setattr__(self, "ny", _count("ny", self.ny))
        if self.nx * self.ny > MAX_CELLS:
            raise InputError(
                f"nx * ny: {self.nx} x {self.ny} = {self.nx * self.ny} cells; allowed at most "
                f"{MAX_CELLS} (use larger cells)"
            )

    @classmethod
    def covering(
        cls, x_min: float, x_max: float, y_min: float, y_max: float, spacing: float
    ) -> RegularGrid:
        """The grid of square cells of side ``spacing`` (m) that covers the rectangle.

        The grid has as few cells as cover [x_min, x_max] x [y_min, y_max] (at least one each
        way) and is centred on the rectangle.
        """
        x_min = _finite_number("x_min", x_min)
        x_max = _finite_number("x_max", x_max)
        y_min = _finite_number("y_min", y_min)
        y_max = _finite_number("y_max", y_max)
        spacing = _positive("spacing", spacing)
        if x_max < x_min:
            raise InputError(f"x_max: {x_max!r}; allowed range >= x_min = {x_min!r} m")
        if y_max < y_min:
            raise InputError(f"y_max: {y_max!r}; allowed range >= y_min = {y_min!r} m")
        counts = []
        for name, span in (("nx", x_max - x_min), ("ny", y_max - y_min)):
            cells = max(1.0, math.ceil(span / spacing * (1.0 - 1e-12)))
            if cells > MAX_CELLS:
                raise InputError(
                    f"spacing: {spacing!r} m gives {cells:.0f} cells along {name[1]}; allowed "
                    f"at most {MAX_CELLS} cells in all (use larger cells)"
                )
            counts.append(int(cells))
        nx, ny = counts
        x0 = 0.5 * (x_min + x_max) - 0.5 * (nx - 1) * spacing
        y0 = 0.5 * (y_min + y_max) - 0.5 * (ny - 1) * spacing
        return cls(x0=x0, y0=y0, dx=spacing, dy=spacing, nx=nx, ny=ny)

    @property
    def x(self) -> np.ndarray:
        """Cell-centre x coordinates (m), shape (nx,)."""
        return self.x0 + self.dx * np.arange(self.nx)

    @property
    def y(self) -> np.ndarray:
        """Cell-centre y coordinates (m), shape (ny,)."""
        return self.y0 + self.dy * np.arange(self.ny)

    @property
    def x_edges(self) -> np.ndarray:
        """Cell-edge x coordinates (m), shape (nx + 1,)."""
        return self.x0 + self.dx * (np.arange(self.nx + 1) - 0.5)

    @property
    def y_edges(self) -> np.ndarray:
        """Cell-edge y coordinates (m), shape (ny + 1,)."""
        return self.y0 + self.dy * (np.arange(self.ny + 1) - 0.5)

    @property
    def cell_area(self) -> float:
        """Area of one cell (m^2)."""
        return self.dx * self.dy

    @property
    def shape(self) -> tuple[int, int]:
        """Shape (ny, nx) of a field on the grid."""
        return (self.ny, self.nx)

    @property
    def extent(self) -> tuple[float, float, float, float]:
        """Outer edges (x_min, x_max, y_min, y_max) of the grid (m)."""
        return (
            self.x0 - 0.5 * self.dx,
            self.x0 + (self.nx - 0.5) * self.dx,
            self.y0 - 0.5 * self.dy,
            self.y0 + (self.ny - 0.5) * self.dy,
        )


# ---------------------------------------------------------------------------------------------
# compiled kernels


@kernel
def _deposit(x, y, radius, amount, x_lo, y_lo, dx, dy, nx, ny, px, py, out):
    """Add each particle's ``amount`` to ``out`` (ny, nx), shared equally over its disk points.

    Particles with a non-finite value or a centre outside the grid are skipped; disk points
    outside the grid go to the nearest cell.
    """
    npts = px.size
    share_factor = 1.0 / npts
    for p in range(x.size):
        xp = x[p]
        yp = y[p]
        rp = radius[p]
        qp = amount[p]
        if not (math.isfinite(xp) and math.isfinite(yp) and math.isfinite(rp)):
            continue
        if not math.isfinite(qp):
            continue
        fx = (xp - x_lo) / dx
        fy = (yp - y_lo) / dy
        if not (fx >= 0.0 and fx < nx and fy >= 0.0 and fy < ny):
            continue
        share = qp * share_factor
        for k in range(npts):
            fx = (xp + rp * px[k] - x_lo) / dx
            fy = (yp + rp * py[k] - y_lo) / dy
            if fx < 0.0:
                i = 0
            elif fx >= nx:
                i = nx - 1
            else:
                i = int(fx)
            if fy < 0.0:
                j = 0
            elif fy >= ny:
                j = ny - 1
            else:
                j = int(fy)
            out[j, i] += share


@kernel
def _wendland_c2(q):
    if q >= 1.0:
        return 0.0
    a = 1.0 - q
    return a * a * a * a * (1.0 + 4.0 * q)


@kernel
def _kernel_sums(x, y, weights, x0, y0, dx, dy, nx, ny, reach, out):
    """out[k, j, i] += W(r/reach) * weights[p, k] for every particle p within reach of cell i, j.

    Particles with non-finite positions or weights are skipped.
    """
    nq = weights.shape[1]
    for p in range(x.size):
        xp = x[p]
        yp = y[p]
        if not (math.isfinite(xp) and math.isfinite(yp)):
            continue
        good = True
        for k in range(nq):
            if not math.isfinite(weights[p, k]):
                good = False
        if not good:
            continue
        # cell index range within reach, clipped to the grid as floats before conversion
        flo = max(math.ceil(min(max((xp - reach - x0) / dx, -1.0), nx + 1.0)), 0)
        fhi = min((xp + reach - x0) / dx, nx - 1.0)
        glo = max(math.ceil(min(max((yp - reach - y0) / dy, -1.0), ny + 1.0)), 0)
        ghi = min((yp + reach - y0) / dy, ny - 1.0)
        if fhi < 0.0 or ghi < 0.0 or flo > nx - 1 or glo > ny - 1:
            continue
        for j in range(int(glo), math.floor(ghi) + 1):
            ry = y0 + j * dy - yp
            for i in range(int(flo), math.floor(fhi) + 1):
                rx = x0 + i * dx - xp
                r = math.sqrt(rx * rx + ry * ry)
                w = _wendland_c2(r / reach)
                if w > 0.0:
                    for k in range(nq):
                        out[k, j, i] += w * weights[p, k]


# ---------------------------------------------------------------------------------------------
# array functions


# ------------------------------------------------- amounts spread by a smoothing kernel --
_CHUNK_WEIGHTS = 4_000_000
"""Particle-cell weights :func:`smoothed_per_area` holds at once."""


def _wendland(q: np.ndarray) -> np.ndarray:
    """Wendland C2, (1 - q)^4 (1 + 4 q) for q < 1, 0 beyond, over arrays (as _wendland_c2)."""
    a = np.clip(1.0 - q, 0.0, None)
    return a**4 * (1.0 + 4.0 * q)


def smoothed_per_area(
    x: np.ndarray,
    y: np.ndarray,
    amounts: np.ndarray,
    grid: RegularGrid,
    radius: float,
    sea: np.ndarray | None = None,
) -> np.ndarray:
    """Per-particle amounts spread over the cells by a smoothing kernel, per unit cell area.

    Each particle whose centre lies in the grid's extent shares each of its amounts among the
    cells whose centre is within ``radius`` (m) of it, in proportion to the Wendland C2 kernel
    W(r / radius) at the cell centre, the shares normalised to add up to its whole amount:
    ``(out[k] * grid.cell_area).sum()`` is the total of ``amounts[:, k]`` over those particles,
    to round-off. With ``sea`` (ny, nx, bool), cells outside it (land) take no share; a
    particle with no sea cell in reach puts its amount in its own cell.

    Args:
        x, y: particle centres (m); particles with a non-finite centre or amount are skipped.
        amounts: (n,) or (n, k) amounts (ice area m^2, ice volume m^3).
        grid: the grid.
        radius: the kernel radius (m), > 0; at least a cell's half-diagonal reaches a cell.
        sea: the cells that may take a share; default all.

    Returns:
        Array (k, ny, nx) of amount per cell area (a (n,) input gives k = 1).
    """
    ok = isinstance(radius, int | float | np.number) and not isinstance(radius, bool)
    if not (ok and math.isfinite(radius) and radius > 0):
        raise InputError(f"radius: {radius!r}; must be a finite number > 0 (m)")
    x = np.asarray(x, dtype=np.float64).ravel()
    y = np.asarray(y, dtype=np.float64).ravel()
    q = np.asarray(amounts, dtype=np.float64)
    q = q.reshape(-1, 1) if q.ndim == 1 else q
    if q.shape[0] != x.size or y.size != x.size:
        raise InputError(f"amounts: shape {q.shape}; expected ({x.size}, k), one row per particle")
    if sea is not None and np.shape(sea) != grid.shape:
        raise InputError(f"sea: shape {np.shape(sea)}; expected {grid.shape} (ny, nx)")
    x_lo, _, y_lo, _ = grid.extent
    with np.errstate(invalid="ignore"):
        fi = np.floor((x - x_lo) / grid.dx)
        fj = np.floor((y - y_lo) / grid.dy)
    keep = np.isfinite(q).all(axis=1) & (fi >= 0) & (fi < grid.nx) & (fj >= 0) & (fj < grid.ny)
    x, y, q = x[keep], y[keep], q[keep]
    fi, fj = fi[keep].astype(np.int64), fj[keep].astype(np.int64)
    mx, my = math.ceil(radius / grid.dx) + 1, math.ceil(radius / grid.dy) + 1
    ox, oy = (a.ravel() for a in np.meshgrid(np.arange(-mx, mx + 1), np.arange(-my, my + 1)))
    own = int(np.flatnonzero((ox == 0) & (oy == 0))[0])
    out = np.zeros((q.shape[1], grid.ny * grid.nx))
    chunk = max(1, _CHUNK_WEIGHTS // ox.size)
    for a in range(0, x.size, chunk):
        b = slice(a, a + chunk)
        i = fi[b, None] + ox[None, :]
        j = fj[b, None] + oy[None, :]
        inside = (i >= 0) & (i < grid.nx) & (j >= 0) & (j < grid.ny)
        i, j = np.clip(i, 0, grid.nx - 1), np.clip(j, 0, grid.ny - 1)
        r = np.hypot(grid.x0 + i * grid.dx - x[b, None], grid.y0 + j * grid.dy - y[b, None])
        w = _wendland(r / radius) * inside
        if sea is not None:
            w *= np.asarray(sea, dtype=bool)[j, i]
        total = w.sum(axis=1)
        alone = ~(total > 0)
        w[alone] = 0.0
        w[alone, own] = 1.0
        total[alone] = 1.0
        w /= total[:, None]
        cells = (j * grid.nx + i).ravel()
        for k in range(q.shape[1]):
            out[k] += np.bincount(cells, (w * q[b, k, None]).ravel(), minlength=out.shape[1])
    return out.reshape(q.shape[1], grid.ny, grid.nx) / grid.cell_area


def _particle_arrays(**arrays: Any) -> dict[str, np.ndarray]:
    """1-D float arrays of one length; a single number is used for every particle."""
    out = {name: np.asarray(values, dtype=np.float64) for name, values in arrays.items()}
    n = None
    for name, a in out.items():
        if a.ndim > 1:
            raise InputError(f"{name}: shape {a.shape}; must be one value per particle (1-D)")
        if a.ndim == 1:
            if n is None:
                n = a.size
            elif a.size != n:
                raise InputError(f"{name}: {a.size} values; expected {n}, one per particle")
    n = 1 if n is None else n
    return {
        name: np.ascontiguousarray(np.broadcast_to(a, (n,)) if a.ndim == 0 else a)
        for name, a in out.items()
    }


def _check_grid(grid: Any) -> RegularGrid:
    if not isinstance(grid, RegularGrid):
        raise InputError(
            f"grid: {type(grid).__name__}; must be a floedem.analysis.gridding.RegularGrid"
        )
    return grid


def _deposit_per_area(x, y, diameter, amount, grid: RegularGrid) -> np.ndarray:
    out = np.zeros(grid.shape)
    x_lo, _, y_lo, _ = grid.extent
    _deposit(
        x, y, 0.5 * diameter, amount, x_lo, y_lo, grid.dx, grid.dy, grid.nx, grid.ny,
        _PATTERN_X, _PATTERN_Y, out,
    )  # fmt: skip
    return out / grid.cell_area


def ice_volume_per_area(
    x: np.ndarray,
    y: np.ndarray,
    diameter: np.ndarray,
    concentration: np.ndarray,
    thickness: np.ndarray,
    grid: RegularGrid,
) -> np.ndarray:
    """Ice volume per unit area (m) on ``grid``, shape (ny, nx), conserving the ice volume.

    Each particle's ice volume h N pi D^2/4 is spread over the cells its disk overlaps, by area
    of overlap (sampled on ``SAMPLE_POINTS`` points); its points outside the grid go to the
    nearest cell, so ``(field * grid.cell_area).sum()`` equals the total volume of the particles
    whose centre is inside the grid, to round-off. NaN particles (those that left) are skipped.

    Args:
        x, y: particle centres (m).
        diameter: particle diameters D (m).
        concentration: particle concentrations N (fraction).
        thickness: particle thicknesses h (m).
        grid: the grid.
    """
    grid = _check_grid(grid)
    a = _particle_arrays(
        x=x, y=y, diameter=diameter, concentration=concentration, thickness=thickness
    )
    volume = a["thickness"] * a["concentration"] * (math.pi / 4.0) * a["diameter"] ** 2
    return _deposit_per_area(a["x"], a["y"], a["diameter"], volume, grid)


def ice_area_fraction(
    x: np.ndarray,
    y: np.ndarray,
    diameter: np.ndarray,
    concentration: np.ndarray,
    grid: RegularGrid,
) -> np.ndarray:
    """Ice area per unit cell area (fraction) on ``grid``, shape (ny, nx), conserving ice area.

    The same area-of-overlap spreading as :func:`ice_volume_per_area`, applied to each
    particle's ice area N pi D^2/4. This is the true ice area fraction: a square lattice of
    touching disks of concentration N gives N pi/4, since the gaps between disks are water.
    Values can exceed 1 where particles overlap (compressed ice). NaN particles are skipped.
    """
    grid = _check_grid(grid)
    a = _particle_arrays(x=x, y=y, diameter=diameter, concentration=concentration)
    area = particle_areas(a["concentration"], a["diameter"])
    return _deposit_per_area(a["x"], a["y"], a["diameter"], area, grid)


def ice_area_mean(
    x: np.ndarray,
    y: np.ndarray,
    diameter: np.ndarray,
    concentration: np.ndarray,
    values: np.ndarray,
    grid: RegularGrid,
) -> np.ndarray:
    """The mean of a per-particle quantity over the ice area of each cell (shape (ny, nx)):
    each particle's ``values`` weighted by its ice area N pi D^2/4 spread as in
    :func:`ice_area_fraction`; NaN where a cell has no ice (SIMIP's "where sea_ice" means,
    as sisnthick and sitemptop)."""
    weighted = ice_volume_per_area(x, y, diameter, concentration, values, grid)
    area = ice_area_fraction(x, y, diameter, concentration, grid)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(area > 0, weighted / area, np.nan)


def _reach(kernel_radius: float | None, diameter: np.ndarray, grid: RegularGrid) -> float:
    if kernel_radius is not None:
        return _positive("kernel_radius", kernel_radius)
    finite = diameter[np.isfinite(diameter)]
    if finite.size and finite.max() > 0:
        return float(finite.max())
    return max(grid.dx, grid.dy)


def _sums(x, y, weights: np.ndarray, grid: RegularGrid, reach: float) -> np.ndarray:
    out = np.zeros((weights.shape[1], grid.ny, grid.nx))
    _kernel_sums(
        x, y, np.ascontiguousarray(weights), grid.x0, grid.y0, grid.dx, grid.dy,
        grid.nx, grid.ny, reach, out,
    )  # fmt: skip
    return out


def _ratio(numerator: np.ndarray, denominator: np.ndarray, empty: float) -> np.ndarray:
    out = np.full(numerator.shape, empty)
    ok = denominator > 0
    out[ok] = numerator[ok] / denominator[ok]
    return out


def concentration_and_thickness(
    x: np.ndarray,
    y: np.ndarray,
    diameter: np.ndarray,
    concentration: np.ndarray,
    thickness: np.ndarray,
    grid: RegularGrid,
    kernel_radius: float | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Concentration (fraction) and thickness (m) at the cell centres, as the paper plots them.

    Kernel means over the particles whose centre is within ``kernel_radius`` (m; default the
    largest particle diameter) of the cell centre, with the Wendland C2 kernel:

    - concentration = sum W N A / sum W A, with A = pi D^2/4 the disk area: the mean particle
      concentration N (a uniform lattice of N = 0.8 reads 0.8); 0 where no particle is in reach;
    - thickness = sum W h N A / sum W N A: the mean thickness of the ice (weighted by ice area);
      NaN where no particle is in reach.

    NaN particles are skipped. Returns two arrays of shape (ny, nx).
    """
    grid = _check_grid(grid)
    a = _particle_arrays(
        x=x, y=y, diameter=diameter, concentration=concentration, thickness=thickness
    )
    reach = _reach(kernel_radius, a["diameter"], grid)
    disk = (math.pi / 4.0) * a["diameter"] ** 2
    ice = a["concentration"] * disk
    s = _sums(a["x"], a["y"], np.column_stack([disk, ice, ice * a["thickness"]]), grid, reach)
    return _ratio(s[1], s[0], 0.0), _ratio(s[2], s[1], math.nan)


def velocity_field(
    x: np.ndarray,
    y: np.ndarray,
    u: np.ndarray,
    v: np.ndarray,
    mass: np.ndarray,
    grid: RegularGrid,
    kernel_radius: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Mass-weighted kernel means of the ice velocity (m s-1) at the cell centres.

    u = sum W m u_i / sum W m (and the same for v) over the particles within ``kernel_radius``
    (m) of the cell centre, Wendland C2 kernel; NaN where no particle is in reach. NaN particles
    are skipped. Returns two arrays of shape (ny, nx).
    """
    grid = _check_grid(grid)
    a = _particle_arrays(x=x, y=y, u=u, v=v, mass=mass)
    reach = _positive("kernel_radius", kernel_radius)
    m = a["mass"]
    s = _sums(a["x"], a["y"], np.column_stack([m, m * a["u"], m * a["v"]]), grid, reach)
    return _ratio(s[1], s[0], math.nan), _ratio(s[2], s[0], math.nan)


def velocity_divergence_shear(
    u: np.ndarray, v: np.ndarray, grid: RegularGrid
) -> tuple[np.ndarray, np.ndarray]:
    """Divergence and maximum shear (s-1) of a gridded velocity (m s-1), shape (ny, nx).

    div = du/dx + dv/dy and shear = sqrt((du/dx - dv/dy)^2 + (du/dy + dv/dx)^2) (SIMIP
    sidivvel, sishevel), with centred differences inside the grid and one-sided ones at its
    edges (``numpy.gradient``); NaN where the cell's or a neighbour's velocity is NaN, and
    everywhere when the grid has a single cell along x or y.
    """
    grid = _check_grid(grid)
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    if u.shape != grid.shape or v.shape != grid.shape:
        raise InputError(f"u, v: shapes {u.shape}, {v.shape}; expected {grid.shape} (ny, nx)")
    if grid.nx < 2 or grid.ny < 2:
        nan = np.full(grid.shape, math.nan)
        return nan, nan.copy()
    du_dy, du_dx = np.gradient(u, grid.dy, grid.dx)
    dv_dy, dv_dx = np.gradient(v, grid.dy, grid.dx)
    divergence = du_dx + dv_dy
    shear = np.hypot(du_dx - dv_dy, du_dy + dv_dx)
    no_ice = ~(np.isfinite(u) & np.isfinite(v))
    divergence[no_ice] = math.nan
    shear[no_ice] = math.nan
    return divergence, shear


def east_north_velocity(
    u: np.ndarray, v: np.ndarray, grid: RegularGrid, projection: Any
) -> tuple[np.ndarray, np.ndarray]:
    """Eastward and northward components (m s-1) of a gridded plane velocity (u, v), from the
    local east and north axes of ``projection`` (a ``MapProjection``) at the cell centres."""
    gx, gy = np.meshgrid(grid.x, grid.y)
    lon, lat = projection.to_lonlat(gx, gy)
    ex, ey, nx, ny = projection.east_north_axes(lon, lat)
    det = ex * ny - nx * ey  # (u, v) = east * e + north * n, solved for east and north
    return (u * ny - v * nx) / det, (v * ex - u * ey) / det


def cell_stress(
    position_i: np.ndarray, position_j: np.ndarray, force: np.ndarray, grid: RegularGrid
) -> np.ndarray:
    """Love-Weber stress (N m-1) of each cell, shape (ny, nx, 2, 2), tension positive.

    s_ab = (1/A) sum_c f_a l_b over the contacts c whose midpoint (x_i + x_j)/2 lies in the
    cell, with f the force on i from j (N), l = x_j - x_i the branch vector and A the cell
    area; symmetrised. Contacts with a midpoint outside the grid are left out.
    """
    grid = _check_grid(grid)
    pi = np.asarray(position_i, dtype=np.float64).reshape(-1, 2)
    pj = np.asarray(position_j, dtype=np.float64).reshape(-1, 2)
    f = np.asarray(force, dtype=np.float64).reshape(-1, 2)
    mid = 0.5 * (pi + pj)
    x_lo, _, y_lo, _ = grid.extent
    fi = np.floor((mid[:, 0] - x_lo) / grid.dx)
    fj = np.floor((mid[:, 1] - y_lo) / grid.dy)
    ok = (fi >= 0) & (fi < grid.nx) & (fj >= 0) & (fj < grid.ny) & np.isfinite(f).all(axis=1)
    moment = np.einsum("ka,kb->kab", f[ok], (pj - pi)[ok]) / grid.cell_area
    out = np.zeros((*grid.shape, 2, 2))
    np.add.at(out, (fj[ok].astype(int), fi[ok].astype(int)), moment)
    return 0.5 * (out + np.swapaxes(out, -1, -2))


def stress_invariants(stress: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Average normal stress (s11 + s22)/2 and maximum shear stress
    sqrt(((s11 - s22)/2)^2 + s12^2) of stress tensors (..., 2, 2) (SIMIP sistressave,
    sistressmax; N m-1)."""
    s11, s22, s12 = stress[..., 0, 0], stress[..., 1, 1], stress[..., 0, 1]
    return 0.5 * (s11 + s22), np.hypot(0.5 * (s11 - s22), s12)


def contact_stress_fields(model: Any, grid: RegularGrid) -> dict[str, np.ndarray]:
    """sistressave and sistressmax (N m-1) of a model's particle contacts on ``grid``; the
    contact forces are those of the time step (:func:`floedem.analysis.diagnostics.pair_forces`);
    wall contacts are not included."""
    from floedem.analysis.diagnostics import pair_forces

    i, j, f = pair_forces(model)
    position = model.state.position
    average, shear = stress_invariants(cell_stress(position[i], position[j], f, grid))
    return {"sistressave": average, "sistressmax": shear}


# ---------------------------------------------------------------------------------------------
# datasets


_REQUIRED = ("x", "y", "diameter", "concentration", "thickness")


def _ice_density(attrs: Mapping[str, Any]) -> float:
    text = attrs.get("parameters")
    if isinstance(text, str):
        try:
            return float(json.loads(text)["ice"]["ice_density"])
        except (ValueError, KeyError, TypeError):
            pass
    return ICE_DENSITY


def _snapshot_names(source: Any, what: str, hint: str = "") -> list[str]:
    """The particle variables to read from ``source``; InputError naming those it lacks."""
    missing = [name for name in _REQUIRED if name not in source]
    if missing:
        raise InputError(
            f"grid_snapshot: the {what} lacks {', '.join(missing)}; it needs the particle "
            f"variables {', '.join(_REQUIRED)}{hint}"
        )
    return [*_REQUIRED, *(n for n in ("u", "v", "mass") if n in source)]


def _as_snapshot(source: Any) -> tuple[dict[str, np.ndarray], dict[str, Any], Any]:
    """Particle arrays (name -> array, with a leading time axis or not), attrs, time coord."""
    import xarray as xr  # here, as in grid_snapshot: a run's start-up does not load xarray

    if isinstance(source, xr.Dataset):
        names = _snapshot_names(source, "dataset", " (floedem NetCDF output)")
        for name in names:
            extra = [d for d in source[name].dims if d not in ("time", "particle")]
            if extra:
                raise InputError(
                    f"{name}: dimensions {source[name].dims}; expected (time, particle) or "
                    f"(particle,)"
                )
        has_time = "time" in source[names[0]].dims
        order = ("time", "particle") if has_time else ("particle",)
        arrays = {n: source[n].transpose(*order).values.astype(np.float64) for n in names}
        time = source["time"] if "time" in source.coords or "time" in source else None
        return arrays, dict(source.attrs), time
    if hasattr(source, "position") and hasattr(source, "diameter"):  # a ParticleState
        return source.output_fields(), {}, None
    if isinstance(source, Mapping):
        names = _snapshot_names(source, "snapshot")
        arrays = {n: np.asarray(source[n], dtype=np.float64) for n in names}
        return arrays, {}, source.get("time")
    raise InputError(
        f"grid_snapshot: {type(source).__name__}; expected an xarray.Dataset of floedem output, "
        f"a mapping of particle arrays or a ParticleState"
    )


def _grid_one(
    arrays: dict[str, np.ndarray], grid: RegularGrid, reach: float, rho: float, projection
):
    x, y, d = arrays["x"], arrays["y"], arrays["diameter"]
    n, h = arrays["concentration"], arrays["thickness"]
    conc, thick = concentration_and_thickness(x, y, d, n, h, grid, kernel_radius=reach)
    area = ice_area_fraction(x, y, d, n, grid)
    volume = ice_volume_per_area(x, y, d, n, h, grid)
    fields = {
        "siconc": area,
        "sithick": _ratio(volume, area, math.nan),
        "sivol": volume,
        "concentration": conc,
        "thickness": thick,
    }
    if "u" in arrays and "v" in arrays:
        mass = arrays.get("mass")
        if mass is None:
            mass = rho * h * n * (math.pi / 4.0) * d**2
        u, v = velocity_field(x, y, arrays["u"], arrays["v"], mass, grid, kernel_radius=reach)
        fields["u"], fields["v"] = u, v
        if projection is not None:
            fields["siu"], fields["siv"] = east_north_velocity(u, v, grid, projection)
        fields["sidivvel"], fields["sishevel"] = velocity_divergence_shear(u, v, grid)
    return fields


def grid_snapshot(
    ds_or_snapshot: xr.Dataset | Mapping[str, Any] | Any,
    grid: RegularGrid,
    kernel_radius: float | None = None,
    projection: Any = None,
) -> xr.Dataset:
    """Particle output on a regular grid, as an xarray Dataset with CF attributes.

    Args:
        ds_or_snapshot: floedem output (an ``xarray.Dataset`` with x, y, diameter,
            concentration, thickness and optionally u, v, mass over (time, particle) or over
            (particle,) for one time), a mapping of such particle arrays, or a ParticleState.
        grid: the grid.
        kernel_radius: radius (m) of the interpolation kernel; default the largest particle
            diameter in the input (over all times, so every time uses the same kernel).
        projection: the model's ``MapProjection``; with it, the eastward and northward
            velocities siu, siv are made too.

    Returns:
        A Dataset with siconc, sithick, sivol, concentration, thickness and, when the input
        has velocities, u, v, sidivvel, sishevel (and siu, siv with a projection), on dims
        (y, x), or (time, y, x) when the input has a time dimension; coordinates x and y
        (m, cell centres). See the module docstring for what each field means.
    """
    import xarray as xr

    grid = _check_grid(grid)
    arrays, attrs, time = _as_snapshot(ds_or_snapshot)
    reach = _reach(kernel_radius, arrays["diameter"].ravel(), grid)
    rho = _ice_density(attrs)
    has_time = arrays["x"].ndim == 2
    if has_time:
        frames = [
            _grid_one({k: v[t] for k, v in arrays.items()}, grid, reach, rho, projection)
            for t in range(arrays["x"].shape[0])
        ]
        names = list(frames[0]) if frames else list(GRID_VARIABLES)
        data = {
            name: (
                ("time", "y", "x"),
                np.stack([f[name] for f in frames]) if frames else np.zeros((0, *grid.shape)),
                GRID_VARIABLES[name],
            )
            for name in names
        }
    else:
        for name, a in arrays.items():
            if a.ndim != 1:
                raise InputError(
                    f"{name}: shape {a.shape}; expected (time, particle) or (particle,)"
                )
        fields = _grid_one(arrays, grid, reach, rho, projection)
        data = {name: (("y", "x"), value, GRID_VARIABLES[name]) for name, value in fields.items()}
    coords: dict[str, Any] = {
        "x": ("x", grid.x, {"units": "m", "long_name": "cell centre, x coordinate",
                            "standard_name": "projection_x_coordinate", "axis": "X"}),
        "y": ("y", grid.y, {"units": "m", "long_name": "cell centre, y coordinate",
                            "standard_name": "projection_y_coordinate", "axis": "Y"}),
    }  # fmt: skip
    if time is not None:
        if isinstance(time, xr.DataArray):
            if has_time:
                coords["time"] = ("time", time.values, dict(time.attrs))
            elif time.ndim == 0:
                coords["time"] = ((), time.values, dict(time.attrs))
        elif np.ndim(time) == 0 and not has_time:
            coords["time"] = ((), float(time), {"units": "s"})
    out = xr.Dataset(data, coords=coords)
    out.attrs = {
        "Conventions": "CF-1.10",
        "title": "floedem particles on a regular grid",
        "grid_spacing_x": grid.dx,
        "grid_spacing_y": grid.dy,
        "kernel": "Wendland C2, W(q) = (1-q)^4 (1+4q), q = r / kernel_radius < 1",
        "kernel_radius": reach,
        "disk_sample_points": SAMPLE_POINTS,
    }
    for key in ("source", "floedem_version", "parameters", "scenario", *ORIGIN_ATTRIBUTES):
        if key in attrs:
            out.attrs[key] = attrs[key]
    return out

"""Neighbour search: Verlet lists built from a cell list, or by direct O(N^2) search. Units: m.

Each particle keeps a row of *partners*: every particle whose surface lies within ``skin`` of its
own, i.e. |r_ij| < (D_i + D_j)/2 + skin. The list stays valid until some particle has moved more
than skin/2 since it was built (diameters only shrink, which never creates a contact). Rows are
full (a pair appears in both particles' rows) so that the force loop is a race-free gather, and
each row is sorted by partner index so that the cell list and the direct search give identical
rows, hence bitwise identical forces.

The same row holds the tangential spring of each contact (its history), carried over from the
old list to the new one at every rebuild. Walls have rows of their own: nearby segments and
segment ends (vertices), with their springs.

The paper (Sec. 2.4) searched directly, believing a grid cannot cope with particles of changing
size; a cell list whose cells are at least the largest diameter plus the skin can, since
diameters only shrink. The direct search stays as ``method="direct"``, the test oracle.
"""

from __future__ import annotations

import enum
import math

import numba
import numpy as np

from floedem._jit import kernel, parallel_kernel

MAX_CELLS_PER_PARTICLE = 4
"""Cell grids are coarsened so that they hold at most this many cells per particle."""


class Search(enum.IntEnum):
    """Neighbour search: the cell list (O(N)) or the paper's direct search (O(N^2))."""

    CELLS = 0
    DIRECT = 1


SEARCH_CELLS = int(Search.CELLS)
SEARCH_DIRECT = int(Search.DIRECT)

LIST_NAMES = ("partners", "counts", "springs", "wall_features", "wall_counts", "wall_springs")
"""The arrays of ``Contacts.lists``, in the order the kernels take them."""


@kernel
def cell_grid(position, diameter, active, skin):
    """Origin, cell size and shape of a grid over the active particles (cells >= D_max + skin)."""
    n = len(diameter)
    x_min = math.inf
    y_min = math.inf
    x_max = -math.inf
    y_max = -math.inf
    d_max = 0.0
    count = 0
    for i in range(n):
        if active[i]:
            count += 1
            x_min = min(x_min, position[i, 0])
            x_max = max(x_max, position[i, 0])
            y_min = min(y_min, position[i, 1])
            y_max = max(y_max, position[i, 1])
            d_max = max(d_max, diameter[i])
    if count == 0:
        return 0.0, 0.0, 1.0, 1, 1
    size = d_max + skin
    nx = int((x_max - x_min) / size) + 1
    ny = int((y_max - y_min) / size) + 1
    limit = MAX_CELLS_PER_PARTICLE * count + 16
    while nx * ny > limit:
        size *= 1.5
        nx = int((x_max - x_min) / size) + 1
        ny = int((y_max - y_min) / size) + 1
    return x_min, y_min, size, nx, ny


@kernel
def sort_into_cells(position, active, x0, y0, size, nx, ny):
    """Counting sort of active particles by cell: (cell_start, cell_members), stable in index."""
    n = len(active)
    cell_of = np.empty(n, dtype=np.int32)
    start = np.zeros(nx * ny + 1, dtype=np.int32)
    for i in range(n):
        if active[i]:
            cx = min(int((position[i, 0] - x0) / size), nx - 1)
            cy = min(int((position[i, 1] - y0) / size), ny - 1)
            c = cy * nx + cx
            cell_of[i] = c
            start[c + 1] += 1
        else:
            cell_of[i] = -1
    for c in range(nx * ny):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    members = np.empty(start[-1], dtype=np.int32)
    for i in range(n):
        c = cell_of[i]
        if c >= 0:
            members[fill[c]] = i
            fill[c] += 1
    return start, members


@kernel
def _sort_row(row, count):
    """Insertion sort of the first ``count`` entries (rows are short)."""
    for a in range(1, count):
        value = row[a]
        b = a - 1
        while b >= 0 and row[b] > value:
            row[b + 1] = row[b]
            b -= 1
        row[b + 1] = value


@kernel
def _within_reach(position, diameter, i, j, skin):
    dx = position[j, 0] - position[i, 0]
    dy = position[j, 1] - position[i, 1]
    reach = 0.5 * (diameter[i] + diameter[j]) + skin
    return dx * dx + dy * dy < reach * reach


@parallel_kernel
def partners_by_cells(position, diameter, active, skin, partners, counts):
    """Fill each active particle's partner row from a cell list; return the longest row length."""
    n = len(diameter)
    x0, y0, size, nx, ny = cell_grid(position, diameter, active, skin)
    start, members = sort_into_cells(position, active, x0, y0, size, nx, ny)
    capacity = partners.shape[1]
    longest = 0
    for i in numba.prange(n):
        found = 0
        if active[i]:
            cx = min(int((position[i, 0] - x0) / size), nx - 1)
            cy = min(int((position[i, 1] - y0) / size), ny - 1)
            for gy in range(max(cy - 1, 0), min(cy + 2, ny)):
                for gx in range(max(cx - 1, 0), min(cx + 2, nx)):
                    c = gy * nx + gx
                    for p in range(start[c], start[c + 1]):
                        j = members[p]
                        if j != i and _within_reach(position, diameter, i, j, skin):
                            if found < capacity:
                                partners[i, found] = j
                            found += 1
        counts[i] = min(found, capacity)
        _sort_row(partners[i], counts[i])
        partners[i, counts[i] :] = -1  # the same row whatever the scratch held before
        longest = max(longest, found)
    return longest


@parallel_kernel
def partners_by_direct_search(position, diameter, active, skin, partners, counts):
    """Fill partner rows by testing every pair, O(N^2) (the paper's method, Sec. 2.4)."""
    n = len(diameter)
    capacity = partners.shape[1]
    longest = 0
    for i in numba.prange(n):
        found = 0
        if active[i]:
            for j in range(n):
                if j != i and active[j] and _within_reach(position, diameter, i, j, skin):
                    if found < capacity:
                        partners[i, found] = j
                    found += 1
        counts[i] = min(found, capacity)
        partners[i, counts[i] :] = -1
        longest = max(longest, found)
    return longest


@kernel
def point_segment_distance(px, py, x0, y0, x1, y1):
    """Distance from (px, py) to the segment, and the segment parameter t of the closest point."""
    tx = x1 - x0
    ty = y1 - y0
    t = ((px - x0) * tx + (py - y0) * ty) / (tx * tx + ty * ty)
    t = min(max(t, 0.0), 1.0)
    dx = px - (x0 + t * tx)
    dy = py - (y0 + t * ty)
    return math.sqrt(dx * dx + dy * dy), t


WALL_CELLS_PER_FEATURE = 4
"""Wall bin grids are coarsened so that they hold at most this many cells per wall feature."""

BIN_MARGIN = 1.0 + 1e-9
"""Relative slack on the binning distance, so that round-off never leaves a feature out."""


@kernel
def wall_reach(diameter, active, skin):
    """Largest reach max(D)/2 + skin of an active particle (m); 0 if none is active."""
    d_max = -1.0
    for i in range(len(diameter)):
        if active[i]:
            d_max = max(d_max, diameter[i])
    if d_max < 0.0:
        return 0.0
    return 0.5 * d_max + skin


@kernel
def wall_bin_grid(segments, reach):
    """Origin, cell size and shape of a grid over the walls' box grown by ``reach``."""
    x_min = math.inf
    y_min = math.inf
    x_max = -math.inf
    y_max = -math.inf
    for s in range(len(segments)):
        x_min = min(x_min, segments[s, 0], segments[s, 2])
        x_max = max(x_max, segments[s, 0], segments[s, 2])
        y_min = min(y_min, segments[s, 1], segments[s, 3])
        y_max = max(y_max, segments[s, 1], segments[s, 3])
    x_min -= reach
    y_min -= reach
    x_max += reach
    y_max += reach
    size = max(2.0 * reach, 1e-9 * max(x_max - x_min, y_max - y_min))
    nx = int((x_max - x_min) / size) + 1
    ny = int((y_max - y_min) / size) + 1
    limit = WALL_CELLS_PER_FEATURE * 2 * len(segments) + 16
    while nx * ny > limit:
        size *= 1.5
        nx = int((x_max - x_min) / size) + 1
        ny = int((y_max - y_min) / size) + 1
    return x_min, y_min, size, nx, ny


@kernel
def _feature_bin_pass(segments, vertices, reach, x0, y0, size, nx, ny, start, members, fill):
    """Visit every (cell, feature) pair whose feature may lie within ``reach`` of the cell.

    A feature (segment s, or vertex v as n_seg + v) is listed in a cell if its distance to the
    cell centre is below reach + half the cell diagonal: every point of the cell closer than
    ``reach`` to the feature passes this test. With ``fill`` None the pairs are counted into
    ``start[c + 1]``; otherwise they are written to ``members`` at ``fill[c]``. Features are
    visited in index order, so each cell's list is sorted.
    """
    n_seg = len(segments)
    grow = (reach + 0.5 * math.sqrt(2.0) * size) * BIN_MARGIN
    for f in range(n_seg + len(vertices)):
        if f < n_seg:
            ax, ay, bx, by = segments[f, 0], segments[f, 1], segments[f, 2], segments[f, 3]
        else:
            ax = bx = vertices[f - n_seg, 0]
            ay = by = vertices[f - n_seg, 1]
        gx0 = max(int((min(ax, bx) - grow - x0) / size), 0)
        gx1 = min(int((max(ax, bx) + grow - x0) / size), nx - 1)
        gy0 = max(int((min(ay, by) - grow - y0) / size), 0)
        gy1 = min(int((max(ay, by) + grow - y0) / size), ny - 1)
        for gy in range(gy0, gy1 + 1):
            cy = y0 + (gy + 0.5) * size
            for gx in range(gx0, gx1 + 1):
                cx = x0 + (gx + 0.5) * size
                if f < n_seg:
                    d, _ = point_segment_distance(cx, cy, ax, ay, bx, by)
                else:
                    d = math.sqrt((cx - ax) ** 2 + (cy - ay) ** 2)
                if d < grow:
                    c = gy * nx + gx
                    if fill is None:
                        start[c + 1] += 1
                    else:
                        members[fill[c]] = f
                        fill[c] += 1


@kernel
def bin_wall_features(segments, vertices, reach, x0, y0, size, nx, ny):
    """Per-cell lists of the wall features within reach: (cell_start, cell_members)."""
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    members = np.zeros(0, dtype=np.int64)
    _feature_bin_pass(segments, vertices, reach, x0, y0, size, nx, ny, start, members, None)
    for c in range(nx * ny):
        start[c + 1] += start[c]
    members = np.empty(start[-1], dtype=np.int64)
    fill = start[:-1].copy()
    _feature_bin_pass(segments, vertices, reach, x0, y0, size, nx, ny, start, members, fill)
    return start, members


@kernel
def _wall_feature_hit(position, i, reach, segments, vertices, f):
    """True if wall feature f (segment, or vertex n_seg + v) is closer than reach to particle i."""
    n_seg = len(segments)
    px = position[i, 0]
    py = position[i, 1]
    if f < n_seg:
        d, _ = point_segment_distance(
            px, py, segments[f, 0], segments[f, 1], segments[f, 2], segments[f, 3]
        )
        return d < reach
    dx = vertices[f - n_seg, 0] - px
    dy = vertices[f - n_seg, 1] - py
    return dx * dx + dy * dy < reach * reach


@parallel_kernel
def wall_features_by_direct_search(
    position, diameter, active, skin, segments, vertices, features, counts
):
    """Fill wall rows by testing every segment and vertex, O(N x walls) (the test oracle)."""
    n = len(diameter)
    n_features = len(segments) + len(vertices)
    capacity = features.shape[1]
    longest = 0
    for i in numba.prange(n):
        found = 0
        if active[i]:
            reach = 0.5 * diameter[i] + skin
            for f in range(n_features):
                if _wall_feature_hit(position, i, reach, segments, vertices, f):
                    if found < capacity:
                        features[i, found] = f
                    found += 1
        counts[i] = min(found, capacity)
        longest = max(longest, found)
    return longest


@parallel_kernel
def wall_features_by_bins(
    position,
    diameter,
    active,
    skin,
    segments,
    vertices,
    x0,
    y0,
    size,
    nx,
    ny,
    start,
    members,
    features,
    counts,
):
    """Fill wall rows testing only the features binned in each particle's cell."""
    n = len(diameter)
    capacity = features.shape[1]
    longest = 0
    for i in numba.prange(n):
        found = 0
        if active[i]:
            reach = 0.5 * diameter[i] + skin
            gx = (position[i, 0] - x0) / size
            gy = (position[i, 1] - y0) / size
            if 0.0 <= gx < nx and 0.0 <= gy < ny:  # outside, nothing is within reach
                c = min(int(gy), ny - 1) * nx + min(int(gx), nx - 1)
                for p in range(start[c], start[c + 1]):
                    f = members[p]
                    if _wall_feature_hit(position, i, reach, segments, vertices, f):
                        if found < capacity:
                            features[i, found] = f
                        found += 1
        counts[i] = min(found, capacity)
        longest = max(longest, found)
    return longest


@kernel
def wall_features_near(position, diameter, active, skin, segments, vertices, features, counts):
    """Fill each particle's row of wall features (segments, then vertices) within reach.

    The features are binned in a uniform grid over the walls (cells of about twice the largest
    reach, each listing the features that may be within reach of some point of it), so each
    particle tests only the features of its own cell: O(N + walls), not O(N x walls). The rows
    equal those of :func:`wall_features_by_direct_search`, in the same order.
    """
    if len(segments) == 0:
        for i in range(len(counts)):
            counts[i] = 0
        return 0
    reach = wall_reach(diameter, active, skin)
    x0, y0, size, nx, ny = wall_bin_grid(segments, reach)
    start, members = bin_wall_features(segments, vertices, reach, x0, y0, size, nx, ny)
    return wall_features_by_bins(
        position,
        diameter,
        active,
        skin,
        segments,
        vertices,
        x0,
        y0,
        size,
        nx,
        ny,
        start,
        members,
        features,
        counts,
    )


@parallel_kernel
def carry_springs(old_rows, old_counts, springs, new_rows, new_counts):
    """Move each contact's tangential spring from its old slot to its slot in the new row.

    In place: ``springs`` holds the old rows' springs on entry and the new rows' on return
    (0 for a partner that is new), so no second spring array is needed.
    """
    width = springs.shape[1]
    for i in numba.prange(len(new_counts)):
        count = np.int64(new_counts[i])
        moved = np.zeros(count)
        for a in range(count):
            j = np.int64(new_rows[i, a])
            for b in range(np.int64(old_counts[i])):
                if np.int64(old_rows[i, b]) == j:
                    moved[a] = springs[i, b]
                    break
        for a in range(width):
            springs[i, a] = moved[a] if a < count else 0.0


@parallel_kernel
def index_pairs(partners, counts, pair_ids, starts):
    """Number every pair of the rows once, from its lower index; returns how many there are.

    ``pair_ids[i, a]`` becomes the number of the pair (i, partners[i, a]) in both particles'
    rows, so that a quantity of the pair computed once (by the lower index) is found by both;
    -1 where the partner's row lacks i (rows built by this module are symmetric). ``starts``
    (n,) is scratch (integers of at least 4 bytes). The numbers follow the rows' order, so they
    do not depend on the thread count.
    """
    n = len(counts)
    for i in numba.prange(n):
        me = np.int64(i)
        upper = 0
        for a in range(counts[i]):
            if np.int64(partners[i, a]) > me:
                upper += 1
        starts[i] = upper
    total = 0
    for i in range(n):
        upper = starts[i]
        starts[i] = total
        total += upper
    for i in numba.prange(n):
        me = np.int64(i)
        p = starts[i]
        for a in range(counts[i]):
            if np.int64(partners[i, a]) > me:
                pair_ids[i, a] = p
                p += 1
    for i in numba.prange(n):
        me = np.int64(i)
        for a in range(counts[i]):
            j = np.int64(partners[i, a])
            if j > me:
                continue
            found = -1
            for b in range(counts[j]):
                if np.int64(partners[j, b]) == me:
                    found = pair_ids[j, b]
                    break
            pair_ids[i, a] = found
    return total


@kernel
def rebuild_lists(
    method,
    position,
    diameter,
    active,
    skin,
    segments,
    vertices,
    lists,
    scratch,
    reference,
):
    """Rebuild partner and wall rows in place, carrying springs over.

    ``lists`` is the tuple (partners, counts, springs, wall_features, wall_counts,
    wall_springs), ``scratch`` the rows under construction (partners, counts, wall_features,
    wall_counts). Returns (done, longest partner row, longest wall row); on overflow nothing is
    changed and done is False, so that the caller can grow the rows and try again.
    """
    partners, counts, springs, features, wall_counts, wall_springs = lists
    s_partners, s_counts, s_features, s_wall_counts = scratch
    if method == SEARCH_DIRECT:
        longest = partners_by_direct_search(position, diameter, active, skin, s_partners, s_counts)
    else:
        longest = partners_by_cells(position, diameter, active, skin, s_partners, s_counts)
    longest_wall = wall_features_near(
        position, diameter, active, skin, segments, vertices, s_features, s_wall_counts
    )
    if longest > partners.shape[1] or longest_wall > features.shape[1]:
        return False, longest, longest_wall
    carry_springs(partners, counts, springs, s_partners, s_counts)
    carry_springs(features, wall_counts, wall_springs, s_features, s_wall_counts)
    partners[:] = s_partners
    counts[:] = s_counts
    features[:] = s_features
    wall_counts[:] = s_wall_counts
    reference[:] = position
    return True, longest, longest_wall


INDEX_DTYPE = np.int32
"""Integer type of partner and wall-feature indices and row lengths (4 bytes: half the memory
traffic of 8-byte indices in the force loop)."""

DEFAULT_CAPACITY = 8
"""Initial partner slots per particle; grown automatically when a row overflows."""

DEFAULT_WALL_CAPACITY = 3

PAIR_VALUE_NAMES = ("force_x", "force_y", "tangential_force", "plastic_overlap", "spring")
"""What the step stores per pair of the rows (``ContactLists.pair_values``): the contact force
on the pair's lower index (N), the tangential force (N), the plastic overlap (m) and the
tangential spring (m), written by ``integrate.pair_forces``; all zero for a pair that does not
touch."""

PAIR_HEADROOM = 0.25
"""Spare fraction of the pair buffer when it grows, so that it seldom grows again."""


class ContactLists:
    """Partner rows, wall rows and their tangential springs, with scratch space for rebuilds.

    Attributes:
        skin: extra reach of the lists beyond contact (m).
        method: "cells" (default) or "direct" (the paper's O(N^2) search).
        rebuilds: number of rebuilds so far.
    """

    def __init__(
        self,
        n: int,
        skin: float,
        method: str = "cells",
        capacity: int = DEFAULT_CAPACITY,
        wall_capacity: int = DEFAULT_WALL_CAPACITY,
    ) -> None:
        if method not in ("cells", "direct"):
            raise ValueError(f"neighbour search method: {method!r}; allowed 'cells', 'direct'")
        if not (skin > 0 and math.isfinite(skin)):
            raise ValueError(f"neighbour skin: {skin!r}; must be a finite length > 0 m")
        self.n = n
        self.skin = float(skin)
        self.method = method
        self.rebuilds = 0
        self.reference = np.zeros((n, 2))
        self._allocate(capacity, wall_capacity)

    @property
    def method_code(self) -> int:
        return SEARCH_DIRECT if self.method == "direct" else SEARCH_CELLS

    def _allocate(self, capacity: int, wall_capacity: int) -> None:
        def rows(c: int) -> tuple:
            return np.full((self.n, c), -1, dtype=INDEX_DTYPE), np.zeros(self.n, dtype=INDEX_DTYPE)

        partners, counts = rows(capacity)
        features, wall_counts = rows(wall_capacity)
        springs = np.zeros((self.n, capacity))
        wall_springs = np.zeros((self.n, wall_capacity))
        self.lists = (partners, counts, springs, features, wall_counts, wall_springs)
        self.scratch = rows(capacity) + rows(wall_capacity)
        self.pair_values = np.zeros((0, len(PAIR_VALUE_NAMES)))

    @property
    def pair_ids(self) -> np.ndarray:
        """The number of each row entry's pair (:func:`index_pairs`). Kept in the rebuild's
        scratch rows, which are free between rebuilds (no memory of its own); a rebuild
        overwrites it, and whatever rebuilds numbers the pairs again (:meth:`index`, or the
        step after its own rebuilds)."""
        return self.scratch[0]

    def index(self) -> int:
        """Number the pairs of the current rows (:func:`index_pairs`), growing the pair buffer
        where they outgrew it; returns the number of pairs. Called before a batch that computes
        each pair once (so the buffer exists only where that is used); the step numbers them
        itself after each of its rebuilds and reports when the buffer is too small."""
        total = int(index_pairs(self.lists[0], self.lists[1], self.scratch[0], self.scratch[1]))
        if total > len(self.pair_values):
            size = total + int(PAIR_HEADROOM * total) + 1
            self.pair_values = np.zeros((size, len(PAIR_VALUE_NAMES)))
        return total

    @property
    def pairs(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(pair_ids, pair_values, scratch) in the order the step takes them."""
        return self.scratch[0], self.pair_values, self.scratch[1]

    def restore(
        self,
        partners: np.ndarray,
        counts: np.ndarray,
        springs: np.ndarray,
        wall_features: np.ndarray,
        wall_counts: np.ndarray,
        wall_springs: np.ndarray,
    ) -> None:
        """Replace the rows by stored ones (a checkpoint's), with fresh scratch space."""
        self._allocate(partners.shape[1], wall_features.shape[1])
        for target, source in zip(
            self.lists,
            (partners, counts, springs, wall_features, wall_counts, wall_springs),
            strict=True,
        ):
            np.copyto(target, source, casting="same_kind")

    def grow(self, capacity: int, wall_capacity: int) -> None:
        """Enlarge the rows (keeping contents) to hold at least the given lengths."""
        old = self.lists
        capacity = max(capacity, old[0].shape[1])
        wall_capacity = max(wall_capacity, old[3].shape[1])
        self._allocate(capacity, wall_capacity)
        for new, prev in ((self.lists[:3], old[:3]), (self.lists[3:], old[3:])):
            width = prev[0].shape[1]
            new[0][:, :width] = prev[0]
            new[1][:] = prev[1]
            new[2][:, :width] = prev[2]

    @property
    def partners(self) -> np.ndarray:
        return self.lists[0]

    @property
    def counts(self) -> np.ndarray:
        return self.lists[1]

    @property
    def springs(self) -> np.ndarray:
        return self.lists[2]

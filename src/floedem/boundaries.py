"""Walls (channel banks, booms, boxes, coastlines) and open boundaries. Units: m.

Walls are line segments. They act on particles with the same contact law as particles do
(a wall is a particle of infinite mass). A particle touches a segment where its closest point
lies strictly inside the segment, and touches a *vertex* (a segment end) otherwise; vertices shared
by several segments are stored once, so a particle at a convex corner feels one contact, not two.

Open boundaries are segments with an outward side: a particle whose centre crosses to the outer
side of one (within the segment's extent) leaves the model, and its mass is counted as having left.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from floedem.errors import InputError

VERTEX_MERGE_TOLERANCE = 1e-9
"""Segment ends closer than this fraction of the walls' extent are one vertex."""

MAX_SEGMENTS_PER_VERTEX = 4
"""Most segments that may meet at one vertex."""


def _as_points(points: Sequence[Sequence[float]] | np.ndarray, owner: str) -> np.ndarray:
    pts = np.asarray(points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise InputError(f"{owner}: points must be a list of (x, y) pairs, got shape {pts.shape}")
    if not np.isfinite(pts).all():
        raise InputError(f"{owner}: points contain NaN or infinite coordinates")
    return pts


@dataclass
class Walls:
    """A set of wall segments, stored as an (s, 4) array of (x0, y0, x1, y1) in metres."""

    segments: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))

    def __post_init__(self) -> None:
        seg = np.asarray(self.segments, dtype=np.float64).reshape(-1, 4)
        if not np.isfinite(seg).all():
            raise InputError("walls: segment coordinates contain NaN or infinite values")
        length = np.hypot(seg[:, 2] - seg[:, 0], seg[:, 3] - seg[:, 1])
        if (length <= 0).any():
            i = int(np.argmin(length))
            raise InputError(f"walls: segment {i} has zero length; its two ends must differ")
        self.segments = np.ascontiguousarray(seg)

    def add_polyline(self, points: Sequence[Sequence[float]] | np.ndarray) -> Walls:
        """Add the segments joining consecutive ``points`` (an open line: a bank, a boom)."""
        pts = _as_points(points, "polyline")
        if len(pts) < 2:
            raise InputError("polyline: needs at least 2 points")
        new = np.hstack([pts[:-1], pts[1:]])
        self.segments = np.vstack([self.segments, new])
        self.__post_init__()
        return self

    def add_polygon(self, points: Sequence[Sequence[float]] | np.ndarray) -> Walls:
        """Add a closed polygon (a box, an island); the last point joins back to the first.

        A repeated closing point is accepted; fewer than 3 distinct corners is an error.
        """
        pts = _as_points(points, "polygon")
        if len(pts) > 1 and np.allclose(pts[0], pts[-1]):
            pts = pts[:-1]
        if len(pts) < 3:
            raise InputError(f"polygon: needs at least 3 distinct corners, got {len(pts)}")
        return self.add_polyline(np.vstack([pts, pts[:1]]))

    @classmethod
    def box(cls, x_min: float, y_min: float, x_max: float, y_max: float) -> Walls:
        """Four walls enclosing the rectangle [x_min, x_max] x [y_min, y_max]."""
        if not (x_max > x_min and y_max > y_min):
            raise InputError(
                f"box: need x_max > x_min and y_max > y_min, got x in [{x_min}, {x_max}], "
                f"y in [{y_min}, {y_max}]"
            )
        return cls().add_polygon([(x_min, y_min), (x_max, y_min), (x_max, y_max), (x_min, y_max)])

    @property
    def count(self) -> int:
        """Number of segments."""
        return len(self.segments)

    def vertices(self) -> np.ndarray:
        """Distinct segment ends and the segments that end there, shape (v, 2 + MAX).

        Columns: x, y, then the indices of up to MAX_SEGMENTS_PER_VERTEX segments meeting at
        the vertex (as floats, -1 where there are fewer). A particle whose centre projects
        strictly inside one of those segments touches the segment, not the vertex.
        """
        width = 2 + MAX_SEGMENTS_PER_VERTEX
        if self.count == 0:
            return np.zeros((0, width))
        ends = np.vstack([self.segments[:, :2], self.segments[:, 2:]])
        owner = np.concatenate([np.arange(self.count), np.arange(self.count)])
        scale = max(float(np.ptp(ends)), 1.0)
        keys = np.round(ends / (scale * VERTEX_MERGE_TOLERANCE)).astype(np.int64)
        _, first, which = np.unique(keys, axis=0, return_index=True, return_inverse=True)
        order = np.argsort(first)
        rank = np.empty_like(order)
        rank[order] = np.arange(len(order))
        out = np.full((len(first), width), -1.0)
        out[:, :2] = ends[first[order]]
        filled = np.zeros(len(first), dtype=np.int64)
        for end, v in enumerate(rank[which.ravel()]):
            if filled[v] == MAX_SEGMENTS_PER_VERTEX:
                raise InputError(
                    f"walls: more than {MAX_SEGMENTS_PER_VERTEX} segments meet at "
                    f"({out[v, 0]:.6g}, {out[v, 1]:.6g})"
                )
            out[v, 2 + filled[v]] = owner[end]
            filled[v] += 1
        return np.ascontiguousarray(out)

    def enclosed_faces(self) -> list:
        """The regions the walls close off, as shapely polygons (m): the faces of the noded
        segments, so that rings that touch or cross still close (a box, an island ring)."""
        import shapely

        if self.count == 0:
            return []
        lines = shapely.unary_union(shapely.linestrings(self.segments.reshape(-1, 2, 2)))
        return list(shapely.get_parts(shapely.polygonize(shapely.get_parts(lines))))

    def regions_of(self, points: np.ndarray) -> tuple[list, np.ndarray]:
        """The enclosed faces and, per face and for the outside of them all (last row), which
        ``points`` (k, 2) lie there: a (faces + 1, k) boolean array."""
        import shapely

        faces = self.enclosed_faces()
        pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
        inside = np.array(
            [shapely.contains_xy(face, pts[:, 0], pts[:, 1]) for face in faces]
        ).reshape(len(faces), len(pts))
        return faces, np.vstack([inside, ~inside.any(axis=0)])

    def islands(self, ice: np.ndarray):
        """Land the walls draw without a coastline: the faces holding none of the ``ice``
        positions (k, 2) that lie in the sea, the region (face or outside) holding most of
        them: islands drawn as rings of walls. A shapely MultiPolygon (m), empty if none."""
        from shapely.geometry import MultiPolygon, Polygon

        faces, regions = self.regions_of(ice)
        if not faces or not regions.any():
            return MultiPolygon()
        sea = int(np.argmax(regions.sum(axis=1)))
        rim = None if sea == len(faces) else Polygon(faces[sea].exterior)  # the sea's outer ring
        land = [
            face for k, face in enumerate(faces)
            if k != sea and not regions[k].any()
            and (rim is None or rim.contains(face.representative_point()))
        ]  # fmt: skip
        return MultiPolygon(land)


@dataclass(frozen=True)
class OpenBoundary:
    """A segment from ``start`` to ``end`` through which particles leave towards ``outward``."""

    start: tuple[float, float]
    end: tuple[float, float]
    outward: tuple[float, float]

    def __post_init__(self) -> None:
        values = np.array([*self.start, *self.end, *self.outward], dtype=float)
        if values.shape != (6,) or not np.isfinite(values).all():
            raise InputError("open boundary: start, end and outward must be finite (x, y) pairs")
        if np.hypot(*np.subtract(self.end, self.start)) <= 0:
            raise InputError("open boundary: start and end must differ")
        if np.hypot(*self.outward) <= 0:
            raise InputError("open boundary: outward must be a non-zero vector")

    def as_row(self) -> np.ndarray:
        """(x0, y0, x1, y1, nx, ny) with a unit outward normal perpendicular to the segment."""
        tx, ty = np.subtract(self.end, self.start)
        length = np.hypot(tx, ty)
        nx, ny = -ty / length, tx / length
        if nx * self.outward[0] + ny * self.outward[1] < 0:
            nx, ny = -nx, -ny
        return np.array([*self.start, *self.end, nx, ny], dtype=np.float64)


def open_boundary_table(boundaries: Sequence[OpenBoundary]) -> np.ndarray:
    """The (b, 6) array the compiled step reads."""
    if not boundaries:
        return np.zeros((0, 6))
    return np.ascontiguousarray(np.vstack([b.as_row() for b in boundaries]))

"""Planar distances to object footprints (paper §III: ℓ^λ_τ holds "within the proximity
of the associated object"; §V: within r_visit = 0.75 m of an instance).

An object is near when the robot is within r_visit of its *footprint*, not of its centre:
a 2 m bed is visited from beside it. The same function serves the ground-truth judge
(true footprints), the mission monitor and the planner (estimated footprints). Pure numpy;
lengths in metres.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

Points = npt.NDArray[np.float64]


def polygon_distances(points_xy_m: Points, polygon: Sequence[tuple[float, float]]) -> Points:
    """Distance [m] from each point (N, 2) to a polygon (0 inside it).

    ``polygon`` is a sequence of vertices (any orientation, not closed); with one vertex
    it is a point, with two a segment. Returns (N,)."""
    pts = np.asarray(points_xy_m, dtype=np.float64).reshape(-1, 2)
    poly = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    if poly.shape[0] == 0:
        return np.full(pts.shape[0], np.inf)
    x, y = pts[:, 0:1], pts[:, 1:2]
    a = poly
    b = np.roll(poly, -1, axis=0) if poly.shape[0] > 1 else poly
    ax, ay = a[:, 0][None, :], a[:, 1][None, :]
    dx, dy = (b[:, 0] - a[:, 0])[None, :], (b[:, 1] - a[:, 1])[None, :]
    seg2 = dx * dx + dy * dy
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(seg2 > 1e-18, ((x - ax) * dx + (y - ay) * dy) / seg2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    dist: Points = np.hypot(ax + t * dx - x, ay + t * dy - y).min(axis=1)
    if poly.shape[0] >= 3:
        dist[_inside(pts, poly)] = 0.0
    return dist


def nearest_outline_points(points_xy_m: Points, polygon: Sequence[tuple[float, float]]) -> Points:
    """The point [m] of the polygon's outline (with one vertex a point, with two a segment)
    nearest to each point (N, 2): the feet of :func:`polygon_distances`'s projections.
    Returns (N, 2); a point inside gets its nearest outline point too."""
    pts = np.asarray(points_xy_m, dtype=np.float64).reshape(-1, 2)
    a = np.asarray(polygon, dtype=np.float64).reshape(-1, 2)
    b = np.roll(a, -1, axis=0) if a.shape[0] > 1 else a
    d = b - a  # (K, 2)
    seg2 = (d * d).sum(axis=1)  # (K,)
    rel = pts[:, None, :] - a[None, :, :]  # (N, K, 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(seg2 > 1e-18, (rel * d[None]).sum(axis=2) / seg2, 0.0)
    t = np.clip(t, 0.0, 1.0)
    foot = a[None] + t[..., None] * d[None]  # (N, K, 2)
    gap = np.hypot(foot[..., 0] - pts[:, None, 0], foot[..., 1] - pts[:, None, 1])
    nearest: Points = foot[np.arange(pts.shape[0]), np.argmin(gap, axis=1)]
    return nearest


def _inside(pts: Points, poly: Points) -> npt.NDArray[np.bool_]:
    """Even-odd rule, vectorised over points."""
    x, y = pts[:, 0:1], pts[:, 1:2]
    xa, ya = poly[:, 0][None, :], poly[:, 1][None, :]
    nxt = np.roll(poly, -1, axis=0)
    xb, yb = nxt[:, 0][None, :], nxt[:, 1][None, :]
    crosses = (ya > y) != (yb > y)
    with np.errstate(invalid="ignore", divide="ignore"):
        x_at = xa + (y - ya) * (xb - xa) / (yb - ya)
    hit = crosses & (x < x_at)
    inside: npt.NDArray[np.bool_] = (hit.sum(axis=1) % 2) == 1
    return inside


def convex_hull(points: Sequence[tuple[float, float]]) -> tuple[tuple[float, float], ...]:
    """The convex hull (counter-clockwise, Andrew's monotone chain) of planar points;
    fewer than three distinct points come back as they are (a point or a segment)."""
    pts = sorted(set((float(x), float(y)) for x, y in points))
    if len(pts) <= 2:
        return tuple(pts)

    def cross(o: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, float]] = []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    upper: list[tuple[float, float]] = []
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return tuple(lower[:-1] + upper[:-1])

"""Whether the robot could walk up to an object on its own map without a detour (pure;
beyond the paper, whose ℓ^λ_τ is "within r_visit" by distance alone).

The benchmark's judge counts a robot near an object only with no wall between them
(``common/world/sight.py``, on the house's true walls): a robot 0.27 m from a desk through
the wall of the next room has not visited it. A robot measuring by distance alone credits
it: in dev house_06 the robot dwelt behind the wall a desk stands against and credited
the desk (a false accept with a right estimate); in dev house_10 it passed a wall-mounted
television in the next room and credited it. The robot has no walls, only its occupancy
grid, where a wall and the object itself are both occupied cells, and a footprint
estimated from the faces seen may lie inside the object (a desk's back edge, its front
hidden by a chair), so a straight line of sight to the estimate is no test. The test here
is the walk: the shortest 4-connected path from the robot through cells not occupied
(unknown ones count as open) to an open cell next to the estimated footprint (``NEAR_M``)
is at most ``DETOUR_FACTOR`` times its distance to the footprint plus ``DETOUR_M``. Around a
chair or along a desk that is a few steps; through a wall, the way to the door.

A wall can be thinner than the reach of those end cells (``NEAR_M`` and half a cell,
7.5 cm; dev house_10: a television on a 5 cm wall between a bathroom and the living room
it faces, the bathroom's cells 4 cm from it). When the
object carries the places the camera saw it from (``ObjectNode.seen_from_xy_m``), a walk
ends only on a side it was seen from: at an open cell e whose direction from the nearest
footprint point p is within ``SIDE_MAX_DEG`` of the direction from p to one of those
camera positions. Lengths in metres.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from common.grid.occupancy import OCCUPIED, cell_of
from common.msgs import GridInfo
from common.polygon import nearest_outline_points, polygon_distances

#: Open cells this close [m] (centre within NEAR_M + half a cell) to the estimated
#: footprint are where a walk up to it ends: not the far side of a 0.1 m wall the object
#: stands against ...
NEAR_M = 0.05
#: ... unless no open cell is that close (an estimate inside the object, its surroundings
#: occupied): then those within this [m].
NEAR_FALLBACK_M = 0.3
#: A walk ends on a side of the object seen from a camera within this angle [deg] (a bed
#: seen from its foot counts its long sides, not a back turned to the camera).
SIDE_MAX_DEG = 105.0
#: A walk up may be this much longer than the distance ...
DETOUR_FACTOR = 1.5
#: ... plus this [m].
DETOUR_M = 1.0


def walks_up(
    cells: npt.NDArray[np.int8],
    info: GridInfo,
    xy_m: tuple[float, float],
    footprint: Sequence[tuple[float, float]],
    seen_from: Sequence[tuple[float, float]] = (),
) -> bool:
    """Whether the robot at ``xy_m`` [m] could walk up to ``footprint`` [m] (a point when
    it has one vertex) on the mapped ``cells`` (int8, ``OCCUPIED`` blocks) within
    DETOUR_FACTOR times its distance to it plus DETOUR_M, on a side ``seen_from`` those
    camera positions [m] when given (module docstring): a search from the robot,
    4-connected, that stops at the first end of a walk it reaches."""
    fp = tuple((float(x), float(y)) for x, y in footprint)
    if not fp:
        raise ValueError("a footprint needs at least one point")
    res = info.resolution_m
    d_fp = float(polygon_distances(np.array([xy_m]), fp)[0])
    budget = DETOUR_FACTOR * d_fp + DETOUR_M
    row, col = cell_of(info, *xy_m)
    reach = math.ceil(budget / res) + 1
    r0, r1 = max(0, row - reach), min(info.rows, row + reach + 1)
    c0, c1 = max(0, col - reach), min(info.cols, col + reach + 1)
    if not (r0 <= row < r1 and c0 <= col < c1):
        return False
    open_ = cells[r0:r1, c0:c1] != OCCUPIED
    ends = _walk_ends(open_, info, r0, c0, fp, tuple(seen_from))
    reached = np.zeros(open_.shape, dtype=bool)
    reached[row - r0, col - c0] = True
    for _step in range(math.ceil(budget / res) + 1):
        if (reached & ends).any():
            return True
        grown = reached.copy()
        grown[1:] |= reached[:-1]
        grown[:-1] |= reached[1:]
        grown[:, 1:] |= reached[:, :-1]
        grown[:, :-1] |= reached[:, 1:]
        grown &= open_
        if np.array_equal(grown, reached):
            return False
        reached = grown
    return bool((reached & ends).any())


def _walk_ends(
    open_: npt.NDArray[np.bool_],
    info: GridInfo,
    r0: int,
    c0: int,
    footprint: tuple[tuple[float, float], ...],
    seen_from: tuple[tuple[float, float], ...] = (),
) -> npt.NDArray[np.bool_]:
    """The open cells of the window (origin cell ``r0``, ``c0``) where a walk up to the
    footprint ends (NEAR_M, else NEAR_FALLBACK_M; on a side ``seen_from`` when given),
    measured only near the footprint."""
    res = info.resolution_m
    xs = [p[0] for p in footprint]
    ys = [p[1] for p in footprint]
    a0 = max(0, math.floor((min(xs) - NEAR_FALLBACK_M - info.origin_x_m) / res) - c0)
    a1 = min(open_.shape[1], math.ceil((max(xs) + NEAR_FALLBACK_M - info.origin_x_m) / res) - c0)
    b0 = max(0, math.floor((min(ys) - NEAR_FALLBACK_M - info.origin_y_m) / res) - r0)
    b1 = min(open_.shape[0], math.ceil((max(ys) + NEAR_FALLBACK_M - info.origin_y_m) / res) - r0)
    ends = np.zeros(open_.shape, dtype=bool)
    if b1 <= b0 or a1 <= a0:
        return ends
    rr, cc = np.mgrid[b0:b1, a0:a1]
    centres = np.stack(
        [
            info.origin_x_m + (cc.ravel() + c0 + 0.5) * res,
            info.origin_y_m + (rr.ravel() + r0 + 0.5) * res,
        ],
        axis=1,
    )
    d_fp = polygon_distances(centres, footprint).reshape(rr.shape)
    local = open_[b0:b1, a0:a1]
    if seen_from:
        side = _on_seen_side(centres, footprint, seen_from).reshape(rr.shape)
        local = local & (side | (d_fp <= 0.0))  # the estimate's own cells: any side
    near = local & (d_fp <= NEAR_M + 0.5 * res)
    if not near.any():
        near = local & (d_fp <= NEAR_FALLBACK_M)
    ends[b0:b1, a0:a1] = near
    return ends


def _on_seen_side(
    points: npt.NDArray[np.float64],
    footprint: tuple[tuple[float, float], ...],
    cameras: tuple[tuple[float, float], ...],
) -> npt.NDArray[np.bool_]:
    """For each point (N, 2): whether its direction from the nearest point of the
    footprint's outline is within SIDE_MAX_DEG of the direction from there to a camera
    (a point on the outline: yes)."""
    nearest = nearest_outline_points(points, footprint)
    out = points - nearest  # (N, 2)
    length = np.hypot(out[:, 0], out[:, 1])
    ok: npt.NDArray[np.bool_] = length < 1e-9
    cos_max = math.cos(math.radians(SIDE_MAX_DEG))
    for cx, cy in cameras:
        to_cam = np.stack([cx - nearest[:, 0], cy - nearest[:, 1]], axis=1)
        norm = np.hypot(to_cam[:, 0], to_cam[:, 1]) * length
        with np.errstate(invalid="ignore", divide="ignore"):
            cos = np.where(norm > 1e-12, (out * to_cam).sum(axis=1) / norm, 1.0)
        ok |= cos >= cos_max
    return ok

"""The route to the chosen waypoint (paper §IV-D: the robot travels the shortest free path
in M_k; forbidden objects are obstacles for the path).

A route never enters unknown cells, inflated-occupied cells (closer than the robot radius
to an occupied cell) or forbidden circles, with one exception: the robot may *start*
inside the inflation margin or a forbidden circle (it got there by control error, or the
object was found after it entered), and the route then first leaves by the shortest
straight segment to the nearest allowed cell.

Planning is coarse-to-fine: a Dijkstra on the coarse graph (:mod:`common.grid.geodesic`)
finds the corridor, a Dijkstra at full resolution inside the corridor (widened, then the
whole component, if the corridor was too tight) gives the path, and line-of-sight
simplification keeps only the turning points. A coarse "unreachable" is exact (the coarse
graph over-approximates every fine component), so an unreachable goal is reported with
its reason, never silently replaced.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.sparse.csgraph import dijkstra

from common.grid.geodesic import CoarseGraph, grid_graph
from common.grid.inflation import Circle, rasterise_circles
from common.grid.occupancy import FREE, OCCUPIED
from common.msgs import GridInfo

BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]

#: A step of a route onto a cell outside its preferred cells (the inflation of a squeeze
#: instead of the full one) costs this many times its length: a route takes the squeeze
#: where it must, and no more than a few cells of it (``plan_route``).
SQUEEZE_COST = 20.0


@dataclass(frozen=True)
class Route:
    """A path (N, 2) [m] from the start to the goal (snapped to the nearest allowed
    cell when the goal itself is not allowed) and its length [m]."""

    path_xy_m: FloatArray
    length_m: float
    goal_xy_m: tuple[float, float]


@dataclass(frozen=True)
class Unreachable:
    """No route: ``reason`` says why (start stuck, goal not allowed, not connected)."""

    reason: str


def allowed_mask(nav: BoolArray, info: GridInfo, forbidden: Sequence[Circle]) -> BoolArray:
    """Navigable cells outside every forbidden circle."""
    if not forbidden:
        return nav
    return np.asarray(nav & ~rasterise_circles(info, forbidden), dtype=bool)


def _cell(info: GridInfo, xy: tuple[float, float]) -> tuple[int, int]:
    return (
        math.floor((xy[1] - info.origin_y_m) / info.resolution_m),
        math.floor((xy[0] - info.origin_x_m) / info.resolution_m),
    )


def _centre(info: GridInfo, r: int, c: int) -> tuple[float, float]:
    res = info.resolution_m
    return (info.origin_x_m + (c + 0.5) * res, info.origin_y_m + (r + 0.5) * res)


def nearest_cell(
    mask: BoolArray,
    info: GridInfo,
    xy: tuple[float, float],
    radius_m: float,
    cells: npt.NDArray[np.int8] | None = None,
) -> tuple[int, int] | None:
    """The ``mask`` cell whose centre is nearest to ``xy`` within ``radius_m``; with the
    wire grid ``cells``, the nearest from which ``xy`` is not behind an obstacle
    (:func:`behind_obstacle`): a goal beyond a wall is not snapped to the wall's other
    side, where the robot would stand and never see it."""
    r, c = _cell(info, xy)
    rows, cols = mask.shape
    if 0 <= r < rows and 0 <= c < cols and mask[r, c]:
        return r, c
    reach = math.ceil(radius_m / info.resolution_m) + 1
    r0, r1 = max(0, r - reach), min(rows, r + reach + 1)
    c0, c1 = max(0, c - reach), min(cols, c + reach + 1)
    if r1 <= r0 or c1 <= c0:
        return None
    rr, cc = np.nonzero(mask[r0:r1, c0:c1])
    if rr.size == 0:
        return None
    res = info.resolution_m
    cx = info.origin_x_m + (cc + c0 + 0.5) * res
    cy = info.origin_y_m + (rr + r0 + 0.5) * res
    d2 = (cx - xy[0]) ** 2 + (cy - xy[1]) ** 2
    if cells is None:
        k = int(np.argmin(d2))
        if d2[k] > radius_m * radius_m:
            return None
        return int(rr[k] + r0), int(cc[k] + c0)
    goal = np.array(xy, dtype=np.float64)
    for k in np.argsort(d2, kind="stable"):
        if d2[k] > radius_m * radius_m:
            return None
        if not behind_obstacle(cells, info, np.array([cx[k], cy[k]]), goal):
            return int(rr[k] + r0), int(cc[k] + c0)
    return None


def _segment_cells(
    info: GridInfo, a: FloatArray, b: FloatArray
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """(rows, cols) of the samples of the segment a-b [m], every quarter cell, in order from
    a (may lie beyond the grid)."""
    res = info.resolution_m
    n = max(2, math.ceil(float(np.hypot(*(b - a))) / (0.25 * res)) + 1)
    t = np.linspace(0.0, 1.0, n)[:, None]
    pts = a[None, :] * (1 - t) + b[None, :] * t
    col = np.floor((pts[:, 0] - info.origin_x_m) / res).astype(np.intp)
    row = np.floor((pts[:, 1] - info.origin_y_m) / res).astype(np.intp)
    return row, col


def behind_obstacle(
    cells: npt.NDArray[np.int8], info: GridInfo, a: FloatArray, b: FloatArray
) -> bool:
    """Whether ``b`` lies behind an obstacle seen from ``a`` [m]: the segment a-b (sampled
    every quarter cell) passes an occupied cell and, after it, a free one (a wall with a
    mapped room beyond). A point inside the obstacle itself (an object's position on its
    mapped furniture: only occupied or unknown cells after the first occupied one) is not
    behind it. Samples beyond the grid count as unknown."""
    row, col = _segment_cells(info, a, b)
    rows, cols = cells.shape
    inside = (row >= 0) & (col >= 0) & (row < rows) & (col < cols)
    values = np.full(row.size, -1, dtype=np.int16)
    values[inside] = cells[row[inside], col[inside]]
    hits = np.flatnonzero(values == OCCUPIED)
    return bool(hits.size) and bool((values[hits[0] :] == FREE).any())


def segment_clear(mask: BoolArray, info: GridInfo, a: FloatArray, b: FloatArray) -> bool:
    """Whether every cell the segment a-b passes through is in ``mask`` (sampled every
    quarter cell)."""
    row, col = _segment_cells(info, a, b)
    rows, cols = mask.shape
    if row.min() < 0 or col.min() < 0 or row.max() >= rows or col.max() >= cols:
        return False
    return bool(mask[row, col].all())


def simplify(mask: BoolArray, info: GridInfo, pts: FloatArray) -> FloatArray:
    """Keep the turning points of a path: from each kept point, jump to the farthest
    later point in line of sight through ``mask``."""
    if pts.shape[0] <= 2:
        return pts
    keep = [0]
    i = 0
    n = pts.shape[0]
    while i < n - 1:
        j = i + 1
        # Exponential then binary search for the farthest visible point.
        step = 1
        while j + step < n and segment_clear(mask, info, pts[i], pts[j + step]):
            j += step
            step *= 2
        lo, hi = j, min(n - 1, j + step)
        while hi - lo > 1:
            mid = (lo + hi) // 2
            if segment_clear(mask, info, pts[i], pts[mid]):
                lo = mid
            else:
                hi = mid
        if hi != lo and segment_clear(mask, info, pts[i], pts[hi]):
            lo = hi
        keep.append(lo)
        i = lo
    return pts[keep]


def _fine_path(
    allowed: BoolArray,
    info: GridInfo,
    start: tuple[int, int],
    goal: tuple[int, int],
    preferred: BoolArray | None = None,
) -> list[tuple[int, int]] | None:
    """Exact 8-connected shortest path between two cells of ``allowed`` (cropped to the
    bounding box of the mask to keep the graph small); a step onto a cell outside
    ``preferred`` costs ``SQUEEZE_COST`` times its length."""
    rr, cc = np.nonzero(allowed)
    if rr.size == 0:
        return None
    r0, r1 = int(rr.min()), int(rr.max()) + 1
    c0, c1 = int(cc.min()), int(cc.max()) + 1
    sub = allowed[r0:r1, c0:c1]
    sub_info = GridInfo(
        resolution_m=info.resolution_m,
        origin_x_m=info.origin_x_m + c0 * info.resolution_m,
        origin_y_m=info.origin_y_m + r0 * info.resolution_m,
        rows=r1 - r0,
        cols=c1 - c0,
    )
    graph = grid_graph(sub.astype(np.int32), sub_info)
    s = int(graph.node_of[start[0] - r0, start[1] - c0])
    g = int(graph.node_of[goal[0] - r0, goal[1] - c0])
    if s < 0 or g < 0:
        return None
    csr = graph.csr
    if preferred is not None:
        outside = ~preferred[r0:r1, c0:c1][graph.rc[:, 0], graph.rc[:, 1]]
        if outside.any():
            csr = csr.copy()
            csr.data = np.where(outside[csr.indices], SQUEEZE_COST * csr.data, csr.data)
    dist, pred = dijkstra(csr, directed=True, indices=s, return_predecessors=True)
    if not np.isfinite(dist[g]):
        return None
    chain = [g]
    while chain[-1] != s:
        chain.append(int(pred[chain[-1]]))
    chain.reverse()
    return [(int(graph.rc[n, 0]) + r0, int(graph.rc[n, 1]) + c0) for n in chain]


def plan_route(
    allowed: BoolArray,
    info: GridInfo,
    coarse: CoarseGraph,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    escape_m: float,
    goal_snap_m: float,
    wire_cells: npt.NDArray[np.int8] | None = None,
    preferred: BoolArray | None = None,
) -> Route | Unreachable:
    """A route on ``allowed`` (navigable minus forbidden), with ``coarse`` its coarse
    graph. The start may lie up to ``escape_m`` outside ``allowed``; the goal is snapped
    to the nearest allowed cell of the start's component within ``goal_snap_m`` (with
    the wire grid ``wire_cells``: one from which the goal is not behind an obstacle, see
    :func:`nearest_cell`). With ``preferred`` cells (the full inflation, when ``allowed``
    is that of a squeeze, ``GridParams.squeeze_m``) the route leaves them only where it
    must: each step outside them costs ``SQUEEZE_COST`` times its length."""
    start_cell = nearest_cell(allowed, info, start_xy, escape_m)
    if start_cell is None:
        return Unreachable(f"no navigable cell within {escape_m:.2f} m of the start")
    label = coarse.fine_label
    own = int(label[start_cell])
    goal_cell = nearest_cell(label == own, info, goal_xy, goal_snap_m, wire_cells)
    if goal_cell is None:
        if nearest_cell(allowed, info, goal_xy, goal_snap_m) is None:
            return Unreachable(f"no navigable cell within {goal_snap_m:.2f} m of the goal")
        behind = wire_cells is not None and nearest_cell(label == own, info, goal_xy, goal_snap_m)
        if behind:
            return Unreachable(
                "the goal is behind an obstacle from every cell of the start's component "
                f"within {goal_snap_m:.2f} m of it"
            )
        return Unreachable("the goal is not connected to the start through known free space")

    # Coarse corridor.
    graph = coarse.graph
    fac = max(1, round(graph.info.resolution_m / info.resolution_m))
    cs = int(graph.node_of[start_cell[0] // fac, start_cell[1] // fac])
    cg = int(graph.node_of[goal_cell[0] // fac, goal_cell[1] // fac])
    cells: list[tuple[int, int]] | None = None
    if cs >= 0 and cg >= 0:
        dist, pred = coarse.sssp(cs)
        if not np.isfinite(dist[cg]):
            return Unreachable("the goal is not connected to the start through known free space")
        chain = [cg]
        while chain[-1] != cs:
            chain.append(int(pred[chain[-1]]))
        corridor_c = np.zeros(graph.label.shape, dtype=bool)
        corridor_c[graph.rc[chain, 0], graph.rc[chain, 1]] = True
        component = label == own
        for widen in (2, 6):
            grown = ndimage.binary_dilation(corridor_c, iterations=widen)
            fine = grown.repeat(fac, axis=0).repeat(fac, axis=1)[: info.rows, : info.cols]
            cells = _fine_path(fine & component, info, start_cell, goal_cell, preferred)
            if cells is not None:
                break
        if cells is None:
            cells = _fine_path(component, info, start_cell, goal_cell, preferred)
    else:
        cells = _fine_path(label == own, info, start_cell, goal_cell, preferred)
    if cells is None:
        return Unreachable("the goal is not connected to the start through known free space")

    pts = np.array([_centre(info, r, c) for r, c in cells], dtype=np.float64)
    if pts.shape[0] == 1:
        pts = np.vstack([pts, pts])
    goal_in_cell = _cell(info, goal_xy) == goal_cell
    if goal_in_cell:
        pts[-1] = goal_xy
    if preferred is None:
        pts = simplify(allowed, info, pts)
    else:  # shortcuts across preferred cells, and through the squeeze the path takes
        straight = allowed & preferred
        straight[tuple(np.array(cells).T)] = True
        pts = simplify(straight, info, pts)
    if _cell(info, start_xy) == start_cell:
        pts[0] = start_xy
    else:
        pts = np.vstack([np.array([start_xy], dtype=np.float64), pts])
    length = float(np.hypot(*np.diff(pts, axis=0).T).sum()) if pts.shape[0] > 1 else 0.0
    return Route(
        path_xy_m=pts,
        length_m=length,
        goal_xy_m=(float(pts[-1, 0]), float(pts[-1, 1])),
    )

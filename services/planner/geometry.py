"""The planner's geodesic queries on M_k (paper §IV-D: d(w_i, w_j) is the length of the
shortest free path), built once per planning stage on :mod:`common.grid`.

Navigable space is the known free space outside the robot-radius inflation and outside
the forbidden discs; distances come from one Dijkstra pass from the robot on the coarse
graph of :mod:`common.grid.geodesic`, and the path to the chosen waypoint is read from
the same pass's predecessors.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.sparse.csgraph import dijkstra

from common.grid.geodesic import coarse_graph
from common.grid.inflation import navigable, rasterise_circles
from common.msgs import GridInfo
from common.settings import Settings
from services.planner.strategies.base import Circle

#: How far [m] the robot's own position may be snapped onto the navigable graph (it can
#: stand inside the inflation margin after a tight turn).
ROBOT_SNAP_M = 0.6
TARGET_SNAP_M = 0.3


class PlanningGeometry:
    """Geodesic distances and paths from the robot, for one planning stage."""

    def __init__(
        self,
        cells: npt.NDArray[np.int8],
        info: GridInfo,
        robot_xy_m: tuple[float, float],
        settings: Settings,
        forbidden: tuple[Circle, ...] = (),
    ) -> None:
        grid = settings.grid
        nav = navigable(cells, info.resolution_m, grid.robot_radius_m)
        if forbidden:
            nav &= ~rasterise_circles(info, forbidden)
        self.nav = nav
        self.info = info
        self.robot_xy_m = robot_xy_m
        self.graph = coarse_graph(nav, info, grid.geodesic_resolution_m)
        node = self.graph.nodes_near([robot_xy_m], ROBOT_SNAP_M)[0] if self.graph.n_nodes else -1
        self.robot_node = int(node)
        if self.robot_node >= 0:
            dist, pred = dijkstra(
                self.graph.csr, directed=True, indices=self.robot_node, return_predecessors=True
            )
            self._dist: npt.NDArray[np.float64] = np.asarray(dist, dtype=np.float64)
            self._pred: npt.NDArray[np.int32] = np.asarray(pred, dtype=np.int32)
        else:
            self._dist = np.full(self.graph.n_nodes, np.inf)
            self._pred = np.full(self.graph.n_nodes, -9999, dtype=np.int32)

    def _nodes(self, targets_xy_m: npt.NDArray[np.float64]) -> npt.NDArray[np.intp]:
        if self.graph.n_nodes == 0:
            return np.full(len(targets_xy_m), -1, dtype=np.intp)
        return self.graph.nodes_near(targets_xy_m, TARGET_SNAP_M)

    def robot_distances(self, targets_xy_m: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        nodes = self._nodes(np.asarray(targets_xy_m, dtype=np.float64).reshape(-1, 2))
        out = np.full(nodes.shape[0], np.inf)
        ok = nodes >= 0
        out[ok] = self._dist[nodes[ok]]
        return out

    def approach_point(self, x_m: float, y_m: float, within_m: float) -> tuple[float, float] | None:
        info = self.info
        res = info.resolution_m
        reach = math.ceil(within_m / res)
        col = math.floor((x_m - info.origin_x_m) / res)
        row = math.floor((y_m - info.origin_y_m) / res)
        r0, r1 = max(0, row - reach), min(info.rows, row + reach + 1)
        c0, c1 = max(0, col - reach), min(info.cols, col + reach + 1)
        if r1 <= r0 or c1 <= c0:
            return None
        rr, cc = np.nonzero(self.nav[r0:r1, c0:c1])
        if rr.size == 0:
            return None
        xs = info.origin_x_m + (cc + c0 + 0.5) * res
        ys = info.origin_y_m + (rr + r0 + 0.5) * res
        d = np.hypot(xs - x_m, ys - y_m)
        # Reachable spots only: the nearest one the robot can actually get to.
        reachable = np.isfinite(self.robot_distances(np.stack([xs, ys], axis=1)))
        d = np.where(reachable & (d <= within_m), d, np.inf)
        best = int(np.argmin(d))
        if not np.isfinite(d[best]):
            return None
        return (float(xs[best]), float(ys[best]))

    def path_to(self, x_m: float, y_m: float) -> npt.NDArray[np.float64] | None:
        """The path (N, 2) [m] from the robot to (x, y) through navigable space, or None
        when the point is not reachable."""
        node = int(self._nodes(np.array([[x_m, y_m]]))[0])
        if node < 0 or not np.isfinite(self._dist[node]):
            return None
        chain = [node]
        while chain[-1] != self.robot_node:
            prev = int(self._pred[chain[-1]])
            if prev < 0:
                return None
            chain.append(prev)
        chain.reverse()
        xy = self.graph.xy_of(np.array(chain))
        points = np.vstack([np.array(self.robot_xy_m)[None, :], xy[1:], [[x_m, y_m]]])
        return _simplify(points)


def _simplify(
    points: npt.NDArray[np.float64], tolerance_m: float = 0.05
) -> npt.NDArray[np.float64]:
    """Drop points that lie on the straight line between their neighbours."""
    if len(points) <= 2:
        return points
    keep = [0]
    for i in range(1, len(points) - 1):
        a, b, c = points[keep[-1]], points[i], points[i + 1]
        ab, ac = b - a, c - a
        cross = abs(ab[0] * ac[1] - ab[1] * ac[0]) / max(1e-9, float(np.hypot(*ac)))
        if cross > tolerance_m:
            keep.append(i)
    keep.append(len(points) - 1)
    return points[keep]

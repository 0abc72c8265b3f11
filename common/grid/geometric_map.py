"""The planner's view of the geometric layer M_k (paper §IV-A, §IV-C, §IV-D): navigable
space, frontiers, geodesic distances d(w_i, w_j) and routes, from a wire grid.

Build one :class:`GeometricMap` per planning cycle from the latest grid, then call
:func:`distance_step` (robot row + pairwise matrix for eq. 10) and :func:`plan_path`
(the route to the chosen waypoint). Distances are in metres, ``inf`` when unreachable
through known free space; see :mod:`common.grid.geodesic` for the approximation.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt

from common.grid.frontiers import FrontierCluster, extract_frontiers
from common.grid.geodesic import (
    CoarseGraph,
    coarse_graph,
    coarser_graph,
    components,
    distances_from_node,
    exact_pairwise,
    mask_components,
    voronoi_pairwise,
)
from common.grid.inflation import Circle, navigable
from common.grid.params import GridParams
from common.grid.paths import Route, Unreachable, allowed_mask, nearest_cell, plan_route
from common.msgs import GridInfo

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

#: Waypoints farther than this from any navigable cell are unreachable [m].
SNAP_M = 1.0
#: Sets of forbidden discs whose graphs one map keeps.
_AVOIDING_KEPT = 8


class GeometricMap:
    """Navigable space and its coarse graph for one grid (``cells`` int8 -1/0/100).

    Everything is computed lazily and cached: construct it freely.
    """

    def __init__(
        self,
        cells: npt.ArrayLike,
        info: GridInfo,
        params: GridParams | None = None,
        traversed: BoolArray | None = None,
    ) -> None:
        self.cells = np.asarray(cells, dtype=np.int8)
        if self.cells.shape != (info.rows, info.cols):
            raise ValueError(f"cells shape {self.cells.shape} != ({info.rows}, {info.cols})")
        if traversed is not None and traversed.shape != self.cells.shape:
            raise ValueError(f"traversed shape {traversed.shape} != {self.cells.shape}")
        self.info = info
        self.params = params or GridParams()
        #: Cells the robot has passed through (:class:`common.grid.trail.Trail`): navigable
        #: whatever the inflation says, the world being static.
        self.traversed = traversed
        self._avoiding: dict[tuple[Circle, ...], tuple[BoolArray, CoarseGraph]] = {}

    @cached_property
    def nav(self) -> BoolArray:
        """Free cells outside the robot-radius inflation of occupied cells, and the cells
        of the robot's trail (``traversed``)."""
        nav = navigable(self.cells, self.info.resolution_m, self.params.robot_radius_m)
        if self.traversed is not None:
            nav |= self.traversed
        return nav

    @cached_property
    def labels(self) -> npt.NDArray[np.int32]:
        """4-connected components of the navigable space (0: not navigable)."""
        return components(self.nav)[0]

    @cached_property
    def coarse(self) -> CoarseGraph:
        return coarse_graph(
            self.nav, self.info, self.params.geodesic_resolution_m, fine_label=self.labels
        )

    @cached_property
    def pairwise_coarse(self) -> CoarseGraph:
        """The coarser graph of the pairwise distances (the same one when the two
        resolutions agree)."""
        p = self.params
        factor = round(p.pairwise_resolution_m / self.info.resolution_m)
        if factor == self.coarse.factor:
            return self.coarse
        if factor == 2 * self.coarse.factor:
            return coarser_graph(self.coarse)
        return coarse_graph(self.nav, self.info, p.pairwise_resolution_m, fine_label=self.labels)

    @property
    def escape_m(self) -> float:
        """How far outside navigable space a start may lie [m]: the inflation margin and
        a little more."""
        return self.params.robot_radius_m + 0.3

    def component_at(self, xy_m: tuple[float, float]) -> int:
        """Label of the navigable component at (or, within ``escape_m``, next to) the
        point; 0 if none."""
        cell = nearest_cell(self.nav, self.info, xy_m, self.escape_m)
        return 0 if cell is None else int(self.labels[cell])

    def reachable(self, robot_xy_m: tuple[float, float]) -> BoolArray:
        """Navigable cells of the robot's component."""
        lab = self.component_at(robot_xy_m)
        if lab == 0:
            return np.zeros_like(self.nav)
        return np.asarray(self.labels == lab, dtype=bool)

    def frontiers(
        self,
        robot_xy_m: tuple[float, float] | None = None,
        squeezed: GeometricMap | None = None,
    ) -> list[FrontierCluster]:
        """Frontier pieces; with the robot position, waypoints are snapped to cells the
        robot can reach, else to navigable cells it reaches through a squeeze on
        ``squeezed`` (the same grid inflated by ``GridParams.squeezed``: a squeeze is a
        way through, never a place to go, such as a slot between a cupboard and a wall);
        pieces with none are dropped."""
        if robot_xy_m is None:
            return extract_frontiers(self.cells, self.info, self.params)
        reach = self.reachable(robot_xy_m)
        robot = robot_xy_m

        def squeeze() -> BoolArray:
            assert squeezed is not None
            return squeezed.reachable(robot) & self.nav & ~reach

        return extract_frontiers(
            self.cells, self.info, self.params, reach, None if squeezed is None else squeeze
        )

    def nodes(self, xy_m: npt.ArrayLike, snap_m: float = SNAP_M) -> npt.NDArray[np.intp]:
        return self.coarse.nodes_for(xy_m, snap_m)

    def avoiding(self, forbidden_circles: Sequence[Circle]) -> tuple[BoolArray, CoarseGraph]:
        """The navigable space outside the forbidden discs and its coarse graph (made once
        per set of discs: the same discs are asked for at every stage)."""
        key = tuple((float(x), float(y), float(r)) for x, y, r in forbidden_circles)
        found = self._avoiding.get(key)
        if found is None:
            allowed = allowed_mask(self.nav, self.info, forbidden_circles)
            found = (allowed, coarse_graph(allowed, self.info, self.params.geodesic_resolution_m))
            if len(self._avoiding) >= _AVOIDING_KEPT:
                self._avoiding.pop(next(iter(self._avoiding)))
            self._avoiding[key] = found
        return found


def _points(points_xy: npt.ArrayLike) -> FloatArray:
    return np.asarray(points_xy, dtype=np.float64).reshape(-1, 2)


def distances_from(
    gmap: GeometricMap, source_xy: tuple[float, float], targets_xy: npt.ArrayLike
) -> FloatArray:
    """Geodesic distances [m] from ``source_xy`` to each target (exact on the coarse
    graph; inf when unreachable). The source may lie in the inflation margin."""
    coarse = gmap.coarse
    src, src_comp = coarse.locate(np.array([source_xy]), gmap.escape_m)
    targets = _points(targets_xy)
    nodes, comp = coarse.locate(targets, SNAP_M)
    d = np.full(nodes.shape[0], np.inf)
    if src[0] >= 0:
        dist = coarse.sssp(int(src[0]))[0]
        d[nodes >= 0] = dist[nodes[nodes >= 0]]
    # On the same node the graph says 0: the straight line is the better estimate.
    same = nodes == src[0]
    d[same] = np.hypot(*(targets[same] - np.asarray(source_xy, dtype=np.float64)).T)
    return mask_components(d, np.full(nodes.shape[0], src_comp[0]), comp)


def pairwise_distances(
    gmap: GeometricMap, points_xy: npt.ArrayLike, exact: bool = False
) -> FloatArray:
    """Symmetric (K, K) geodesic distances [m] between the points (inf: unreachable):
    the one-pass approximation of :mod:`common.grid.geodesic` on the graph at
    ``pairwise_resolution_m``, or with ``exact`` one Dijkstra per point on the graph at
    ``geodesic_resolution_m``."""
    coarse = gmap.coarse if exact else gmap.pairwise_coarse
    pts = _points(points_xy)
    nodes, comp = coarse.locate(pts, SNAP_M)
    graph = coarse.graph
    if exact:
        d = exact_pairwise(graph, nodes)
    else:
        p = gmap.params
        d = voronoi_pairwise(
            graph,
            nodes,
            seed_spacing_m=p.pairwise_seed_spacing_m,
            corner_spacing_m=p.pairwise_corner_spacing_m,
        )
    same = (nodes[:, None] == nodes[None, :]) & (nodes[:, None] >= 0)
    if np.count_nonzero(same) > nodes.shape[0]:
        # On the same node the graph says 0: the straight line is the better estimate.
        gap = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
        d = np.where(same, gap, d)
    out = mask_components(d, comp, comp)
    np.fill_diagonal(out, 0.0)
    # Pairs the coarser graph could not connect although they share a component (it
    # leaves out the blocks crossed by slivers): exact on the finer graph.
    lost = np.isinf(out) & (comp[:, None] == comp[None, :]) & (comp[:, None] > 0)
    if np.any(lost) and coarse is not gmap.coarse:
        fine_nodes, _ = gmap.coarse.locate(pts, SNAP_M)
        while np.any(lost):  # the rows that cover the most lost pairs first (usually one)
            i = int(np.argmax(lost.sum(axis=1)))
            row = distances_from_node(gmap.coarse.graph, int(fine_nodes[i]), fine_nodes)
            out[i, lost[i]] = row[lost[i]]
            out[lost[i], i] = row[lost[i]]
            lost[i, :] = False
            lost[:, i] = False
    return out


@dataclass(frozen=True)
class DistanceStep:
    """The distances eq. 10 needs: ``robot_row[j]`` = d(p_k, w_j) and
    ``pairwise[i, j]`` = d(w_i, w_j), in metres (inf: unreachable)."""

    robot_row: FloatArray
    pairwise: FloatArray


def distance_step(
    gmap: GeometricMap, robot_xy: tuple[float, float], points_xy: npt.ArrayLike
) -> DistanceStep:
    """The robot row (exact on the coarse graph) and the pairwise matrix (one pass)."""
    pts = _points(points_xy)
    return DistanceStep(
        robot_row=distances_from(gmap, robot_xy, pts), pairwise=pairwise_distances(gmap, pts)
    )


def plan_route_on(
    gmap: GeometricMap,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    forbidden_circles: Sequence[Circle] = (),
    preferred: BoolArray | None = None,
) -> Route | Unreachable:
    """The route from ``start_xy`` to ``goal_xy`` avoiding unknown, inflated-occupied and
    forbidden space (:mod:`common.grid.paths`), or why there is none; off the
    ``preferred`` cells only where it must (a squeeze, ``GridParams.squeeze_m``)."""
    if forbidden_circles:
        allowed, coarse = gmap.avoiding(forbidden_circles)
    else:
        allowed, coarse = gmap.nav, gmap.coarse
    start = (float(start_xy[0]), float(start_xy[1]))
    escape = gmap.escape_m
    for x_m, y_m, r_m in forbidden_circles:
        if (start[0] - x_m) ** 2 + (start[1] - y_m) ** 2 <= r_m * r_m:
            escape = max(escape, r_m + gmap.escape_m)
    return plan_route(
        allowed,
        gmap.info,
        coarse,
        start,
        (float(goal_xy[0]), float(goal_xy[1])),
        escape_m=escape,
        goal_snap_m=SNAP_M,
        wire_cells=gmap.cells,
        preferred=preferred,
    )


def plan_path(
    gmap: GeometricMap,
    start_xy: tuple[float, float],
    goal_xy: tuple[float, float],
    forbidden_circles: Sequence[Circle] = (),
) -> FloatArray | None:
    """The route as an (N, 2) array of metres, or ``None`` when the goal cannot be
    reached (:func:`plan_route_on` says why)."""
    route = plan_route_on(gmap, start_xy, goal_xy, forbidden_circles)
    return route.path_xy_m if isinstance(route, Route) else None

"""The planner's geodesic queries on M_k for one planning stage (paper §IV-D: d(w_i, w_j)
is the length of the shortest free path), a thin layer over
:class:`common.grid.geometric_map.GeometricMap`."""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from functools import cached_property

import numpy as np
import numpy.typing as npt

from common.grid.approach import walks_up
from common.grid.geometric_map import (
    GeometricMap,
    distance_step,
    distances_from,
    pairwise_distances,
    plan_route_on,
)
from common.grid.occupancy import cell_of
from common.grid.params import GridParams
from common.grid.paths import Route, allowed_mask
from common.msgs import GridInfo
from common.polygon import polygon_distances
from common.settings import Settings
from common.world.sight import Walls
from services.planner.strategies.base import Circle


class GeometryCache:
    """The geometric maps of the last planning stage, reused by the next one while the
    grid (cells and geometry) is the same: a map's navigable space, components, coarse
    graphs, single-source distances and forbidden-disc graphs are functions of the grid
    and its parameters alone (the robot dwelling, turning or stopped)."""

    def __init__(self) -> None:
        self._cells: npt.NDArray[np.int8] | None = None
        self._info: GridInfo | None = None
        self._traversed: npt.NDArray[np.bool_] | None = None
        self._maps: dict[GridParams, GeometricMap] = {}
        self.hits = 0

    def geometric_map(
        self,
        cells: npt.NDArray[np.int8],
        info: GridInfo,
        params: GridParams,
        traversed: npt.NDArray[np.bool_] | None = None,
    ) -> GeometricMap:
        if (
            self._cells is None
            or self._info != info
            or not np.array_equal(self._cells, cells)
            or not _same_mask(self._traversed, traversed)
        ):
            # A private copy: the planner's grid is updated in place by the next delta.
            self._cells = np.array(cells, dtype=np.int8, copy=True)
            self._info = info
            self._traversed = None if traversed is None else traversed.copy()
            self._maps = {}
        found = self._maps.get(params)
        if found is None:
            found = self._maps[params] = GeometricMap(self._cells, info, params, self._traversed)
        else:
            self.hits += 1
        return found


#: The order in which spots are looked for (:meth:`PlanningGeometry._candidates`).
_TIERS = (0, 1, 2, 3)
#: Spots tried for a walk-up (``common/grid/approach.py``), cheapest first, at most this
#: many, each at least _WALK_UP_APART_M [m] from those that failed (the spots of one side
#: of a wall are neighbours: a few tell whether that side will do).
_WALK_UP_TRIES = 16
_WALK_UP_APART_M = 0.25


def _same_mask(a: npt.NDArray[np.bool_] | None, b: npt.NDArray[np.bool_] | None) -> bool:
    if a is None or b is None:
        return a is b
    return a.shape == b.shape and bool(np.array_equal(a, b))


class PlanningGeometry:
    """Distances from the robot, approach spots and paths for one planning stage (one
    :class:`GeometricMap` per clearance, built once, or taken from ``cache`` when the grid
    has not changed since the stage before; paths avoid the forbidden discs they are
    given)."""

    def __init__(
        self,
        cells: npt.NDArray[np.int8],
        info: GridInfo,
        robot_xy_m: tuple[float, float],
        settings: Settings,
        cache: GeometryCache | None = None,
        walls: Walls | None = None,
        traversed: npt.NDArray[np.bool_] | None = None,
        walk_up: bool = False,
    ) -> None:
        radius = settings.grid.robot_radius_m
        #: The house's walls when known (an oracle strategy): a spot near an object
        #: must then have no wall between it and the object (:mod:`common.world.sight`).
        self.walls = walls
        #: Credit on a walk-up (``Settings.credit_walk_up``): a spot near a footprint is
        #: one the robot could walk up to it from (``common/grid/approach.py``) when
        #: there is such a spot.
        self.walk_up = walk_up and walls is None
        tight = settings.grid.model_copy(
            update={"robot_radius_m": radius + settings.planner.min_clearance_margin_m}
        )
        comfortable = settings.grid.model_copy(
            update={"robot_radius_m": radius + settings.planner.clearance_margin_m}
        )
        self._cache = cache
        #: The cells of the robot's trail (:mod:`common.grid.trail`), navigable in both maps.
        self.traversed = traversed
        #: Where the robot can go at all (reachability, spots, distances).
        self.gmap = (
            GeometricMap(cells, info, tight, traversed)
            if cache is None
            else cache.geometric_map(cells, info, tight, traversed)
        )
        self._comfortable_params = comfortable
        self._squeezed_params = settings.grid.squeezed()
        self.info = info
        self.robot_xy_m = robot_xy_m

    def robot_distances(self, targets_xy_m: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """d(p_k, w) [m] for each target; through a squeeze (``GridParams.squeeze_m``)
        where nothing else reaches it."""
        (d,) = self._through_squeeze(
            lambda gmap: (distances_from(gmap, self.robot_xy_m, targets_xy_m),)
        )
        return d

    def distance_step(
        self, points_xy_m: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(d(p_k, w_j), d(w_i, w_j)) [m], through a squeeze where nothing else reaches."""

        def steps(gmap: GeometricMap) -> tuple[npt.NDArray[np.float64], ...]:
            step = distance_step(gmap, self.robot_xy_m, points_xy_m)
            return step.robot_row, step.pairwise

        row, pairwise = self._through_squeeze(steps)
        return row, pairwise

    def distance_step_avoiding(
        self, points_xy_m: npt.NDArray[np.float64], forbidden: Sequence[Circle]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(d(p_k, w_j), d(w_i, w_j)) [m] on the free space outside the ``forbidden``
        discs, the lengths of the paths :meth:`path_to` takes with the same discs; both
        exact on the coarse graph (one Dijkstra per point: for the few spots of a tour);
        through a squeeze where nothing else reaches."""
        row, pairwise = self._through_squeeze(
            lambda gmap: self._exact_steps(gmap, points_xy_m, forbidden)
        )
        return row, pairwise

    def _through_squeeze(
        self, distances: Callable[[GeometricMap], tuple[npt.NDArray[np.float64], ...]]
    ) -> tuple[npt.NDArray[np.float64], ...]:
        """``distances`` on the robot's map, and where any is infinite, those of the
        squeezed map in its place (computed only then)."""
        direct = distances(self.gmap)
        if all(np.isfinite(d).all() for d in direct):
            return direct
        return tuple(
            np.where(np.isfinite(d), d, s)
            for d, s in zip(direct, distances(self.squeezed), strict=True)
        )

    def _exact_steps(
        self,
        base: GeometricMap,
        points_xy_m: npt.NDArray[np.float64],
        forbidden: Sequence[Circle],
    ) -> tuple[npt.NDArray[np.float64], ...]:
        gmap = _AvoidingMap(base, forbidden, self.robot_xy_m) if forbidden else base
        return (
            distances_from(gmap, self.robot_xy_m, points_xy_m),
            pairwise_distances(gmap, points_xy_m, exact=True),
        )

    def approach_point(self, x_m: float, y_m: float, within_m: float) -> tuple[float, float] | None:
        """The cell nearest to (x, y), within ``within_m``, that the robot can reach (one
        with the comfortable clearance if there is any in range)."""
        info = self.info
        res = info.resolution_m
        reach = math.ceil(within_m / res)
        col = math.floor((x_m - info.origin_x_m) / res)
        row = math.floor((y_m - info.origin_y_m) / res)
        r0, r1 = max(0, row - reach), min(info.rows, row + reach + 1)
        c0, c1 = max(0, col - reach), min(info.cols, col + reach + 1)
        if r1 <= r0 or c1 <= c0:
            return None
        for tier in _TIERS:
            rr, cc = self._candidates(r0, r1, c0, c1, tier)
            if rr.size == 0:
                continue
            xs = info.origin_x_m + (cc + c0 + 0.5) * res
            ys = info.origin_y_m + (rr + r0 + 0.5) * res
            if self.walls is not None:
                seen = self.walls.clear(np.stack([xs, ys], axis=1), (x_m, y_m))
                xs, ys = xs[seen], ys[seen]
                if xs.size == 0:
                    continue
            d = np.hypot(xs - x_m, ys - y_m)
            best = int(np.argmin(d))
            if d[best] <= within_m:
                return (float(xs[best]), float(ys[best]))
        return None

    def approach_footprint(
        self,
        footprint: Sequence[tuple[float, float]],
        within_m: float,
        seen_from: Sequence[tuple[float, float]] = (),
    ) -> tuple[float, float] | None:
        """A reachable cell within ``within_m`` of the footprint polygon [m]: close to the
        footprint and, among such, close to the robot (cost d_footprint + d_robot / 4),
        with the comfortable clearance if there is any in range; None if there is none."""
        info = self.info
        res = info.resolution_m
        pts = np.asarray(footprint, dtype=np.float64).reshape(-1, 2)
        c0 = max(0, math.floor((pts[:, 0].min() - within_m - info.origin_x_m) / res))
        c1 = min(info.cols, math.ceil((pts[:, 0].max() + within_m - info.origin_x_m) / res) + 1)
        r0 = max(0, math.floor((pts[:, 1].min() - within_m - info.origin_y_m) / res))
        r1 = min(info.rows, math.ceil((pts[:, 1].max() + within_m - info.origin_y_m) / res) + 1)
        if r1 <= r0 or c1 <= c0:
            return None
        # With credit on a walk-up, a spot it could walk up from in any tier first, then
        # any spot (the map may yet change; the monitor will not credit through a wall).
        for needs_walk in (True, False) if self.walk_up else (False,):
            for tier in _TIERS:
                rr, cc = self._candidates(r0, r1, c0, c1, tier)
                if rr.size == 0:
                    continue
                spot = self._nearest_in_range(
                    rr + r0, cc + c0, footprint, within_m, needs_walk, seen_from
                )
                if spot is not None:
                    return spot
        return None

    def _nearest_in_range(
        self,
        rows: npt.NDArray[np.intp],
        cols: npt.NDArray[np.intp],
        footprint: Sequence[tuple[float, float]],
        within_m: float,
        walk_up: bool = False,
        seen_from: Sequence[tuple[float, float]] = (),
    ) -> tuple[float, float] | None:
        info = self.info
        res = info.resolution_m
        xy = np.stack(
            [info.origin_x_m + (cols + 0.5) * res, info.origin_y_m + (rows + 0.5) * res], axis=1
        )
        d_fp = polygon_distances(xy, footprint)
        ok = d_fp <= within_m
        if self.walls is not None and ok.any():
            centre = np.asarray(footprint, dtype=np.float64).reshape(-1, 2).mean(axis=0)
            ok[ok] = self.walls.clear(xy[ok], (float(centre[0]), float(centre[1])))
        if not ok.any():
            return None
        xy, d_fp = xy[ok], d_fp[ok]
        d_robot = np.hypot(xy[:, 0] - self.robot_xy_m[0], xy[:, 1] - self.robot_xy_m[1])
        cost = d_fp + 0.25 * d_robot
        if not walk_up:
            best = int(np.argmin(cost))
            return (float(xy[best, 0]), float(xy[best, 1]))
        # The cheapest spot the robot could walk up from: tried by cost, skipping the
        # neighbours of spots that failed (the same side of the same wall).
        failed: list[tuple[float, float]] = []
        for best in np.argsort(cost, kind="stable"):
            spot = (float(xy[best, 0]), float(xy[best, 1]))
            if any(math.dist(spot, f) < _WALK_UP_APART_M for f in failed):
                continue
            if walks_up(self.gmap.cells, info, spot, footprint, seen_from):
                return spot
            failed.append(spot)
            if len(failed) >= _WALK_UP_TRIES:
                break
        return None

    def _candidates(
        self, r0: int, r1: int, c0: int, c1: int, tier: int
    ) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
        """Reachable cells of the window (rows, cols relative to it), by ``tier`` (spots
        are looked for in this order): 0, those with the comfortable clearance, where the
        base can stand without grazing what the map drew a few centimetres off; 1, any;
        then navigable cells reached only through a squeeze (``GridParams.squeeze_m``):
        2 with the comfortable clearance, 3 any. A squeeze is a way through, never a
        place to stand (a slot between a cupboard and a wall)."""
        if tier <= 1:
            window = self.reachable[r0:r1, c0:c1]
        else:
            window = self.reachable_squeezed[r0:r1, c0:c1] & self.gmap.nav[r0:r1, c0:c1]
        if tier in (0, 2):
            window = window & self.comfortable.nav[r0:r1, c0:c1]
        rr, cc = np.nonzero(window)
        return rr, cc

    def _navigable_at(self, xy_m: tuple[float, float]) -> bool:
        """Whether the cell at (x, y) is navigable at the robot's inflation."""
        row, col = cell_of(self.info, *xy_m)
        return (
            0 <= row < self.info.rows
            and 0 <= col < self.info.cols
            and bool(self.gmap.nav[row, col])
        )

    @cached_property
    def reachable(self) -> npt.NDArray[np.bool_]:
        """Navigable cells of the robot's component (computed once per stage)."""
        return self.gmap.reachable(self.robot_xy_m)

    @cached_property
    def reachable_squeezed(self) -> npt.NDArray[np.bool_]:
        """The robot's component under the inflation of a squeeze (asked for only when
        nothing is found without one)."""
        return self.squeezed.reachable(self.robot_xy_m)

    @cached_property
    def squeezed(self) -> GeometricMap:
        """The map inflated by ``robot_radius_m - squeeze_m`` (``GridParams.squeezed``)."""
        return self._map(self._squeezed_params)

    @cached_property
    def comfortable(self) -> GeometricMap:
        """The map inflated by the comfortable clearance (built on the first route)."""
        return self._map(self._comfortable_params)

    def _map(self, params: GridParams) -> GeometricMap:
        """The stage's grid with ``params``, from the cache when there is one."""
        if self._cache is not None:
            return self._cache.geometric_map(self.gmap.cells, self.info, params, self.traversed)
        return GeometricMap(self.gmap.cells, self.info, params, self.traversed)

    def path_to(
        self, x_m: float, y_m: float, forbidden: Sequence[Circle] = ()
    ) -> npt.NDArray[np.float64] | None:
        """The route (N, 2) [m] from the robot to (x, y) outside the ``forbidden`` discs,
        or None when unreachable: with the comfortable clearance when it reaches the goal
        itself (within one cell), else through the narrow passages the robot still fits,
        else through a squeeze (``GridParams.squeeze_m``) to a cell with the robot's
        inflation nearer the goal, else the robot's inflation's route to the nearest cell
        it reaches."""
        goal = (x_m, y_m)
        near = self.info.resolution_m
        route = plan_route_on(self.comfortable, self.robot_xy_m, goal, forbidden)
        if isinstance(route, Route) and math.dist(route.goal_xy_m, goal) <= near:
            return route.path_xy_m
        route = plan_route_on(self.gmap, self.robot_xy_m, goal, forbidden)
        if isinstance(route, Route) and math.dist(route.goal_xy_m, goal) <= near:
            return route.path_xy_m
        # Through a squeeze, keeping the robot's full inflation everywhere else.
        squeezed = plan_route_on(
            self.squeezed, self.robot_xy_m, goal, forbidden, preferred=self.gmap.nav
        )
        if (
            isinstance(squeezed, Route)
            and self._navigable_at(squeezed.goal_xy_m)  # a way through, not a place to go
            and (
                not isinstance(route, Route)
                or math.dist(squeezed.goal_xy_m, goal) < math.dist(route.goal_xy_m, goal) - near
            )
        ):
            return squeezed.path_xy_m
        return route.path_xy_m if isinstance(route, Route) else None


class _AvoidingMap(GeometricMap):
    """A :class:`GeometricMap` whose navigable space leaves out forbidden discs; a robot
    standing inside one may leave it (as :func:`common.grid.geometric_map.plan_route_on`
    lets it)."""

    def __init__(
        self, base: GeometricMap, forbidden: Sequence[Circle], robot_xy_m: tuple[float, float]
    ) -> None:
        super().__init__(base.cells, base.info, base.params)
        self._base = base
        self._forbidden = tuple(forbidden)
        self._escape_m = base.escape_m
        for x_m, y_m, r_m in self._forbidden:
            if math.hypot(robot_xy_m[0] - x_m, robot_xy_m[1] - y_m) <= r_m:
                self._escape_m = max(self._escape_m, r_m + base.escape_m)

    @cached_property
    def nav(self) -> npt.NDArray[np.bool_]:
        return allowed_mask(self._base.nav, self.info, self._forbidden)

    @property
    def escape_m(self) -> float:
        return self._escape_m

"""The interface every strategy implements, and what it returns (paper eq. 1, eq. 10)."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from common.msgs import ObjectNode, WaypointKind
from common.settings import Settings
from services.planner.world_model import PlanningInputs

#: A disc (x [m], y [m], radius [m]) the path must not enter: a forbidden object.
Circle = tuple[float, float, float]


@dataclass(frozen=True)
class Waypoint:
    """A candidate waypoint w with its kind, value v(w) and cost in the plan."""

    kind: WaypointKind
    x_m: float
    y_m: float
    value: float
    cost: float
    label: str = ""
    dwell_s: float = 0.0
    #: The point [m] the camera should face on arrival (a mission target), if any.
    face_xy_m: tuple[float, float] | None = None


@dataclass(frozen=True)
class PlanDecision:
    """The ordered plan π_k (first element executed next) and the forbidden discs."""

    waypoints: tuple[Waypoint, ...]
    forbidden: tuple[Circle, ...] = ()
    notes: tuple[str, ...] = field(default=())

    @property
    def next(self) -> Waypoint | None:
        return self.waypoints[0] if self.waypoints else None


class Geometry(Protocol):
    """Geodesic queries on the known free space M_k (see services/planner/geometry.py)."""

    def robot_distances(self, targets_xy_m: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """d(p_k, w) [m] for each target (inf: unreachable)."""
        ...

    def approach_point(self, x_m: float, y_m: float, within_m: float) -> tuple[float, float] | None:
        """A navigable point within ``within_m`` of (x, y), nearest to it; None if none."""
        ...

    def distance_step(
        self, points_xy_m: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """(d(p_k, w_j) for each point, d(w_i, w_j) for each pair) [m], inf: unreachable."""
        ...

    def approach_footprint(
        self,
        footprint: Sequence[tuple[float, float]],
        within_m: float,
        seen_from: Sequence[tuple[float, float]] = (),
    ) -> tuple[float, float] | None:
        """A navigable point within ``within_m`` of a footprint polygon (one the robot could
        walk up to it from, on a side ``seen_from`` those camera positions, when the
        geometry asks for a walk-up); None if none."""
        ...


class Strategy(Protocol):
    name: str

    def decide(
        self, inputs: PlanningInputs, geometry: Geometry, settings: Settings
    ) -> PlanDecision: ...


#: How far [m] a frontier waypoint may move to a spot the planner's robot can stand on
#: (mapping snaps with the bare robot radius; paths keep an extra clearance margin).
FRONTIER_SNAP_M = 0.6


def standing_spots(
    frontiers_xy_m: npt.NDArray[np.float64], geometry: Geometry
) -> list[tuple[float, float]]:
    """Each frontier waypoint moved to the nearest spot the robot can reach and stand on;
    frontiers with none nearby are left out (nothing to gain from them now)."""
    spots = []
    for x, y in frontiers_xy_m:
        spot = geometry.approach_point(float(x), float(y), FRONTIER_SNAP_M)
        if spot is not None:
            spots.append(spot)
    return spots


def inside(xy: tuple[float, float], circles: Iterable[Circle]) -> bool:
    """Whether (x, y) lies in one of the discs."""
    return any(math.hypot(xy[0] - x, xy[1] - y) < r for x, y, r in circles)


class FrontierMemory:
    """Frontier spots the robot has stood at (within ``radius_m``): they stay dormant,
    because what lies behind them could not be observed from there."""

    def __init__(self, radius_m: float) -> None:
        self.radius_m = radius_m
        self.reached: list[tuple[float, float]] = []

    def _known(self, xy: tuple[float, float]) -> bool:
        return any(math.hypot(xy[0] - x, xy[1] - y) < self.radius_m for x, y in self.reached)

    def fresh(
        self, spots: Sequence[tuple[float, float]], robot_xy_m: tuple[float, float]
    ) -> list[tuple[float, float]]:
        """Remember the spots the robot stands at now; the spots not yet dormant."""
        for xy in spots:
            at_robot = math.hypot(xy[0] - robot_xy_m[0], xy[1] - robot_xy_m[1]) < self.radius_m
            if at_robot and not self._known(xy):
                self.reached.append(xy)
        return [xy for xy in spots if not self._known(xy)]


#: Stand this close to a target (fraction of r_visit), leaving room for the follower's
#: goal tolerance and the estimate's noise.
APPROACH_FRACTION = 0.8


def approach_distance_m(settings: Settings) -> float:
    """How close [m] to an object's estimate a mission waypoint stands: APPROACH_FRACTION
    r_visit, less the credit margin of verify before credit (``Settings.credit_radius_m``)."""
    r_visit = settings.mission.r_visit_m
    return APPROACH_FRACTION * r_visit - (r_visit - settings.credit_radius_m)


def target_spot(
    geometry: Geometry, obj: ObjectNode, settings: Settings
) -> tuple[float, float] | None:
    """Where the robot stands to be within r_visit of ``obj`` (paper §IV-C, W_m): a
    reachable spot within :func:`approach_distance_m` of the object's estimated footprint
    (of its position when it has none), the distance the monitor measures; None if none.
    Every strategy places its mission waypoints with this one function."""
    within = approach_distance_m(settings)
    if obj.footprint_xy_m:
        return geometry.approach_footprint(obj.footprint_xy_m, within, obj.seen_from_xy_m)
    return geometry.approach_point(obj.x_m, obj.y_m, within)


#: Spacing [m] of the discs along a forbidden object's footprint outline.
FORBIDDEN_DISC_SPACING_M = 0.3


def forbidden_discs(obj: ObjectNode, radius_m: float) -> tuple[Circle, ...]:
    """Discs whose union covers every point within ``radius_m`` of the object's estimated
    footprint (grown behind the faces seen, ``ObjectNode.behind_xy_m``, when estimated)
    and of its other footprints (``ObjectNode.other_footprints_xy_m``: eq. 4
    merged another instance seen there), each outline sampled every
    FORBIDDEN_DISC_SPACING_M with the radius grown to cover the gaps between discs; one
    disc at its position when it has none. Paths avoid them (paper §IV-D: forbidden
    objects are obstacles)."""
    footprint = obj.behind_xy_m or obj.footprint_xy_m
    if not footprint:
        main: tuple[Circle, ...] = ((obj.x_m, obj.y_m, radius_m),)
    else:
        main = _outline_discs(footprint, (obj.x_m, obj.y_m), radius_m)
    others = [
        d for fp in obj.other_footprints_xy_m if fp for d in _outline_discs(fp, _mean(fp), radius_m)
    ]
    return (*main, *others)


def _mean(points: Sequence[tuple[float, float]]) -> tuple[float, float]:
    return (
        sum(p[0] for p in points) / len(points),
        sum(p[1] for p in points) / len(points),
    )


def _outline_discs(
    footprint: Sequence[tuple[float, float]], centre: tuple[float, float], radius_m: float
) -> tuple[Circle, ...]:
    """Discs of ``radius_m`` grown by half the spacing, at ``centre`` and along the
    footprint's outline every FORBIDDEN_DISC_SPACING_M (:func:`forbidden_discs`)."""
    pts = list(footprint)
    step = FORBIDDEN_DISC_SPACING_M
    grown = math.hypot(radius_m, step / 2.0)
    discs: list[Circle] = [(centre[0], centre[1], grown)]
    ring = [*pts, pts[0]] if len(pts) > 1 else pts
    for (ax, ay), (bx, by) in itertools.pairwise(ring):
        n = max(1, math.ceil(math.hypot(bx - ax, by - ay) / step))
        discs += [(ax + (bx - ax) * i / n, ay + (by - ay) * i / n, grown) for i in range(n)]
    if len(pts) == 1:
        discs.append((pts[0][0], pts[0][1], grown))
    return tuple(discs)

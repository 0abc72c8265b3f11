"""The interface every strategy implements, and what it returns (paper eq. 1, eq. 10)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
import numpy.typing as npt

from common.msgs import WaypointKind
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

"""``coexplore_verified``: the paper's planner (§IV-C, §IV-D) on objects it may doubt.

Beyond the paper. Perception keeps an existence belief b(o) per prototype
(``common/scene/existence.py``) and the monitor credits a proposition only near a
confirmed object (``services/mission/monitor.py``). This strategy is :class:`CoExplore`
with four changes, each behind a switch of ``settings.verification`` so that the
benchmark can show what each buys:

- **retired objects are gone**: prototypes perception retired give no waypoint, no
  forbidden disc and no semantic hint (always on);
- ``belief_values``: a mission waypoint is worth its expected value b(o) v_m(w) (eq. 8
  times the probability that the object is there: a trip to a hallucination earns
  nothing), and the robot faces the target while it dwells (the camera looks at it, so
  the dwell also verifies it: the planner turns it on arrival);
- ``look_again``: for a target not yet confirmed, a ``look`` waypoint at a reachable
  point 1.5-2.4 m from it with a line of sight on the known map, worth the same as the
  target, when the robot is within ``look_range_m`` of the target or the viewpoint is at
  most ``look_cost_ratio`` of the trip to the target's spot: seen whole from there, the
  target is confirmed or retired before the robot dwells at it (from the dwell spot,
  within r_visit, the camera sees only part of a bed or a desk and a VLM rarely names
  it). The look waypoint stands for the target until the robot has looked from there
  (dwelling at a doubted target could not be credited anyway). Each target is looked at
  from one such point once;
- ``reorder``: the greedy order of eq. 10 improved by 2-opt moves over its first
  ``reorder_window`` waypoints on the value-weighted latency Σ_i v_i D_i (D_i the path
  length to waypoint i along the plan: value collected early counts more), kept only if
  it lowers that cost by 2 % or more (so that two near-equal orders do not alternate at
  2 Hz). The greedy order is a heuristic for the same objective.

Forbidden objects stay forbidden while doubted (b(o) plays no part in avoidance): a
robot should not walk into what may be a sofa it must avoid.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from common.msgs import ObjectNode
from common.settings import Settings
from services.planner.strategies.base import Circle, Geometry, Waypoint, inside
from services.planner.strategies.coexplore import CoExplore, greedy_order
from services.planner.world_model import PlanningInputs

#: Distances [m] from the target at which look-again viewpoints are tried (from 1.5 m a
#: camera 0.9 m up sees an object standing on the floor whole).
LOOK_RINGS_M = (1.5, 2.0, 2.4)
#: Directions tried around the target.
LOOK_DIRECTIONS = 12
#: A look-again viewpoint stands this long [s] (keyframes of the still robot) ...
LOOK_DWELL_S = 2.0
#: ... and is done after this many planning cycles (2 Hz) within LOOK_ARRIVED_M [m].
LOOK_CYCLES = 8
LOOK_ARRIVED_M = 0.35
#: A look waypoint not done after this many planning cycles (60 s at 2 Hz) gives way to
#: its target (a viewpoint the robot cannot reach in practice must not hide the target).
LOOK_GIVE_UP_CYCLES = 120
#: A far target with no viewpoint cheap enough is searched again after this many planning
#: cycles (5 s at 2 Hz), not at every one (36 spot queries and a Dijkstra each time).
LOOK_RETRY_CYCLES = 10
#: The 2-opt order must lower the value-weighted latency by this fraction.
REORDER_GAIN = 0.02


def plan_latency(
    order: Sequence[int],
    robot_row: npt.NDArray[np.float64],
    pairwise: npt.NDArray[np.float64],
    values: Sequence[float],
) -> float:
    """Σ_i v_i D_i over the plan ``order`` (D_i the path length [m] from the robot to
    waypoint i along the plan; values below 0 count as 0)."""
    total = 0.0
    travelled = 0.0
    last = -1
    for j in order:
        travelled += float(robot_row[j] if last < 0 else pairwise[last, j])
        total += max(0.0, values[j]) * travelled
        last = j
    return total


def two_opt(
    order: Sequence[int],
    robot_row: npt.NDArray[np.float64],
    pairwise: npt.NDArray[np.float64],
    values: Sequence[float],
    window: int,
) -> list[int]:
    """``order`` with its first ``window`` waypoints improved by 2-opt moves (segment
    reversals) on :func:`plan_latency` until no move improves it (at most ``window``
    passes of O(window²) moves)."""
    head, tail = list(order[:window]), list(order[window:])
    if len(head) < 3:
        return list(order)

    def cost(seq: list[int]) -> float:
        return plan_latency(seq + tail, robot_row, pairwise, values)

    best = cost(head)
    for _ in range(window):
        improved = False
        for i in range(len(head) - 1):
            for k in range(i + 1, len(head)):
                trial = head[:i] + head[i : k + 1][::-1] + head[k + 1 :]
                c = cost(trial)
                if c < best - 1e-9:
                    head, best, improved = trial, c, True
        if not improved:
            break
    return head + tail


def line_of_sight(
    cells: npt.NDArray[np.int8],
    origin: tuple[float, float],
    res: float,
    a: tuple[float, float],
    b: tuple[float, float],
    skip_end_m: float,
) -> bool:
    """Whether the segment a-b [m] crosses only free grid cells, leaving out the last
    ``skip_end_m`` before b (the target's own cells)."""
    length = math.dist(a, b)
    if length <= skip_end_m:
        return True
    n = max(2, math.ceil((length - skip_end_m) / (0.5 * res)))
    t = np.linspace(0.0, (length - skip_end_m) / length, n)
    xs = a[0] + t * (b[0] - a[0])
    ys = a[1] + t * (b[1] - a[1])
    cols = np.floor((xs - origin[0]) / res).astype(np.intp)
    rows = np.floor((ys - origin[1]) / res).astype(np.intp)
    if (rows < 0).any() or (cols < 0).any():
        return False
    if (rows >= cells.shape[0]).any() or (cols >= cells.shape[1]).any():
        return False
    return bool((cells[rows, cols] == 0).all())


class CoExploreVerified(CoExplore):
    """The paper's strategy on the existence belief (see the module docstring)."""

    name = "coexplore_verified"

    def __init__(self) -> None:
        super().__init__(hints=True)
        #: Targets (object ids) already looked at (or not worth a look-again viewpoint),
        #: their viewpoints [m], and the planning cycles spent standing there.
        self.looked: set[int] = set()
        self.look_spots: dict[int, tuple[float, float]] = {}
        self.look_cycles: dict[int, int] = {}
        #: Planning cycles each look waypoint has been offered, and those to wait before
        #: searching again for a viewpoint of a far target that had none cheap enough.
        self.look_offered: dict[int, int] = {}
        self.look_retry: dict[int, int] = {}

    def objects(self, inputs: PlanningInputs, settings: Settings) -> tuple[ObjectNode, ...]:
        return tuple(o for o in inputs.objects if not o.retired)

    def mission_value(self, obj: ObjectNode, v_m: float, settings: Settings) -> float:
        if not settings.verification.belief_values or v_m <= 0:
            return v_m
        return obj.existence * v_m

    def target_waypoints(
        self,
        obj: ObjectNode,
        target: Waypoint,
        inputs: PlanningInputs,
        geometry: Geometry,
        forbidden: Sequence[Circle],
        settings: Settings,
    ) -> list[Waypoint]:
        v = settings.verification
        if not v.look_again or obj.existence >= v.confirm_at or obj.object_id in self.looked:
            return [target]
        robot = inputs.robot_xy_m
        # Near the target, a viewpoint is a short step back, worth it whatever the ratio:
        # from its dwell spot the camera sees only part of the object (a desk's top edge).
        near = math.dist(robot, (obj.x_m, obj.y_m)) <= v.look_range_m
        spot = self.look_spots.get(obj.object_id)
        if spot is None:
            wait = self.look_retry.get(obj.object_id, 0)
            if wait > 0 and not near:
                self.look_retry[obj.object_id] = wait - 1
                return [target]  # none cheap enough lately: not searched every stage
            spot = self._look_spot(obj, target, inputs, geometry, forbidden, settings, near)
            if spot is None:
                if near:
                    self.looked.add(obj.object_id)  # no viewpoint at all: dwell at it
                self.look_retry[obj.object_id] = LOOK_RETRY_CYCLES
                return [target]
            self.look_spots[obj.object_id] = spot
        offered = self.look_offered.get(obj.object_id, 0) + 1
        self.look_offered[obj.object_id] = offered
        if offered > LOOK_GIVE_UP_CYCLES:
            self.looked.add(obj.object_id)  # never got there (unreachable, banned): go on
            return [target]
        if math.dist(robot, spot) < LOOK_ARRIVED_M:
            self.look_cycles[obj.object_id] = self.look_cycles.get(obj.object_id, 0) + 1
            if self.look_cycles[obj.object_id] > LOOK_CYCLES:
                self.looked.add(obj.object_id)  # looked from there: the belief has its say
                return [target]
        return [
            Waypoint(
                "look",
                spot[0],
                spot[1],
                target.value,
                0.0,
                f"look at {target.label}",
                LOOK_DWELL_S,
                (obj.x_m, obj.y_m),
            )
        ]

    def _look_spot(
        self,
        obj: ObjectNode,
        target: Waypoint,
        inputs: PlanningInputs,
        geometry: Geometry,
        forbidden: Sequence[Circle],
        settings: Settings,
        near: bool = False,
    ) -> tuple[float, float] | None:
        """The nearest reachable viewpoint of ``obj`` with a line of sight, if it is at most
        ``look_cost_ratio`` of the trip to ``target`` (any, when the robot is ``near``)."""
        v = settings.verification
        info = inputs.info
        origin = (info.origin_x_m, info.origin_y_m)
        spots: list[tuple[float, float]] = []
        for ring in LOOK_RINGS_M:
            if ring > v.look_range_m:
                break
            for k in range(LOOK_DIRECTIONS):
                a = 2 * math.pi * k / LOOK_DIRECTIONS
                x, y = obj.x_m + ring * math.cos(a), obj.y_m + ring * math.sin(a)
                spot = geometry.approach_point(x, y, 0.2)
                if spot is None or inside(spot, forbidden):
                    continue
                if line_of_sight(
                    inputs.cells, origin, info.resolution_m, spot, (obj.x_m, obj.y_m), 0.3
                ):
                    spots.append(spot)
        if not spots:
            return None
        xy = np.array([*spots, (target.x_m, target.y_m)], dtype=np.float64)
        d = geometry.robot_distances(xy)
        trip = float(d[-1])
        best = int(np.argmin(d[:-1]))
        if not np.isfinite(d[best]):
            return None
        if not near and (not np.isfinite(trip) or d[best] > v.look_cost_ratio * trip):
            return None
        return spots[best]

    def order(
        self,
        robot_row: npt.NDArray[np.float64],
        pairwise: npt.NDArray[np.float64],
        values: Sequence[float],
        settings: Settings,
    ) -> list[tuple[int, float]]:
        greedy = greedy_order(robot_row, pairwise, values, settings.planner.gamma_m)
        v = settings.verification
        if not v.reorder or len(greedy) < 3 or v.reorder_window < 3:
            return greedy
        first = [j for j, _ in greedy]
        better = two_opt(first, robot_row, pairwise, values, v.reorder_window)
        before = plan_latency(first, robot_row, pairwise, values)
        after = plan_latency(better, robot_row, pairwise, values)
        if after > (1.0 - REORDER_GAIN) * before:
            return greedy
        gamma = settings.planner.gamma_m
        out: list[tuple[int, float]] = []
        last = -1
        for j in better:
            d = float(robot_row[j] if last < 0 else pairwise[last, j])
            out.append((j, d - gamma * values[j]))
            last = j
        return out

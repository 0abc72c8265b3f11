"""Known map (paper §VI "Baselines"; Kloetzer & Belta 2009): the mission planned offline
on the ground-truth scene graph, the reference every other method is read against.

Source: Kloetzer & Belta 2009 (the paper's reference ``kloetzer2009automatic``): the
cheapest run of the product of the specification automaton with a known abstraction of
the workspace, planned before the robot moves.

Adapted to our LTLf missions and stack (:mod:`.tour`): the abstraction is the true object
instances of the mission's categories with their true footprints, distances are geodesic
on the true occupancy grid with the forbidden discs of each automaton state avoided, and
dwell times are part of the cost. The true house is the strategy's :class:`Oracle`, an
explicit input only this strategy gets (the planner node builds it from the house the
simulator runs); no other strategy sees the ground truth.

Execution goes through the same monitor as every method, which runs on the *estimated*
scene graph, so the robot cannot be credited for an object perception has not seen:

* the planner's geometry for this strategy is the true map (the robot knows the house),
  so every leg of the tour has a path from the start;
* the tour is planned once per automaton state (offline, from where the robot is when
  the state changes); its first visit is executed;
* the visit's waypoint is the spot next to the true object, on its side of the walls
  (the oracle knows them: :mod:`common.world.sight`); once perception has an
  instance of that category within MATCH_RADIUS_M of it, the waypoint moves to the spot
  next to that estimate, since it is the estimate the monitor measures r_visit to;
* until then the robot stands at the true object, turned to face it (the planner
  turns the camera to a waypoint's target on arrival); a robot that stands
  still takes no keyframes, so if the monitor has not credited the visit LOOK_AFTER_S
  after its dwell, the robot moves on through the reachable spots around the object
  within r_visit of its footprint, each a new view and a new distance to the estimate,
  until the monitor credits it;
* forbidden discs surround the true and the perceived instances of the banned
  categories, so that neither the judge (true footprints) nor the monitor (estimates)
  sees an avoided object entered; beyond r_visit they keep ORACLE_MARGIN_M, as the true
  footprints need no margin for estimation error (so what is feasible on the true map
  has a tour).

With perfect perception this reaches every feasible mission at the cost of the true
tour; what it loses beyond that is perception's, not planning's. A mission with no tour
on the true scene graph is reported infeasible (an empty plan) and not attempted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from common.ltlf.dfa import step
from common.msgs import GridInfo, ObjectNode
from common.polygon import polygon_distances
from common.settings import Settings
from common.world.house import House
from common.world.sight import Walls
from services.planner.strategies.base import (
    Geometry,
    PlanDecision,
    Waypoint,
    approach_distance_m,
    inside,
    target_spot,
)
from services.planner.strategies.exploration import forbidden_regions
from services.planner.strategies.tour import TourCache, Visit, reach_m, tour_decision
from services.planner.world_model import MissionView, PlanningInputs

#: Clearance [m] kept beyond r_visit from forbidden objects: the true footprints are
#: exact, so only the grid's resolution is left to cover (the others keep
#: FORBIDDEN_MARGIN_M for the error of their estimates).
ORACLE_MARGIN_M = 0.05
#: An estimated instance this close [m] to the planned true one is that object.
MATCH_RADIUS_M = 1.5
#: Standing at an unseen target this long [s] past its dwell, look from another side.
LOOK_AFTER_S = 3.0
#: Directions around the object in which looking spots are sought.
LOOK_DIRECTIONS = 8
#: Looking spots are at least this far apart [m].
LOOK_APART_M = 0.4
#: The robot is at its waypoint within this distance [m].
AT_SPOT_M = 0.3


@dataclass(frozen=True)
class Oracle:
    """The ground truth the Known-map planner is given: the true occupancy (0 free, 100
    occupied, the int8 convention of the mapping grid) and the true objects as scene
    graph nodes (confidence 1, their true footprints)."""

    cells: npt.NDArray[np.int8]
    info: GridInfo
    objects: tuple[ObjectNode, ...]
    r_visit_m: float = 0.75
    #: The house's walls: spots near an object are on its side of them.
    walls: Walls | None = None

    @classmethod
    def from_house(cls, house: House, r_visit_m: float = 0.75) -> Oracle:
        cells = np.where(house.occupancy, 100, 0).astype(np.int8)
        objects = tuple(
            ObjectNode(
                object_id=i,
                category=o.category,
                x_m=o.x_m,
                y_m=o.y_m,
                confidence=1.0,
                times_seen=1,
                room_id=o.room_id,
                footprint_xy_m=tuple(o.footprint),
            )
            for i, o in enumerate(house.objects)
        )
        return cls(cells, house.grid_info, objects, r_visit_m, house.wall_cells())

    def looking_spots(
        self, geometry: Geometry, obj: ObjectNode, spot: tuple[float, float]
    ) -> list[tuple[float, float]]:
        """Other reachable spots within r_visit of the footprint, in LOOK_DIRECTIONS
        around the object, at least LOOK_APART_M from ``spot`` and from each other."""
        footprint = obj.footprint_xy_m or ((obj.x_m, obj.y_m),)
        reach = max(math.hypot(x - obj.x_m, y - obj.y_m) for x, y in footprint)
        reach += 0.5 * self.r_visit_m
        out: list[tuple[float, float]] = []
        for k in range(LOOK_DIRECTIONS):
            angle = 2.0 * math.pi * k / LOOK_DIRECTIONS
            there = geometry.approach_point(
                obj.x_m + reach * math.cos(angle), obj.y_m + reach * math.sin(angle), reach
            )
            if there is None or any(math.dist(there, p) < LOOK_APART_M for p in (spot, *out)):
                continue
            if polygon_distances(np.array([there]), footprint)[0] <= self.r_visit_m:
                out.append(there)
        return out


class KnownMap:
    """The tour on the true scene graph, executed through the estimated one."""

    name = "known_map"
    needs_oracle = True

    def __init__(self, oracle: Oracle) -> None:
        self.oracle = oracle
        self.tours = TourCache()
        self._waiting_ticks = 0
        self._waiting_for: tuple[int, int] | None = None

    def decide(
        self, inputs: PlanningInputs, geometry: Geometry, settings: Settings
    ) -> PlanDecision:
        mission = inputs.mission
        if mission is None:
            return PlanDecision((), (), ("waiting for the mission",))
        q = mission.state
        forbidden = forbidden_regions(
            mission, q, (*self.oracle.objects, *inputs.objects), settings, ORACLE_MARGIN_M
        )
        tour = self.tours.get(mission, self.oracle.objects, geometry, settings, ORACLE_MARGIN_M)
        decision = tour_decision(tour, mission, forbidden, settings)
        if tour is None or not tour.visits:
            return decision
        first = tour.visits[0]
        target = self._awaited(first, inputs.objects, mission, settings)
        matched = [
            o
            for o in inputs.objects
            if o.category == target.category
            and math.hypot(o.x_m - target.x_m, o.y_m - target.y_m) <= MATCH_RADIUS_M
        ]
        spot = first.spot
        note = "at the true object, waiting for perception"
        if matched:
            seen = min(matched, key=lambda o: math.hypot(o.x_m - target.x_m, o.y_m - target.y_m))
            there = target_spot(geometry, seen, settings)
            if there is not None and not inside(there, forbidden):
                spot, note = there, f"perceived as #{seen.object_id}"
        looking = self._look(inputs, geometry, spot, target, first.dwell_s, q, settings)
        if looking != spot and not inside(looking, forbidden):
            spot, note = looking, "not credited yet: looking from another side"
        waypoint = Waypoint(
            "mission",
            spot[0],
            spot[1],
            settings.planner.v_max,
            first.distance_m,
            f"{target.category}#{target.object_id}",
            first.dwell_s,
            (target.x_m, target.y_m),  # the camera looks at the true object
        )
        return PlanDecision((waypoint, *decision.waypoints[1:]), forbidden, (*decision.notes, note))

    def _awaited(
        self,
        visit: Visit,
        estimates: tuple[ObjectNode, ...],
        mission: MissionView,
        settings: Settings,
    ) -> ObjectNode:
        """The true object the visit waits for perception of. The tour counts every atom
        true at the visit's spot, so one spot may stand for two objects (dev house_19: a
        desk and a dresser side by side, one spot in range of both, the dresser the
        visit's object; the monitor credited the dresser and never the desk, whose
        estimate was 0.84 m away, and the robot looked around the dresser for 570 s).
        Of the atoms true at the spot on the true map, those the visit's transition
        needs (without it the automaton would not go where the tour goes); of their true
        instances in range of the spot, the visit's own object first, then by distance,
        the first with no estimate of its category within :func:`approach_distance_m` of
        the spot (the margin every mission waypoint keeps); the visit's object when each has
        one."""
        r_visit = settings.mission.r_visit_m
        categories = {mission.category(a) for a in mission.atom_specs}
        near = {  # true instances of the mission's categories -> distance to the spot [m]
            o.object_id: (o, d)
            for o in self.oracle.objects
            if o.category in categories and (d := reach_m(o, visit.spot)) <= r_visit
        }
        in_range = [o for o, _ in near.values()]
        true_atoms = {
            a
            for a in mission.atom_specs
            if any(o.category == mission.category(a) for o in in_range)
        }
        goes_to = step(mission.dfa, visit.state_before, true_atoms)
        needed = {
            mission.category(a)
            for a in true_atoms
            if step(mission.dfa, visit.state_before, true_atoms - {a}) != goes_to
        }
        candidates = sorted(
            (o for o in in_range if o.category in needed),
            key=lambda o: (o.object_id != visit.obj.object_id, near[o.object_id][1]),
        )
        # The margin of target_spot: the follower stops short of its goal (house_19: the
        # desk's estimate 0.73 m from the spot, 0.84 m from where the robot stood).
        within = approach_distance_m(settings)
        for true_obj in candidates:
            if not any(
                e.category == true_obj.category and reach_m(e, visit.spot) <= within
                for e in estimates
            ):
                return true_obj
        return visit.obj

    def _look(
        self,
        inputs: PlanningInputs,
        geometry: Geometry,
        spot: tuple[float, float],
        target: ObjectNode,
        dwell_s: float,
        q: int,
        settings: Settings,
    ) -> tuple[float, float]:
        """The spot to stand at while the visit is not credited: ``spot``, then, every
        dwell + LOOK_AFTER_S, the next of the looking spots around the true object."""
        key = (q, target.object_id)
        if key != self._waiting_for:
            self._waiting_for, self._waiting_ticks = key, 0
        robot = inputs.robot_xy_m
        if self._waiting_ticks > 0 or math.dist(robot, spot) <= AT_SPOT_M:
            self._waiting_ticks += 1
        turn = int(self._waiting_ticks / settings.planner.rate_hz // (dwell_s + LOOK_AFTER_S))
        if turn == 0:
            return spot
        others = self.oracle.looking_spots(geometry, target, spot)
        return others[(turn - 1) % len(others)] if others else spot

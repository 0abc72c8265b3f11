"""The LTL tour over a scene graph (Kloetzer & Belta 2009, the paper's reference
``kloetzer2009automatic``: the product of the specification automaton with a finite
abstraction of the known environment, searched for the cheapest accepting run). The
planner of the "Known map" row and of the "+P" stage of FUEL+P and VLFM+P (paper §VI
"Baselines").

Adaptation to our missions and scene graphs. The abstraction is the set of object
instances of the mission's categories, each with the spot the robot stands at to be
within r_visit of it (:func:`.base.target_spot`, as for every strategy). A product state
is (q, where the robot is: its start or a spot). From (q, i) the robot may go to spot j
and stay there for one of the dwell levels τ of the atoms on j's category: the monitor
then sees, level after level, the atoms of every category with an instance (its footprint) within
r_visit of the spot whose dwell is at most the time spent there (the semantics of
:mod:`services.mission.monitor` under the one-category-at-a-time symbols of
:func:`common.ltlf.mission_file.one_object_symbols`, here with the neighbours a spot
really has), and the automaton moves through them to q'. Legs into a blocking state are
never taken; the leg to j avoids the forbidden discs of q (:func:`.exploration.forbidden_regions`),
and j may not lie in one. A leg costs its geodesic length at the base's top speed plus
the dwell and its margin [s]. Dijkstra on the product from (q_k, robot) to the first
accepting state gives the cheapest tour; none means the mission cannot be satisfied on
this scene graph, which is reported, not attempted. Travel between spots is assumed to
pass no other object of a mission category within r_visit (paths keep clear of the
forbidden ones; the others only matter for missions that forbid an order the forbidden
discs do not capture).
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from common.ltlf.analysis import blocking_states
from common.ltlf.dfa import Dfa, StateId, step
from common.msgs import ObjectNode
from common.polygon import polygon_distances
from common.settings import Settings
from services.planner.strategies.base import (
    Circle,
    Geometry,
    PlanDecision,
    Waypoint,
    inside,
    target_spot,
)
from services.planner.strategies.exploration import banned_categories, forbidden_regions
from services.planner.strategies.frontier_then_target import FORBIDDEN_MARGIN_M, planned_dwell_s
from services.planner.world_model import MissionView


@runtime_checkable
class AvoidingGeometry(Geometry, Protocol):
    """Geodesic distances that keep out of forbidden discs (PlanningGeometry has them)."""

    def distance_step_avoiding(
        self, points_xy_m: npt.NDArray[np.float64], forbidden: Sequence[Circle]
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...


@dataclass(frozen=True)
class Visit:
    """One leg of a tour: go to ``spot`` next to ``obj`` and stay ``dwell_s`` [s]; the
    automaton goes from ``state_before`` to ``state_after``."""

    obj: ObjectNode
    spot: tuple[float, float]
    dwell_s: float
    state_before: StateId
    state_after: StateId
    distance_m: float


@dataclass(frozen=True)
class Tour:
    """The cheapest accepting run: its visits, total time [s] and length [m]."""

    visits: tuple[Visit, ...]
    cost_s: float
    distance_m: float


def settle(dfa: Dfa, q: StateId, symbol: frozenset[str]) -> StateId:
    """The state the monitor reaches when ``symbol`` holds for many steps in a row."""
    for _ in range(dfa.n_states):
        nxt = step(dfa, q, symbol)
        if nxt == q:
            break
        q = nxt
    return q


def reach_m(obj: ObjectNode, xy: tuple[float, float]) -> float:
    """Distance [m] from ``xy`` to the object as the monitor measures it: to its
    estimated footprint, or to its position when it has none."""
    if obj.footprint_xy_m:
        return float(polygon_distances(np.array([xy], dtype=np.float64), obj.footprint_xy_m)[0])
    return math.hypot(obj.x_m - xy[0], obj.y_m - xy[1])


def plan_tour(
    mission: MissionView,
    objects: Sequence[ObjectNode],
    geometry: Geometry,
    settings: Settings,
    margin_m: float = FORBIDDEN_MARGIN_M,
) -> Tour | None:
    """The cheapest tour from the robot at q_k over ``objects`` that reaches acceptance
    (see the module docstring), or None when there is none. ``geometry`` must answer
    distances that avoid forbidden discs (:class:`AvoidingGeometry`); ``margin_m`` is
    the clearance kept beyond r_visit from forbidden objects."""
    if not isinstance(geometry, AvoidingGeometry):
        raise TypeError("plan_tour needs distances that avoid forbidden discs")
    dfa, q0 = mission.dfa, mission.state
    blocking = blocking_states(dfa)
    if q0 in blocking:
        return None
    if q0 in dfa.accepting:
        return Tour((), 0.0, 0.0)
    r_visit = settings.mission.r_visit_m
    speed = settings.world.base.v_max_mps
    categories = {mission.category(a) for a in dfa.atoms}
    relevant = [o for o in objects if o.category in categories]
    sites: list[tuple[ObjectNode, tuple[float, float]]] = []
    for obj in relevant:
        spot = target_spot(geometry, obj, settings)
        if spot is not None:
            sites.append((obj, spot))
    if not sites:
        return None
    points = np.array([s for _, s in sites], dtype=np.float64).reshape(-1, 2)
    # What the monitor sees at each spot: per dwell level, the atoms then true.
    stays: list[list[tuple[float, list[frozenset[str]]]]] = []
    for obj, spot in sites:
        near = {obj.category} | {o.category for o in relevant if reach_m(o, spot) <= r_visit}
        atoms = [a for a in dfa.atoms if mission.category(a) in near]
        levels = sorted({mission.dwell_s(a) for a in atoms})
        own = sorted({mission.dwell_s(a) for a in dfa.atoms if mission.category(a) == obj.category})
        options = []
        for level in own:
            seq = [
                frozenset(a for a in atoms if mission.dwell_s(a) <= t) for t in levels if t <= level
            ]
            options.append((level, seq))
        stays.append(options)

    steps: dict[frozenset[str], tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]] = {}
    discs: dict[StateId, tuple[Circle, ...]] = {}

    def legs_from(q: StateId) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        banned = banned_categories(mission, q)
        if banned not in steps:
            circles = forbidden_regions(mission, q, relevant, settings, margin_m)
            steps[banned] = geometry.distance_step_avoiding(points, circles)
        return steps[banned]

    def disc_of(q: StateId) -> tuple[Circle, ...]:
        if q not in discs:
            discs[q] = forbidden_regions(mission, q, relevant, settings, margin_m)
        return discs[q]

    start = (0.0, 0.0, q0, -1)
    best: dict[tuple[StateId, int], float] = {(q0, -1): 0.0}
    parent: dict[tuple[StateId, int], tuple[tuple[StateId, int], int, float, float]] = {}
    heap: list[tuple[float, float, StateId, int]] = [start]
    while heap:
        cost, dist, q, loc = heapq.heappop(heap)
        if cost > best.get((q, loc), math.inf):
            continue
        if q in dfa.accepting:
            return _unwind(parent, (q, loc), sites, cost, dist)
        robot_row, pairwise = legs_from(q)
        row = robot_row if loc < 0 else pairwise[loc]
        circles = disc_of(q)
        for j, (_, spot) in enumerate(sites):
            d = float(row[j])
            if not math.isfinite(d) or inside(spot, circles):
                continue
            for level, seq in stays[j]:
                q2 = q
                for symbol in seq:
                    q2 = settle(dfa, q2, symbol)
                    if q2 in blocking or q2 in dfa.accepting:
                        break
                if q2 == q or q2 in blocking:
                    continue
                if q2 not in dfa.accepting:
                    q2 = settle(dfa, q2, frozenset())
                    if q2 in blocking:
                        continue
                dwell = planned_dwell_s(level, settings)
                c2 = cost + d / speed + dwell
                if c2 < best.get((q2, j), math.inf) - 1e-9:
                    best[(q2, j)] = c2
                    parent[(q2, j)] = ((q, loc), j, dwell, d)
                    heapq.heappush(heap, (c2, dist + d, q2, j))
    return None


def _unwind(
    parent: dict[tuple[StateId, int], tuple[tuple[StateId, int], int, float, float]],
    node: tuple[StateId, int],
    sites: Sequence[tuple[ObjectNode, tuple[float, float]]],
    cost: float,
    dist: float,
) -> Tour:
    visits: list[Visit] = []
    while node in parent:
        prev, j, dwell, d = parent[node]
        obj, spot = sites[j]
        visits.append(Visit(obj, spot, dwell, prev[0], node[0], d))
        node = prev
    return Tour(tuple(reversed(visits)), cost, dist)


def tour_decision(
    tour: Tour | None, mission: MissionView, forbidden: tuple[Circle, ...], settings: Settings
) -> PlanDecision:
    """The plan that executes ``tour`` (its first visit next), or an empty plan that
    says the mission cannot be satisfied."""
    if tour is None:
        return PlanDecision((), forbidden, ("no tour satisfies the mission on this scene graph",))
    waypoints = tuple(
        Waypoint(
            "mission",
            v.spot[0],
            v.spot[1],
            settings.planner.v_max,
            v.distance_m,
            f"{v.obj.category}#{v.obj.object_id}",
            v.dwell_s,
        )
        for v in tour.visits
    )
    note = f"tour of {len(tour.visits)} visits, {tour.distance_m:.1f} m, {tour.cost_s:.0f} s"
    return PlanDecision(waypoints, forbidden, (note,))


class TourCache:
    """Plans a tour again only when the automaton state or the objects change, or when
    there was none."""

    def __init__(self) -> None:
        self._key: tuple[object, ...] | None = None
        self.tour: Tour | None = None

    def get(
        self,
        mission: MissionView,
        objects: Sequence[ObjectNode],
        geometry: Geometry,
        settings: Settings,
        margin_m: float = FORBIDDEN_MARGIN_M,
    ) -> Tour | None:
        key = (
            mission.dfa,
            mission.state,
            tuple((o.object_id, o.category, round(o.x_m, 1), round(o.y_m, 1)) for o in objects),
        )
        # No tour is planned again every time: the known free space grows under it.
        if key != self._key or self.tour is None:
            self.tour = plan_tour(mission, objects, geometry, settings, margin_m)
            self._key = key
        return self.tour

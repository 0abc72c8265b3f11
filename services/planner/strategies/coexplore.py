"""The paper's planner (§IV-C, §IV-D): one greedy plan over exploration and mission
waypoints, valued over the whole automaton.

* W_g (§IV-C): a waypoint per frontier, value v_g.
* W_s (§IV-C, eqs. 5-6): objects whose category is related (L_rel) to a mission category
  still to be found, clustered within r_c; a waypoint at the confidence-weighted centroid
  (eq. 5), value v_s = min(n_ref, Σ c_o) / n_ref (eq. 6). Rooms of a related type give a
  waypoint at their centre, value v_h. A semantic waypoint the robot has visited without
  the object turning up is worth 0 from then on.
* W_m (§IV-C, eqs. 7-8): an instance of the category of an atom on a transition leaving
  q_k; v(q') = v_max - β r(q') when b(q') = 1 or some q'' reachable from q' through
  instantiated atoms has b(q'') = 1, else -Λ (eq. 7); v_m(w) = min over the successors
  Q'(w) the waypoint can fire (eq. 8). β = 0.15 / r_max.
* Order (eq. 10): from p_k, repeatedly the waypoint minimising d(w_last, w) - γ v(w), on
  geodesic distances (the robot row exact, the rest one-pass; common.grid.geodesic).
  The first waypoint is executed; the plan is solved again at every stage (2 Hz).

Atoms whose truth would lead to a blocking state are forbidden: their objects become
discs of r_visit + margin that paths avoid, as in the simpler strategies.

The analysis assumes one object category at a time (``one_object_symbols``): near one
object for long enough, exactly the atoms on that category with a dwell no longer than
the stay are true.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from common.ltlf.analysis import (
    INF,
    blocking_states,
    distance_to_accept,
    outgoing_atoms,
    path_counts,
    reachable,
    successor,
)
from common.ltlf.dfa import Dfa, StateId
from common.ltlf.mission_file import one_object_symbols
from common.msgs import MissionSpec, ObjectNode, WaypointKind
from common.settings import Settings
from services.planner.strategies.base import (
    Circle,
    FrontierMemory,
    Geometry,
    PlanDecision,
    Waypoint,
    forbidden_discs,
    inside,
    standing_spots,
    target_spot,
)
from services.planner.strategies.frontier_then_target import (
    DORMANT_RADIUS_M,
    FORBIDDEN_MARGIN_M,
    planned_dwell_s,
)
from services.planner.world_model import MissionView, PlanningInputs

#: A semantic waypoint counts as visited once the robot has been this close [m].
VISITED_RADIUS_M = 1.0
#: How far [m] from a cluster centroid or room centre a reachable spot may be.
SEMANTIC_SNAP_M = 1.5


@dataclass(frozen=True)
class MissionValues:
    """v(q') of eq. 7 for every state, for one automaton and one set of mapped atoms."""

    value: tuple[float, ...]
    blocking: frozenset[StateId]


def mission_values(
    dfa: Dfa,
    symbols: Sequence[frozenset[str]],
    instantiated: Iterable[str],
    v_max: float,
    beta_total: float,
    lambda_penalty: float,
) -> MissionValues:
    """Eq. 7 for every state q' (the planner then takes the minimum over Q'(w), eq. 8)."""
    r = distance_to_accept(dfa, symbols=symbols)
    b = path_counts(dfa, symbols=symbols)
    finite = [x for x in r if x != INF and x > 0]
    r_max = max(finite) if finite else 1.0
    beta = beta_total / r_max
    allowed = frozenset(instantiated)
    values: list[float] = []
    for q in dfa.states:
        if r[q] == INF:
            values.append(-lambda_penalty)
            continue
        single = b[q] == 1 or any(
            b[q2] == 1 for q2 in reachable(dfa, q, allowed=allowed, symbols=symbols)
        )
        values.append(v_max - beta * r[q] if single else -lambda_penalty)
    return MissionValues(tuple(values), blocking_states(dfa))


def cluster_objects(objects: Sequence[ObjectNode], radius_m: float) -> list[list[ObjectNode]]:
    """Greedy clusters: each object, most confident first, joins the first cluster whose
    confidence-weighted centroid (eq. 5) lies within ``radius_m``, or starts one."""
    clusters: list[list[ObjectNode]] = []
    for obj in sorted(objects, key=lambda o: (-o.confidence, o.object_id)):
        for cluster in clusters:
            cx, cy = centroid(cluster)
            if math.hypot(obj.x_m - cx, obj.y_m - cy) <= radius_m:
                cluster.append(obj)
                break
        else:
            clusters.append([obj])
    return clusters


def centroid(cluster: Sequence[ObjectNode]) -> tuple[float, float]:
    """Eq. 5: the confidence-weighted centroid of a cluster [m]."""
    total = sum(o.confidence for o in cluster) or 1.0
    return (
        sum(o.confidence * o.x_m for o in cluster) / total,
        sum(o.confidence * o.y_m for o in cluster) / total,
    )


def greedy_order(
    robot_row: npt.NDArray[np.float64],
    pairwise: npt.NDArray[np.float64],
    values: Sequence[float],
    gamma_m: float,
) -> list[tuple[int, float]]:
    """Eq. 10: indices in plan order with the cost d - γ v of each step; waypoints the
    robot cannot reach are left out."""
    remaining = {j for j in range(len(values)) if np.isfinite(robot_row[j])}
    order: list[tuple[int, float]] = []
    last = -1
    while remaining:
        row = robot_row if last < 0 else pairwise[last]
        best = min(
            remaining,
            key=lambda j: (row[j] - gamma_m * values[j] if np.isfinite(row[j]) else INF, j),
        )
        cost = row[best] - gamma_m * values[best]
        if not np.isfinite(cost):
            break
        order.append((best, float(cost)))
        remaining.discard(best)
        last = best
    return order


class CoExplore:
    """The paper's strategy; keeps the semantic waypoints already visited."""

    name = "coexplore"

    def __init__(self, hints: bool = True) -> None:
        #: False: no semantic waypoints (the "No hints" ablation, paper Table II).
        self.hints = hints
        self.visited: list[tuple[float, float]] = []
        self.frontiers = FrontierMemory(DORMANT_RADIUS_M)
        self._values_key: tuple[Dfa, frozenset[str]] | None = None
        self._values: MissionValues | None = None

    def _mission_values(
        self, mission: MissionView, mapped: frozenset[str], settings: Settings
    ) -> MissionValues:
        atoms = {a for a in mission.dfa.atoms if mission.category(a) in mapped}
        key = (mission.dfa, frozenset(atoms))
        if self._values is None or key != self._values_key:
            spec = MissionSpec(name="", formula="true", atoms=mission.atom_specs)
            dwell = {a: mission.dwell_s(a) for a in mission.atom_specs}
            symbols = (
                one_object_symbols(spec, dwell)
                if set(mission.atom_specs) == set(mission.dfa.atoms)
                else tuple([frozenset()] + [frozenset({a}) for a in mission.dfa.atoms])
            )
            p = settings.planner
            self._values = mission_values(
                mission.dfa, symbols, atoms, p.v_max, p.beta_total, p.lambda_penalty
            )
            self._values_key = key
        return self._values

    def decide(
        self, inputs: PlanningInputs, geometry: Geometry, settings: Settings
    ) -> PlanDecision:
        p = settings.planner
        r_visit = settings.mission.r_visit_m
        robot = inputs.robot_xy_m
        candidates: list[Waypoint] = []
        forbidden: list[Circle] = []
        notes: list[str] = []
        objects = self.objects(inputs, settings)
        mapped = frozenset(o.category for o in objects)
        mission = inputs.mission
        pending: set[str] = set()
        if mission is not None:
            dfa, q = mission.dfa, mission.state
            values = self._mission_values(mission, mapped, settings)
            blocking = values.blocking
            banned: set[str] = set()
            advancing: dict[str, list[StateId]] = {}
            for atom in sorted(outgoing_atoms(dfa, q)):
                nxt = successor(dfa, q, (atom,))
                if nxt == q:
                    continue
                if nxt in blocking and q not in blocking:
                    banned.add(mission.category(atom))
                else:
                    advancing.setdefault(mission.category(atom), []).append(nxt)
            # Categories still needed ahead of q (positive atoms on the way to acceptance).
            for q2 in reachable(dfa, q):
                if q2 in blocking:
                    continue
                for atom in outgoing_atoms(dfa, q2):
                    if successor(dfa, q2, (atom,)) not in blocking:
                        pending.add(mission.category(atom))
            pending -= mapped
            for obj in objects:
                if obj.category in banned:
                    forbidden.extend(forbidden_discs(obj, r_visit + FORBIDDEN_MARGIN_M))
            for category, successors in advancing.items():
                v_m = min(values.value[s] for s in successors)
                atoms = [a for a in dfa.atoms if mission.category(a) == category]
                dwell = planned_dwell_s(max(mission.dwell_s(a) for a in atoms), settings)
                for obj in objects:
                    if obj.category != category:
                        continue
                    spot = target_spot(geometry, obj, settings)
                    if spot is None or inside(spot, forbidden):
                        notes.append(f"{category} #{obj.object_id}: no safe reachable spot")
                        continue
                    target = Waypoint(
                        "mission",
                        spot[0],
                        spot[1],
                        self.mission_value(obj, v_m, settings),
                        0.0,
                        f"{category}#{obj.object_id}",
                        dwell,
                        (obj.x_m, obj.y_m),
                    )
                    candidates += self.target_waypoints(
                        obj, target, inputs, geometry, forbidden, settings
                    )
        if self.hints:
            candidates += self._semantic(inputs, geometry, pending, forbidden, settings)
        spots = self.frontiers.fresh(standing_spots(inputs.frontiers_xy_m, geometry), robot)
        candidates += [Waypoint("frontier", x, y, p.v_g, 0.0, "frontier") for x, y in spots]
        if not candidates:
            return PlanDecision((), tuple(forbidden), tuple(notes))
        xy = np.array([[w.x_m, w.y_m] for w in candidates], dtype=np.float64)
        robot_row, pairwise = geometry.distance_step(xy)
        order = self.order(robot_row, pairwise, [w.value for w in candidates], settings)
        plan = tuple(
            Waypoint(w.kind, w.x_m, w.y_m, w.value, cost, w.label, w.dwell_s, w.face_xy_m)
            for j, cost in order
            for w in (candidates[j],)
        )
        return PlanDecision(plan, tuple(forbidden), tuple(notes))

    # -- what a variant may change (the paper's choices here) ---------------------------
    def objects(self, inputs: PlanningInputs, settings: Settings) -> tuple[ObjectNode, ...]:
        """The objects planned with: every prototype of S_k (paper §IV-A)."""
        return inputs.objects

    def mission_value(self, obj: ObjectNode, v_m: float, settings: Settings) -> float:
        """The value of a mission waypoint at ``obj``: v_m of eq. 8."""
        return v_m

    def target_waypoints(
        self,
        obj: ObjectNode,
        target: Waypoint,
        inputs: PlanningInputs,
        geometry: Geometry,
        forbidden: Sequence[Circle],
        settings: Settings,
    ) -> list[Waypoint]:
        """The waypoints for the mission waypoint ``target`` at ``obj``: itself (W_m)."""
        return [target]

    def order(
        self,
        robot_row: npt.NDArray[np.float64],
        pairwise: npt.NDArray[np.float64],
        values: Sequence[float],
        settings: Settings,
    ) -> list[tuple[int, float]]:
        """The plan order: the greedy eq. 10."""
        return greedy_order(robot_row, pairwise, values, settings.planner.gamma_m)

    def _semantic(
        self,
        inputs: PlanningInputs,
        geometry: Geometry,
        pending: set[str],
        forbidden: Sequence[Circle],
        settings: Settings,
    ) -> list[Waypoint]:
        """W_s: clusters of related objects and related rooms for the pending categories."""
        p = settings.planner
        robot = inputs.robot_xy_m
        out: list[Waypoint] = []
        for category in sorted(pending):
            related = set(inputs.related.get(category, ()))
            if not related:
                continue
            members = [o for o in self.objects(inputs, settings) if o.category in related]
            sites: list[tuple[WaypointKind, float, float, float, str]] = []
            for cluster in cluster_objects(members, p.cluster_radius_m):
                cx, cy = centroid(cluster)
                value = (
                    p.semantic_scale * min(p.n_ref, sum(o.confidence for o in cluster)) / p.n_ref
                )
                label = f"{len(cluster)} objects related to {category}"
                sites.append(("semantic_object", cx, cy, value, label))
            for room in inputs.rooms:
                if room.room_type in related:
                    label = f"{room.room_type} for {category}"
                    sites.append(
                        ("semantic_room", room.x_m, room.y_m, p.semantic_scale * p.v_h, label)
                    )
            for kind, x, y, value, label in sites:
                if _near((x, y), self.visited, VISITED_RADIUS_M):
                    continue  # visited without finding it: worth 0 from now on
                spot = geometry.approach_point(x, y, SEMANTIC_SNAP_M)
                if spot is None or inside(spot, forbidden):
                    continue
                if math.hypot(spot[0] - robot[0], spot[1] - robot[1]) < DORMANT_RADIUS_M:
                    # Standing at its spot: the robot has looked from here.
                    self.visited.append((x, y))
                    continue
                out.append(Waypoint(kind, spot[0], spot[1], value, 0.0, label))
        return out


def _near(xy: tuple[float, float], points: Iterable[tuple[float, float]], radius_m: float) -> bool:
    return any(math.hypot(xy[0] - x, xy[1] - y) < radius_m for x, y in points)

"""What the baseline strategies share besides navigation (paper §VI "Baselines"): the
forbidden discs of a DFA state, the categories a mission still needs, frontier waypoints
and semantic waypoints for a chosen set of categories.

They apply the rules of the paper's planner (§IV-C, :mod:`.coexplore`) piece by piece, so
that a baseline differs from it only in what it decides, not in how a waypoint is made:

* forbidden: an atom whose truth alone leads from q_k into a blocking state makes its
  category forbidden; the range r_visit + FORBIDDEN_MARGIN_M of every instance's
  estimated footprint is covered with discs that paths avoid (as in :mod:`.coexplore`);
* frontier waypoints: the mapped frontiers moved to a spot the robot can stand on, those
  it has stood at left dormant (:func:`.base.standing_spots`, :class:`.base.FrontierMemory`);
* semantic waypoints (W_s, eqs. 5-6): clusters of objects related (L_rel) to a category,
  at their confidence-weighted centroid with value min(n_ref, Σc)/n_ref, and related
  rooms at their centre with value v_h; a site visited without the category turning up
  is worth nothing afterwards.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

from common.ltlf.analysis import blocking_states, outgoing_atoms, reachable, successor
from common.ltlf.dfa import StateId
from common.msgs import ObjectNode, WaypointKind
from common.settings import Settings
from services.planner.strategies.base import (
    Circle,
    FrontierMemory,
    Geometry,
    Waypoint,
    forbidden_discs,
    inside,
    standing_spots,
)
from services.planner.strategies.coexplore import (
    SEMANTIC_SNAP_M,
    VISITED_RADIUS_M,
    centroid,
    cluster_objects,
)
from services.planner.strategies.frontier_then_target import DORMANT_RADIUS_M, FORBIDDEN_MARGIN_M
from services.planner.world_model import MissionView, PlanningInputs


def banned_categories(mission: MissionView, q: StateId) -> frozenset[str]:
    """Categories with an atom whose truth alone leads the non-blocking q into a blocking
    state (the rule of :mod:`.coexplore`)."""
    dfa = mission.dfa
    blocking = blocking_states(dfa)
    if q in blocking:
        return frozenset()
    return frozenset(
        mission.category(atom)
        for atom in outgoing_atoms(dfa, q)
        if successor(dfa, q, (atom,)) in blocking
    )


def forbidden_regions(
    mission: MissionView,
    q: StateId,
    objects: Iterable[ObjectNode],
    settings: Settings,
    margin_m: float = FORBIDDEN_MARGIN_M,
) -> tuple[Circle, ...]:
    """The discs covering r_visit + ``margin_m`` [m] around every instance of a banned
    category at q (its estimated footprint's range, :func:`.base.forbidden_discs`)."""
    banned = banned_categories(mission, q)
    radius = settings.mission.r_visit_m + margin_m
    return tuple(d for o in objects if o.category in banned for d in forbidden_discs(o, radius))


def advancing_categories(mission: MissionView, q: StateId) -> dict[str, list[StateId]]:
    """The categories of the atoms on transitions leaving q that do not block, with the
    states they lead to (the next subtasks, without look-ahead)."""
    dfa = mission.dfa
    blocking = blocking_states(dfa)
    out: dict[str, list[StateId]] = {}
    for atom in sorted(outgoing_atoms(dfa, q)):
        nxt = successor(dfa, q, (atom,))
        if nxt != q and nxt not in blocking:
            out.setdefault(mission.category(atom), []).append(nxt)
    return out


def needed_categories(mission: MissionView, q: StateId) -> list[str]:
    """Categories of the atoms that advance some non-blocking state reachable from q, in
    the order the mission declares its atoms (categories only ever avoided are left
    out: the mission never needs to find them)."""
    dfa = mission.dfa
    blocking = blocking_states(dfa)
    needed: set[str] = set()
    for q2 in reachable(dfa, q):
        if q2 in blocking:
            continue
        needed.update(advancing_categories(mission, q2))
    order = [mission.category(a) for a in mission.atom_specs] + sorted(
        mission.category(a) for a in dfa.atoms
    )
    return [c for c in dict.fromkeys(order) if c in needed]


def dwell_for(mission: MissionView, category: str) -> float:
    """The longest dwell τ [s] of the mission's atoms on ``category``."""
    return max(
        (mission.dwell_s(a) for a in mission.dfa.atoms if mission.category(a) == category),
        default=0.0,
    )


def frontier_spots(
    inputs: PlanningInputs, geometry: Geometry, memory: FrontierMemory
) -> list[tuple[float, float]]:
    """The frontier waypoints the robot can stand on and has not yet stood at."""
    return memory.fresh(standing_spots(inputs.frontiers_xy_m, geometry), inputs.robot_xy_m)


class SemanticHints:
    """W_s for a chosen set of categories (eqs. 5-6), remembering the sites visited."""

    def __init__(self) -> None:
        self.visited: list[tuple[float, float]] = []

    def waypoints(
        self,
        inputs: PlanningInputs,
        geometry: Geometry,
        categories: Iterable[str],
        forbidden: Sequence[Circle],
        settings: Settings,
    ) -> list[Waypoint]:
        """Semantic waypoints for ``categories`` (value 0 sites left out)."""
        p = settings.planner
        robot = inputs.robot_xy_m
        out: list[Waypoint] = []
        for category in sorted(set(categories)):
            related = set(inputs.related.get(category, ()))
            if not related:
                continue
            members = [o for o in inputs.objects if o.category in related]
            sites: list[tuple[WaypointKind, float, float, float, str]] = []
            for cluster in cluster_objects(members, p.cluster_radius_m):
                cx, cy = centroid(cluster)
                value = (
                    p.semantic_scale * min(p.n_ref, sum(o.confidence for o in cluster)) / p.n_ref
                )
                sites.append(("semantic_object", cx, cy, value, f"hint for {category}"))
            for room in inputs.rooms:
                if room.room_type in related:
                    sites.append(
                        (
                            "semantic_room",
                            room.x_m,
                            room.y_m,
                            p.semantic_scale * p.v_h,
                            f"room for {category}",
                        )
                    )
            for kind, x, y, value, label in sites:
                if _near((x, y), self.visited, VISITED_RADIUS_M):
                    continue
                spot = geometry.approach_point(x, y, SEMANTIC_SNAP_M)
                if spot is None or inside(spot, forbidden):
                    continue
                if math.hypot(spot[0] - robot[0], spot[1] - robot[1]) < DORMANT_RADIUS_M:
                    self.visited.append((x, y))
                    continue
                out.append(Waypoint(kind, spot[0], spot[1], value, 0.0, label))
        return out


def _near(xy: tuple[float, float], points: Iterable[tuple[float, float]], radius_m: float) -> bool:
    return any(math.hypot(xy[0] - x, xy[1] - y) < radius_m for x, y in points)

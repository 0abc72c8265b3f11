"""A first, simple strategy: go to the nearest frontier until an object that advances the
mission is in the scene graph, then to that object, and dwell.

Mission-aware in the one way that keeps it safe: an atom whose truth would lead the DFA
from q_k into a blocking state (paper §IV-D: "never walk into a state from which the
mission cannot be finished") is forbidden, and its objects become discs of radius
r_visit + margin that the path avoids; atoms that move q_k towards acceptance give the
targets. It is the geometric-exploration baseline of ARCHITECTURE.md §7 (FUEL-like
exploration, LTL execution as soon as a target is known), not the paper's planner.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from common.ltlf.analysis import blocking_states, forbidden_atoms, outgoing_atoms, successor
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
from services.planner.world_model import PlanningInputs

#: Extra clearance [m] kept from forbidden objects beyond r_visit.
FORBIDDEN_MARGIN_M = 0.25
#: ... and the least [m], where the full one closes every way to every waypoint (a
#: forbidden dresser beside the only door of a bedroom): the follower's deviation from
#: the path is a few centimetres on a straight line (``services/planner/node.py``).
NARROW_FORBIDDEN_MARGIN_M = 0.1


def narrowed(forbidden: Sequence[Circle]) -> tuple[Circle, ...]:
    """The forbidden discs with the narrow margin instead of the full one [m]."""
    shrink = FORBIDDEN_MARGIN_M - NARROW_FORBIDDEN_MARGIN_M
    return tuple((x, y, max(0.0, r - shrink)) for x, y, r in forbidden)


#: Slack [s] the base gets beyond the monitor's dwell (see :func:`planned_dwell_s`).
DWELL_SLACK_S = 1.0
#: A frontier waypoint closer than this [m] is where the robot already stands: going
#: there shows nothing new (the lidar looks forward), so farther ones come first.
NEAR_FRONTIER_M = 0.6
#: Frontier waypoints within this distance [m] of a spot the robot has already reached
#: are dormant (the space behind them could not be observed from there).
DORMANT_RADIUS_M = 0.4


def planned_dwell_s(tau_s: float, settings: Settings) -> float:
    """How long [s] a mission waypoint has the robot stay for an atom of dwell ``tau_s``:
    the monitor credits ℓ^λ_τ after τ + ``MissionParams.dwell_margin_s`` of continuous
    presence (paper §III; the margin absorbs the estimate's error), and the base gets
    DWELL_SLACK_S more (3 s over τ with the defaults)."""
    return tau_s + settings.mission.dwell_margin_s + DWELL_SLACK_S


class FrontierThenTarget:
    name = "frontier_then_target"

    def __init__(self) -> None:
        self.frontiers = FrontierMemory(DORMANT_RADIUS_M)

    def decide(
        self, inputs: PlanningInputs, geometry: Geometry, settings: Settings
    ) -> PlanDecision:
        r_visit = settings.mission.r_visit_m
        targets: list[Waypoint] = []
        forbidden: list[Circle] = []
        notes: list[str] = []
        mission = inputs.mission
        if mission is not None:
            dfa, q = mission.dfa, mission.state
            blocking = blocking_states(dfa)
            advancing = [
                atom
                for atom in sorted(outgoing_atoms(dfa, q))
                if successor(dfa, q, (atom,)) not in (q, *blocking)
            ]
            banned_categories = {mission.category(a) for a in forbidden_atoms(dfa, q)}
            for obj in inputs.objects:
                if obj.category in banned_categories:
                    forbidden.extend(forbidden_discs(obj, r_visit + FORBIDDEN_MARGIN_M))
            for atom in advancing:
                category = mission.category(atom)
                for obj in inputs.objects:
                    if obj.category != category:
                        continue
                    spot = target_spot(geometry, obj, settings)
                    if spot is None:
                        notes.append(f"{category} #{obj.object_id}: no reachable spot near it")
                        continue
                    if inside(spot, forbidden):
                        notes.append(f"{category} #{obj.object_id}: next to a forbidden object")
                        continue
                    targets.append(
                        Waypoint(
                            kind="mission",
                            x_m=spot[0],
                            y_m=spot[1],
                            value=settings.planner.v_max,
                            cost=0.0,
                            label=f"{atom}:{category}#{obj.object_id}",
                            dwell_s=planned_dwell_s(mission.dwell_s(atom), settings),
                        )
                    )
        spots = self.frontiers.fresh(
            standing_spots(inputs.frontiers_xy_m, geometry), inputs.robot_xy_m
        )
        frontiers = [
            Waypoint(
                kind="frontier",
                x_m=x,
                y_m=y,
                value=settings.planner.v_g,
                cost=0.0,
                label="frontier",
            )
            for x, y in spots
        ]
        by_distance = self._by_distance(frontiers, geometry)
        far_first = [w for w in by_distance if w.cost >= NEAR_FRONTIER_M] + [
            w for w in by_distance if w.cost < NEAR_FRONTIER_M
        ]
        ordered = self._by_distance(targets, geometry) + far_first
        return PlanDecision(tuple(ordered), tuple(forbidden), tuple(notes))

    @staticmethod
    def _by_distance(candidates: list[Waypoint], geometry: Geometry) -> list[Waypoint]:
        if not candidates:
            return []
        xy = np.array([[w.x_m, w.y_m] for w in candidates], dtype=np.float64)
        dist = geometry.robot_distances(xy)
        order = sorted(range(len(candidates)), key=lambda i: (dist[i], i))
        return [
            Waypoint(w.kind, w.x_m, w.y_m, w.value, float(dist[i]), w.label, w.dwell_s)
            for i in order
            if np.isfinite(dist[i])
            for w in (candidates[i],)
        ]

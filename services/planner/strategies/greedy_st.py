"""Greedy ST (paper §VI "Baselines"): exploration and the next subtasks scored together,
myopically, at every planning stage; the best one is executed.

Source: Xu et al. 2022 (the paper's reference ``xu2022framework``): exploration actions
and subtask actions scored on one value-minus-cost scale, the best executed, the choice
made again as the map grows.

Adapted to LTLf missions: the subtasks are the atoms on the transitions leaving the
current DFA state q_k that do not lead into a blocking state (that one-step check also
gives the forbidden discs every method keeps); each instance of their categories is a
waypoint of value v_max, whatever follows it. Exploration is the frontier waypoints
(v_g) and the semantic waypoints (eqs. 5-6) of the next subtasks' categories not yet
found. Every waypoint is scored d(p_k, w) - γ v(w) (eq. 9 from the robot) and the best
is executed. Unlike the paper's planner there is no look-ahead: no r(q'), no b(q'), no
-Λ, so the robot may commit to a branch of a disjunction whose remaining objects are
absent, and hints for later stages are not followed.
"""

from __future__ import annotations

import numpy as np

from common.settings import Settings
from services.planner.strategies.base import (
    FrontierMemory,
    Geometry,
    PlanDecision,
    Waypoint,
    inside,
    target_spot,
)
from services.planner.strategies.exploration import (
    SemanticHints,
    advancing_categories,
    dwell_for,
    forbidden_regions,
    frontier_spots,
)
from services.planner.strategies.frontier_then_target import DORMANT_RADIUS_M, planned_dwell_s
from services.planner.world_model import PlanningInputs


class GreedySt:
    """The best-scoring of exploration and next-subtask waypoints, every stage."""

    name = "greedy_st"

    def __init__(self) -> None:
        self.frontiers = FrontierMemory(DORMANT_RADIUS_M)
        self.hints = SemanticHints()

    def decide(
        self, inputs: PlanningInputs, geometry: Geometry, settings: Settings
    ) -> PlanDecision:
        p = settings.planner
        mission = inputs.mission
        candidates: list[Waypoint] = []
        forbidden: tuple[tuple[float, float, float], ...] = ()
        notes: list[str] = []
        if mission is not None:
            q = mission.state
            forbidden = forbidden_regions(mission, q, inputs.objects, settings)
            subtasks = advancing_categories(mission, q)
            mapped = {o.category for o in inputs.objects}
            for obj in inputs.objects:
                if obj.category not in subtasks:
                    continue
                spot = target_spot(geometry, obj, settings)
                if spot is None or inside(spot, forbidden):
                    notes.append(f"{obj.category} #{obj.object_id}: no safe reachable spot")
                    continue
                dwell = planned_dwell_s(dwell_for(mission, obj.category), settings)
                label = f"{obj.category}#{obj.object_id}"
                candidates.append(Waypoint("mission", spot[0], spot[1], p.v_max, 0.0, label, dwell))
            unseen = [c for c in subtasks if c not in mapped]
            candidates += self.hints.waypoints(inputs, geometry, unseen, forbidden, settings)
        spots = frontier_spots(inputs, geometry, self.frontiers)
        candidates += [Waypoint("frontier", x, y, p.v_g, 0.0, "frontier") for x, y in spots]
        if not candidates:
            return PlanDecision((), forbidden, tuple(notes))
        dist = geometry.robot_distances(np.array([[w.x_m, w.y_m] for w in candidates]))
        scored = sorted(
            (float(dist[j]) - p.gamma_m * w.value, j)
            for j, w in enumerate(candidates)
            if np.isfinite(dist[j])
        )
        plan = tuple(
            Waypoint(w.kind, w.x_m, w.y_m, w.value, score, w.label, w.dwell_s)
            for score, j in scored
            for w in (candidates[j],)
        )
        return PlanDecision(plan, forbidden, tuple(notes))

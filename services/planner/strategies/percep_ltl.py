"""Percep-LTL (paper §VI "Baselines"): search guided by the object of the current mission
stage until it is found, then that stage, then the next.

Source: Kantaros, Kalluraya, Jin & Pappas, "Perception-Based Temporal Logic Planning in
Uncertain Semantic Maps", IEEE T-RO 2022: the automaton is pruned of the transitions
that lead to blocking states, the next DFA state is the one on a shortest way to
acceptance, and the robot plans for the symbol of that one transition at a time,
re-planning when the map changes.

Adapted to LTLf missions and our scene graph: at q_k the candidate stages are the atoms
on transitions leaving q_k into non-blocking states q' from which acceptance is possible;
the current stage is the category (or, on a tie, the categories) whose q' has the least
r(q') on the whole automaton (one-object symbols), so it is non-myopic about blocking
states, as the pruning makes it, yet one stage at a time. When an instance of a current
stage category is in the scene graph, its mission waypoints are the plan (nearest
first). Otherwise the robot explores guided by that category alone: the semantic
waypoints (eqs. 5-6) of the stage categories and the frontier waypoints, ordered by
eq. 10 (the reference's uncertain semantic map becomes our VLM evidence). Later stages'
objects and hints are never targeted before the stage is done. The forbidden discs are
those of every method.
"""

from __future__ import annotations

import math

import numpy as np

from common.ltlf.analysis import INF, distance_to_accept
from common.ltlf.mission_file import one_object_symbols
from common.msgs import MissionSpec
from common.settings import Settings
from services.planner.strategies.base import (
    FrontierMemory,
    Geometry,
    PlanDecision,
    Waypoint,
    inside,
    target_spot,
)
from services.planner.strategies.coexplore import greedy_order
from services.planner.strategies.exploration import (
    SemanticHints,
    advancing_categories,
    dwell_for,
    forbidden_regions,
    frontier_spots,
)
from services.planner.strategies.frontier_then_target import DORMANT_RADIUS_M, planned_dwell_s
from services.planner.world_model import MissionView, PlanningInputs


def current_stage(mission: MissionView) -> frozenset[str]:
    """The categories of the current stage at q_k (see the module docstring)."""
    dfa = mission.dfa
    if set(mission.atom_specs) == set(dfa.atoms):
        spec = MissionSpec(name="", formula="true", atoms=mission.atom_specs)
        symbols = one_object_symbols(spec, {a: mission.dwell_s(a) for a in mission.atom_specs})
        r = distance_to_accept(dfa, symbols=symbols)
    else:
        r = distance_to_accept(dfa, max_true=1)
    options = {
        category: min(r[s] for s in states)
        for category, states in advancing_categories(mission, mission.state).items()
    }
    options = {c: d for c, d in options.items() if d != INF}
    if not options:
        return frozenset()
    best = min(options.values())
    return frozenset(c for c, d in options.items() if d == best)


class PercepLtl:
    """The current stage's object, searched for until found, then reached."""

    name = "percep_ltl"

    def __init__(self) -> None:
        self.frontiers = FrontierMemory(DORMANT_RADIUS_M)
        self.hints = SemanticHints()

    def decide(
        self, inputs: PlanningInputs, geometry: Geometry, settings: Settings
    ) -> PlanDecision:
        p = settings.planner
        mission = inputs.mission
        if mission is None:
            return PlanDecision((), (), ("waiting for the mission",))
        q = mission.state
        forbidden = forbidden_regions(mission, q, inputs.objects, settings)
        stage = current_stage(mission)
        note = f"stage: {', '.join(sorted(stage)) or 'none'}"
        targets: list[Waypoint] = []
        for obj in inputs.objects:
            if obj.category not in stage:
                continue
            spot = target_spot(geometry, obj, settings)
            if spot is None or inside(spot, forbidden):
                continue
            dwell = planned_dwell_s(dwell_for(mission, obj.category), settings)
            label = f"{obj.category}#{obj.object_id}"
            targets.append(Waypoint("mission", spot[0], spot[1], p.v_max, 0.0, label, dwell))
        spots = frontier_spots(inputs, geometry, self.frontiers)
        frontiers = [Waypoint("frontier", x, y, p.v_g, 0.0, "frontier") for x, y in spots]
        if targets:
            dist = geometry.robot_distances(np.array([[w.x_m, w.y_m] for w in targets]))
            plan = tuple(
                Waypoint(w.kind, w.x_m, w.y_m, w.value, float(dist[j]), w.label, w.dwell_s)
                for j in sorted(range(len(targets)), key=lambda k: (dist[k], k))
                if math.isfinite(dist[j])
                for w in (targets[j],)
            )
            if plan:
                # The frontiers stay listed after the stage's targets: exploration is
                # not over (the mission monitor reads that from the plan).
                return PlanDecision((*plan, *frontiers), forbidden, (note,))
        candidates = self.hints.waypoints(inputs, geometry, stage, forbidden, settings)
        candidates += frontiers
        if not candidates:
            return PlanDecision((), forbidden, (note,))
        xy = np.array([[w.x_m, w.y_m] for w in candidates], dtype=np.float64)
        robot_row, pairwise = geometry.distance_step(xy)
        order = greedy_order(robot_row, pairwise, [w.value for w in candidates], p.gamma_m)
        plan = tuple(
            Waypoint(w.kind, w.x_m, w.y_m, w.value, cost, w.label, w.dwell_s)
            for j, cost in order
            for w in (candidates[j],)
        )
        return PlanDecision(plan, forbidden, (note,))

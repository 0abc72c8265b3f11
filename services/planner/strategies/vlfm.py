"""VLFM+P (paper §VI "Baselines"): semantic search for one mission category at a time,
then LTL planning on the scene graph it produced.

Source: Yokoyama, Ha, Batra, Wang & Bucher, "VLFM: Vision-Language Frontier Maps for
Zero-Shot Semantic Navigation", ICRA 2024: a value map built from the
vision-language model's evidence for the target, a value per frontier read from it, the
frontier of highest value pursued, and a hysteresis that keeps the frontier being
pursued as long as its value has not fallen by more than 0.01 (the published policy's
``_get_best_frontier``), so that the robot does not oscillate between frontiers.

Adapted to LTLf missions and our scene graph: the mission's categories that some stage
needs (:func:`.exploration.needed_categories`; a category that is only ever avoided is
not searched) are searched one at a time, in the order the mission declares them,
skipping those already in the scene graph. The value map for the current category λ is
read from the same VLM evidence every method gets: each object of a category related to
λ (L_rel) contributes its confidence c_o, each room of a related type v_h, spread with
a Gaussian of VALUE_SIGMA_M around it; a frontier's value is the largest contribution
at its spot (VLFM's BLIP-2 similarity is a per-view score, ours a per-object one; both
peak where the evidence is). Ties go to the nearer frontier. VLFM's cyclic-goal
suppression is left out: frontiers the robot has stood at are dormant (as for every
method), which removes the cycles it guards against. The search is mission-agnostic
about avoidance, as VLFM is: no forbidden discs while searching. Once every needed
category is in the scene graph, or no frontier remains (latched), the "+P" stage plans
the LTL tour of :mod:`.tour` on the *estimated* scene graph and executes it. Objects seen
from afar may lie beyond the known free space, where our navigation does not go (VLFM's
point-goal policy does); while that leaves no tour, the robot heads for the frontier
nearest to them, keeping clear of the forbidden regions.
"""

from __future__ import annotations

import math

import numpy as np

from common.settings import Settings
from services.planner.strategies.base import (
    Circle,
    FrontierMemory,
    Geometry,
    PlanDecision,
    Waypoint,
    inside,
    target_spot,
)
from services.planner.strategies.exploration import (
    forbidden_regions,
    frontier_spots,
    needed_categories,
)
from services.planner.strategies.frontier_then_target import DORMANT_RADIUS_M
from services.planner.strategies.tour import TourCache, tour_decision
from services.planner.world_model import MissionView, PlanningInputs

#: Spread [m] of one piece of evidence over the value map.
VALUE_SIGMA_M = 2.0
#: Keep pursuing the last frontier while its value has not fallen more than this.
HYSTERESIS = 0.01
#: A frontier within this distance [m] of the last one pursued is that frontier (VLFM:
#: 0.5 m; frontier waypoints here move with the map by a little more).
SAME_FRONTIER_M = 0.75


def frontier_values(
    inputs: PlanningInputs, spots: list[tuple[float, float]], category: str, settings: Settings
) -> list[float]:
    """The value map for ``category`` read at each frontier spot (see the module
    docstring)."""
    related = set(inputs.related.get(category, ()))
    evidence = [(o.x_m, o.y_m, o.confidence) for o in inputs.objects if o.category in related]
    evidence += [
        (r.x_m, r.y_m, settings.planner.semantic_scale * settings.planner.v_h)
        for r in inputs.rooms
        if r.room_type in related
    ]
    out = []
    for x, y in spots:
        value = 0.0
        for ex, ey, weight in evidence:
            d2 = (x - ex) ** 2 + (y - ey) ** 2
            value = max(value, weight * math.exp(-d2 / (2.0 * VALUE_SIGMA_M**2)))
        out.append(value)
    return out


class VlfmP:
    """One category at a time on a value map of frontiers, then the LTL tour."""

    name = "vlfm"

    def __init__(self) -> None:
        self.frontiers = FrontierMemory(DORMANT_RADIUS_M)
        self.searched = False
        self.tours = TourCache()
        self.target: str | None = None
        self.last: tuple[float, float] | None = None
        self.last_value = 0.0

    def decide(
        self, inputs: PlanningInputs, geometry: Geometry, settings: Settings
    ) -> PlanDecision:
        mission = inputs.mission
        if mission is None:
            return PlanDecision((), (), ("waiting for the mission",))
        if not self.searched:
            mapped = {o.category for o in inputs.objects}
            missing = [c for c in needed_categories(mission, mission.state) if c not in mapped]
            spots = frontier_spots(inputs, geometry, self.frontiers)
            if missing and spots:
                decision = self._search(inputs, geometry, missing[0], spots, settings)
                if decision is not None:
                    return decision
            self.searched = True
        forbidden = forbidden_regions(mission, mission.state, inputs.objects, settings)
        tour = self.tours.get(mission, inputs.objects, geometry, settings)
        if tour is None:
            approach = self._approach(inputs, geometry, mission, forbidden, settings)
            if approach is not None:
                return approach
        return tour_decision(tour, mission, forbidden, settings)

    def _approach(
        self,
        inputs: PlanningInputs,
        geometry: Geometry,
        mission: MissionView,
        forbidden: tuple[Circle, ...],
        settings: Settings,
    ) -> PlanDecision | None:
        """No tour yet although every category was seen: objects seen from afar may lie
        beyond the known free space. Go to the frontier nearest to the mission objects
        with no reachable spot, as VLFM heads for a detected target (None: nothing left
        to explore, the tour's verdict stands)."""
        needed = set(needed_categories(mission, mission.state))
        far = [
            o
            for o in inputs.objects
            if o.category in needed and target_spot(geometry, o, settings) is None
        ]
        spots = [
            s for s in frontier_spots(inputs, geometry, self.frontiers) if not inside(s, forbidden)
        ]
        if not far or not spots:
            return None
        dist = geometry.robot_distances(np.array(spots, dtype=np.float64))
        gap = [min(math.dist(s, (o.x_m, o.y_m)) for o in far) for s in spots]
        ranked = sorted(
            (j for j in range(len(spots)) if np.isfinite(dist[j])), key=lambda j: (gap[j], j)
        )
        if not ranked:
            return None
        plan = tuple(
            Waypoint(
                "frontier",
                spots[j][0],
                spots[j][1],
                settings.planner.v_g,
                float(dist[j]),
                "frontier towards a seen target",
            )
            for j in ranked
        )
        return PlanDecision(
            plan, forbidden, ("every category seen; approaching the unreached ones",)
        )

    def _search(
        self,
        inputs: PlanningInputs,
        geometry: Geometry,
        category: str,
        spots: list[tuple[float, float]],
        settings: Settings,
    ) -> PlanDecision | None:
        """The frontiers by value for ``category``, the pursued one first (None when
        none is reachable: the search is over)."""
        if category != self.target:
            self.target, self.last, self.last_value = category, None, 0.0
        values = frontier_values(inputs, spots, category, settings)
        dist = geometry.robot_distances(np.array(spots, dtype=np.float64))
        ranked = sorted(
            (j for j in range(len(spots)) if np.isfinite(dist[j])),
            key=lambda j: (-values[j], dist[j], j),
        )
        if not ranked:
            return None
        chosen = ranked[0]
        if self.last is not None:
            last = self.last
            near = [j for j in ranked if math.dist(spots[j], last) <= SAME_FRONTIER_M]
            if near:
                current = min(near, key=lambda j: math.dist(spots[j], last))
                if values[current] + HYSTERESIS > self.last_value:
                    chosen = current
        self.last, self.last_value = spots[chosen], values[chosen]
        order = [chosen] + [j for j in ranked if j != chosen]
        plan = tuple(
            Waypoint(
                "frontier",
                spots[j][0],
                spots[j][1],
                values[j],
                float(dist[j]),
                f"frontier for {category}",
            )
            for j in order
        )
        return PlanDecision(plan, (), (f"searching for {category}",))

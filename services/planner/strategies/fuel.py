"""FUEL+P (paper §VI "Baselines"): exhaustive geometric exploration, then LTL planning on
the scene graph it produced.

Source: Zhou, Zhang, Chen & Shen, "FUEL: Fast UAV Exploration using Incremental
Frontier Structure and Hierarchical Planning", IEEE RA-L 2021, its global exploration
tour: the frontier clusters ordered by an open asymmetric TSP from the robot over
path lengths, its first cluster visited next, the tour solved again as frontiers change.

Adapted: the frontier clusters are the mapping service's frontier waypoints moved to a
spot the robot can stand on (those it has stood at stay dormant, as for every method);
the tour is an open TSP over geodesic distances on M_k from the robot, solved by nearest
neighbour and improved with 2-opt (FUEL hands the ATSP to an LKH solver; on the tens of
frontiers of a house 2-opt comes close and keeps the baseline dependency-free). Exploration is
mission-agnostic, as in FUEL: no waypoint serves the mission and no forbidden disc is
kept while a frontier remains, which is why this method walks into avoided objects.
Once no frontier remains (latched: exploration is over), the "+P" stage plans the LTL
tour of :mod:`.tour` on the *estimated* scene graph and executes it like Known map.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from common.settings import Settings
from services.planner.strategies.base import FrontierMemory, Geometry, PlanDecision, Waypoint
from services.planner.strategies.exploration import forbidden_regions, frontier_spots
from services.planner.strategies.frontier_then_target import DORMANT_RADIUS_M
from services.planner.strategies.tour import TourCache, tour_decision
from services.planner.world_model import PlanningInputs

FloatArray = npt.NDArray[np.float64]


def open_tour(robot_row: FloatArray, pairwise: FloatArray) -> list[int]:
    """An open path from the robot through every reachable point, short by nearest
    neighbour then 2-opt (indices into the points; unreachable ones left out)."""
    left = {j for j in range(robot_row.shape[0]) if np.isfinite(robot_row[j])}
    order: list[int] = []
    while left:
        row = robot_row if not order else pairwise[order[-1]]
        j = min(left, key=lambda k: (row[k], k))
        if not np.isfinite(row[j]):
            break
        order.append(j)
        left.discard(j)

    def leg(a: int, b: int) -> float:
        return float(robot_row[b] if a < 0 else pairwise[a, b])

    improved = True
    while improved:
        improved = False
        for i in range(len(order) - 1):
            a = order[i - 1] if i > 0 else -1
            for k in range(i + 1, len(order)):
                # Reverse order[i..k]: legs (a, o_i) and (o_k, next) become (a, o_k), (o_i, next).
                before = leg(a, order[i]) + (
                    leg(order[k], order[k + 1]) if k + 1 < len(order) else 0
                )
                after = leg(a, order[k]) + (
                    leg(order[i], order[k + 1]) if k + 1 < len(order) else 0
                )
                if after < before - 1e-9:
                    order[i : k + 1] = reversed(order[i : k + 1])
                    improved = True
    return order


class FuelP:
    """Frontier tour until none remains, then the LTL tour on the estimated scene graph."""

    name = "fuel"

    def __init__(self) -> None:
        self.frontiers = FrontierMemory(DORMANT_RADIUS_M)
        self.explored = False
        self.tours = TourCache()

    def decide(
        self, inputs: PlanningInputs, geometry: Geometry, settings: Settings
    ) -> PlanDecision:
        if not self.explored:
            spots = frontier_spots(inputs, geometry, self.frontiers)
            order: list[int] = []
            if spots:
                robot_row, pairwise = geometry.distance_step(np.array(spots, dtype=np.float64))
                order = open_tour(robot_row, pairwise)
            if order:
                v_g = settings.planner.v_g
                plan = tuple(
                    Waypoint("frontier", spots[j][0], spots[j][1], v_g, 0.0, "frontier tour")
                    for j in order
                )
                return PlanDecision(plan, (), ("exploring: frontier tour",))
            self.explored = True
        mission = inputs.mission
        if mission is None:
            return PlanDecision((), (), ("explored; waiting for the mission",))
        forbidden = forbidden_regions(mission, mission.state, inputs.objects, settings)
        tour = self.tours.get(mission, inputs.objects, geometry, settings)
        return tour_decision(tour, mission, forbidden, settings)

"""FUEL+P: mission-agnostic exploration along a frontier tour until no frontier remains,
then the LTL tour on the estimated scene graph."""

from __future__ import annotations

import itertools
from collections.abc import Sequence

import numpy as np
import pytest

from services.planner.strategies.fuel import FuelP, open_tour
from tests.services.planner.baseline_fixtures import decide, mission, obj, stage

AVOID = mission("F(a & F b) & G !c", {"a": "fridge", "b": "bed", "c": "sofa"}, {"c": 0.0})
OBJECTS = (obj(1, "fridge", 6.0, 1.0), obj(2, "bed", 7.5, 5.0), obj(3, "sofa", 3.0, 3.0))


def test_no_mission_waypoint_while_a_frontier_remains() -> None:
    fuel = FuelP()
    decision = decide(fuel, stage(AVOID, OBJECTS, frontiers=((8.5, 3.0), (4.5, 5.5))))
    assert decision.waypoints and all(w.kind == "frontier" for w in decision.waypoints)
    # Mission-agnostic: not even the sofa is kept clear of while exploring.
    assert decision.forbidden == ()
    done = decide(fuel, stage(AVOID, OBJECTS, frontiers=()))
    assert [w.label for w in done.waypoints] == ["fridge#1", "bed#2"]
    assert done.forbidden
    # Exploration is over for good: a frontier appearing later is not followed.
    again = decide(fuel, stage(AVOID, OBJECTS, frontiers=((8.5, 3.0),)))
    assert again.next is not None and again.next.kind == "mission"


def test_an_infeasible_mission_ends_with_an_empty_plan() -> None:
    fuel = FuelP()
    decision = decide(fuel, stage(AVOID, OBJECTS[:1], frontiers=()))
    assert decision.waypoints == () and "no tour" in decision.notes[0]


def test_the_frontier_tour_is_a_short_open_path() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        pts = rng.uniform(0, 10, size=(6, 2))
        robot = np.array([5.0, 5.0])
        row = np.hypot(*(pts - robot).T)
        pair = np.hypot(pts[:, None, 0] - pts[None, :, 0], pts[:, None, 1] - pts[None, :, 1])
        order = open_tour(row, pair)
        assert sorted(order) == list(range(6))

        best = min(_length(row, pair, p) for p in itertools.permutations(range(6)))
        assert _length(row, pair, order) <= 1.25 * best
        greedy = [int(np.argmin(row))]
        while len(greedy) < 6:
            rest = [j for j in range(6) if j not in greedy]
            greedy.append(min(rest, key=lambda j: pair[greedy[-1], j]))
        assert _length(row, pair, order) <= _length(row, pair, greedy) + 1e-9
    line = open_tour(
        np.array([3.0, 1.0, 2.0, np.inf]),
        np.abs(np.subtract.outer([3, 1, 2, 9], [3, 1, 2, 9])).astype(float),
    )
    assert line == [1, 2, 0]


def _length(row: np.ndarray, pair: np.ndarray, seq: Sequence[int]) -> float:
    return float(row[seq[0]] + sum(pair[a, b] for a, b in itertools.pairwise(seq)))


def test_the_robot_follows_the_first_frontier_of_the_tour() -> None:
    decision = decide(FuelP(), stage(AVOID, (), frontiers=((2.0, 5.5), (8.5, 0.5), (3.0, 5.5))))
    assert [round(w.x_m) for w in decision.waypoints] == [2, 3, 8]
    assert decision.next is not None and decision.next.value == pytest.approx(0.1)

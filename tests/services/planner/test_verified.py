"""coexplore_verified: retired objects gone, belief-valued targets, look-again, 2-opt."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from common.msgs import ObjectNode
from common.settings import Settings
from services.planner.geometry import PlanningGeometry
from services.planner.strategies.coexplore import CoExplore, greedy_order
from services.planner.strategies.verified import (
    CoExploreVerified,
    line_of_sight,
    plan_latency,
    two_opt,
)
from tests.services.planner.test_coexplore import room_map, stage

VERIFIED = Settings(strategy="coexplore_verified")


def fridge(i: int, x: float, y: float, belief: float, retired: bool = False) -> ObjectNode:
    return ObjectNode(
        object_id=i,
        category="fridge",
        x_m=x,
        y_m=y,
        confidence=0.9,
        times_seen=1,
        existence=belief,
        retired=retired,
    )


def decide(strategy: CoExplore, objects: tuple[ObjectNode, ...], settings: Settings = VERIFIED):  # type: ignore[no-untyped-def]
    inputs = stage(objects)
    geometry = PlanningGeometry(inputs.cells, inputs.info, inputs.robot_xy_m, settings)
    return strategy.decide(inputs, geometry, settings)


def test_retired_objects_give_no_waypoint() -> None:
    decision = decide(CoExploreVerified(), (fridge(1, 4.0, 1.0, 0.05, retired=True),))
    assert all(w.kind not in ("mission", "look") for w in decision.waypoints)
    # the paper's strategy still goes there
    paper = decide(CoExplore(), (fridge(1, 4.0, 1.0, 0.05, retired=True),), Settings())
    assert paper.next is not None and paper.next.kind == "mission"


def test_a_target_is_worth_its_belief_and_the_robot_faces_it() -> None:
    decision = decide(CoExploreVerified(), (fridge(1, 4.0, 1.0, 0.9),))
    (target,) = [w for w in decision.waypoints if w.kind == "mission"]
    assert target.value == pytest.approx(0.9 * 1.0)
    assert target.face_xy_m == (4.0, 1.0)
    off = VERIFIED.model_copy(
        update={"verification": VERIFIED.verification.model_copy(update={"belief_values": False})}
    )
    (plain,) = [
        w
        for w in decide(CoExploreVerified(), (fridge(1, 4.0, 1.0, 0.9),), off).waypoints
        if w.kind == "mission"
    ]
    assert plain.value == pytest.approx(1.0)


def test_the_confirmed_of_two_targets_goes_first() -> None:
    # the doubted one is nearer; the confirmed one is worth more than the 0.4 m it adds
    # (without look-again, which would first turn to look at the doubted one from here)
    objects = (fridge(1, 3.0, 3.5, 0.5), fridge(2, 3.4, 0.6, 0.99))
    no_look = VERIFIED.model_copy(
        update={"verification": VERIFIED.verification.model_copy(update={"look_again": False})}
    )
    first = decide(CoExploreVerified(), objects, no_look).next
    assert first is not None and first.label == "fridge#2"
    paper = decide(CoExplore(), objects, Settings()).next
    assert paper is not None and paper.label == "fridge#1"


def test_a_far_doubted_target_is_looked_at_from_nearer_first() -> None:
    # robot at (1, 2.5); the fridge 4.5 m away in the open room: a viewpoint 2.4 m from it
    # is about half the trip
    strategy = CoExploreVerified()
    decision = decide(strategy, (fridge(1, 5.5, 2.5, 0.6),))
    looks = [w for w in decision.waypoints if w.kind == "look"]
    assert len(looks) == 1
    look = looks[0]
    assert look.face_xy_m == (5.5, 2.5) and look.dwell_s > 0
    assert np.hypot(look.x_m - 5.5, look.y_m - 2.5) <= 2.5
    assert decision.next is not None and decision.next.kind == "look"
    # confirmed: no more looking
    confirmed = decide(CoExploreVerified(), (fridge(1, 5.5, 2.5, 0.95),))
    assert all(w.kind != "look" for w in confirmed.waypoints)


def test_line_of_sight_on_the_grid() -> None:
    cells, info = room_map()
    origin = (info.origin_x_m, info.origin_y_m)
    assert line_of_sight(cells, origin, 0.05, (1.0, 1.0), (5.0, 1.0), 0.3)
    assert not line_of_sight(cells, origin, 0.05, (1.0, 1.0), (8.0, 1.0), 0.3)  # wall at 6.5 m


def test_two_opt_never_worsens_and_finds_the_best_small_order() -> None:
    rng = np.random.default_rng(3)
    for _ in range(20):
        pts = rng.uniform(0, 10, size=(6, 2))
        robot = np.array([5.0, 5.0])
        robot_row = np.hypot(*(pts - robot).T)
        pairwise = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
        values = list(rng.uniform(0.1, 1.0, size=6))
        greedy = [j for j, _ in greedy_order(robot_row, pairwise, values, 4.0)]
        better = two_opt(greedy, robot_row, pairwise, values, window=6)
        assert sorted(better) == sorted(greedy)
        before = plan_latency(greedy, robot_row, pairwise, values)
        after = plan_latency(better, robot_row, pairwise, values)
        assert after <= before + 1e-9
    # on four points 2-opt from a bad start reaches the optimum of this instance
    robot_row = np.array([1.0, 2.0, 3.0, 4.0])
    pairwise = np.abs(np.subtract.outer(np.arange(1.0, 5.0), np.arange(1.0, 5.0)))
    values = [1.0, 1.0, 1.0, 1.0]
    best = min(
        itertools.permutations(range(4)),
        key=lambda o: plan_latency(o, robot_row, pairwise, values),
    )
    assert two_opt([3, 2, 1, 0], robot_row, pairwise, values, 4) == list(best)


def test_at_a_doubted_target_the_robot_steps_back_to_see_it_whole() -> None:
    # the robot 1 m from a doubted fridge: its dwell spot is nearer than any viewpoint, but
    # from there the camera sees only part of it; a viewpoint 1.5-2.4 m away is offered
    decision = decide(CoExploreVerified(), (fridge(1, 2.0, 2.5, 0.73),))
    looks = [w for w in decision.waypoints if w.kind == "look"]
    assert len(looks) == 1
    assert 1.25 <= np.hypot(looks[0].x_m - 2.0, looks[0].y_m - 2.5) <= 2.6


def test_a_look_waypoint_never_reached_gives_way_to_its_target() -> None:
    from services.planner.strategies.verified import LOOK_GIVE_UP_CYCLES

    strategy = CoExploreVerified()
    objects = (fridge(1, 5.5, 2.5, 0.6),)
    kinds = [
        {w.kind for w in decide(strategy, objects).waypoints}
        for _ in range(LOOK_GIVE_UP_CYCLES + 1)
    ]
    assert "look" in kinds[0] and "mission" not in kinds[0]
    assert "mission" in kinds[-1] and "look" not in kinds[-1]

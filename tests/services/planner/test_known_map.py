"""Known map: the tour on the ground truth, which only it is given, executed through the
estimated scene graph like every other method."""

from __future__ import annotations

import argparse
import math

import numpy as np

from common.msgs import Pose2D
from common.polygon import polygon_distances
from common.world.fixtures import two_room_house
from services.planner import node
from services.planner.geometry import PlanningGeometry
from services.planner.strategies.known_map import LOOK_AFTER_S, KnownMap, Oracle
from services.planner.world_model import PlanningInputs
from tests.services.planner.baseline_fixtures import SETTINGS, mission, obj

HOUSE = two_room_house()
ORACLE = Oracle.from_house(HOUSE, SETTINGS.mission.r_visit_m)
FRIDGE = next(o for o in HOUSE.objects if o.category == "fridge")
FIND = mission("F a", {"a": "fridge"})


def step(strategy: KnownMap, view, robot=(1.5, 1.8), seen=()):  # type: ignore[no-untyped-def]
    """One planning stage as the node runs it for an oracle strategy: the geometry of
    the true map, the estimated objects as perception has them."""
    inputs = PlanningInputs(
        pose=Pose2D(x_m=robot[0], y_m=robot[1], yaw_rad=0.0),
        cells=np.full_like(ORACLE.cells, -1),
        info=ORACLE.info,
        frontiers_xy_m=np.zeros((0, 2)),
        objects=tuple(seen),
        mission=view,
    )
    geometry = PlanningGeometry(ORACLE.cells, ORACLE.info, robot, SETTINGS)
    return strategy.decide(inputs, geometry, SETTINGS)


def test_the_oracle_is_the_true_house() -> None:
    assert [(o.category, o.x_m, o.y_m) for o in ORACLE.objects] == [
        (o.category, o.x_m, o.y_m) for o in HOUSE.objects
    ]
    assert np.array_equal(ORACLE.cells == 100, HOUSE.occupancy)


def test_it_heads_for_the_true_object_before_perception_has_seen_it() -> None:
    decision = step(KnownMap(ORACLE), FIND)
    first = decision.next
    assert first is not None and first.kind == "mission" and first.label.startswith("fridge")
    gap = polygon_distances(np.array([[first.x_m, first.y_m]]), FRIDGE.footprint)[0]
    assert gap <= SETTINGS.mission.r_visit_m
    assert first.dwell_s > 5.0


def test_the_waypoint_moves_to_the_perceived_instance() -> None:
    strategy = KnownMap(ORACLE)
    seen = (obj(7, "fridge", 7.3, 0.9),)
    first = step(strategy, FIND, seen=seen).next
    assert first is not None
    assert math.hypot(first.x_m - 7.3, first.y_m - 0.9) <= SETTINGS.mission.r_visit_m
    # A hallucinated fridge elsewhere does not change the plan: the truth does.
    ghost = (obj(8, "fridge", 1.0, 1.0),)
    first = step(strategy, FIND, seen=ghost).next
    assert first is not None
    gap = polygon_distances(np.array([[first.x_m, first.y_m]]), FRIDGE.footprint)[0]
    assert gap <= SETTINGS.mission.r_visit_m


def test_an_infeasible_mission_is_reported_not_attempted() -> None:
    absent = mission("F a", {"a": "bed"})
    decision = step(KnownMap(ORACLE), absent)
    assert decision.waypoints == () and "no tour" in decision.notes[0]
    # Never near the counter top: the fridge is still reachable past its range on the
    # true map (as the benchmark's feasibility check finds), and the tour keeps clear.
    avoid = mission("F a & G !c", {"a": "fridge", "c": "counter top"}, {"c": 0.0})
    decision = step(KnownMap(ORACLE), avoid)
    first = decision.next
    assert first is not None and decision.forbidden
    counter = next(o for o in HOUSE.objects if o.category == "counter top")
    path = PlanningGeometry(ORACLE.cells, ORACLE.info, (1.5, 1.8), SETTINGS).path_to(
        first.x_m, first.y_m, decision.forbidden
    )
    assert path is not None
    assert polygon_distances(path, counter.footprint).min() > SETTINGS.mission.r_visit_m


def test_standing_at_an_unseen_target_it_looks_from_another_side() -> None:
    strategy = KnownMap(ORACLE)
    spot = step(strategy, FIND).next
    assert spot is not None
    there = (spot.x_m, spot.y_m)
    ticks = math.ceil((spot.dwell_s + LOOK_AFTER_S) * SETTINGS.planner.rate_hz) + 1
    moved = [step(strategy, FIND, robot=there).next for _ in range(ticks)]
    assert all(w is not None for w in moved)
    assert moved[0] is not None and (moved[0].x_m, moved[0].y_m) == there
    last = moved[-1]
    assert last is not None and math.dist((last.x_m, last.y_m), there) > 0.2
    assert math.hypot(last.x_m - FRIDGE.x_m, last.y_m - FRIDGE.y_m) < 1.5


def test_only_the_known_map_strategy_is_given_the_ground_truth() -> None:
    assert {"known_map", "fuel", "vlfm", "greedy_st", "percep_ltl", "coexplore"} <= set(
        node.STRATEGIES
    )
    for name in node.STRATEGIES:
        service = node.build(SETTINGS, argparse.Namespace(strategy=name, house="two_room"))
        oracle = getattr(service.strategy, "oracle", None)
        assert (oracle is not None) == (name == "known_map"), name
    no_hints = node.build(SETTINGS, argparse.Namespace(strategy="coexplore_no_hints"))
    assert getattr(no_hints.strategy, "hints", True) is False


def test_the_oracle_is_the_house_the_simulator_runs() -> None:
    from common.settings import Settings
    from common.world.load import load_house
    from common.world.params import WorldParams

    settings = Settings(seed=0, world=WorldParams(house_seed=7))
    service = node.build(settings, argparse.Namespace(strategy="known_map", house="generated"))
    oracle = service.strategy.oracle  # type: ignore[attr-defined]
    house = load_house("generated", 7)
    assert [(o.category, o.x_m) for o in oracle.objects] == [
        (o.category, o.x_m) for o in house.objects
    ]


def test_at_the_true_object_the_camera_is_turned_to_it() -> None:
    """Perception must see the object for the monitor to credit the visit: the waypoint
    names the true object to face, and the planner turns the robot to it on arrival."""
    from collections import Counter

    from common import keys
    from common.bus.service import TickContext
    from common.msgs import NavGoal

    first = step(KnownMap(ORACLE), FIND).next
    assert first is not None and first.face_xy_m == (FRIDGE.x_m, FRIDGE.y_m)
    service = node.build(SETTINGS, argparse.Namespace(strategy="known_map", house="two_room"))
    bearing = math.atan2(FRIDGE.y_m - first.y_m, FRIDGE.x_m - first.x_m)
    # Arrived with the back to the fridge.
    service.pose = Pose2D(x_m=first.x_m, y_m=first.y_m, yaw_rad=bearing + math.pi)
    ctx = TickContext(service.robot, 1, 0.5, 0.5, {}, Counter(), {})
    assert service._face(ctx, first)
    (key, goal), *_ = ctx.outbox
    assert key == keys.nav_goal(service.robot) and isinstance(goal, NavGoal)
    assert goal.turn_rad is not None and abs(abs(goal.turn_rad) - math.pi) < 1e-6
    # Facing it already: nothing to turn.
    service.facing = None
    service.pose = Pose2D(x_m=first.x_m, y_m=first.y_m, yaw_rad=bearing)
    assert not service._face(TickContext(service.robot, 2, 1.0, 0.5, {}, Counter(), {}), first)
    # The paper's strategy does not turn to its targets.
    paper = node.build(SETTINGS, argparse.Namespace(strategy="coexplore", house="two_room"))
    paper.pose = Pose2D(x_m=first.x_m, y_m=first.y_m, yaw_rad=bearing + math.pi)
    assert not paper._face(TickContext(paper.robot, 1, 0.5, 0.5, {}, Counter(), {}), first)


def test_a_spot_in_range_of_two_objects_waits_for_the_one_not_perceived() -> None:
    """dev house_19: a desk and a dresser side by side, one spot of the tour in range of
    both for F(a & F b). Perception has the dresser but puts the desk 0.8 m west of the
    truth, so the monitor would credit the dresser alone there (the desk not first: no
    progress) and the robot looked around the dresser for 570 s. The waypoint goes to the
    perceived desk instead, where the monitor can credit it."""
    from tests.services.planner.baseline_fixtures import open_room

    cells, info = open_room()
    desk = ((3.0, 2.0), (4.0, 2.0), (4.0, 2.4), (3.0, 2.4))
    dresser = ((4.05, 2.0), (5.5, 2.0), (5.5, 2.6), (4.05, 2.6))
    truth = tuple(
        obj(i, c, sum(x for x, _ in fp) / 4, sum(y for _, y in fp) / 4).model_copy(
            update={"footprint_xy_m": fp}
        )
        for i, (c, fp) in enumerate((("desk", desk), ("dresser", dresser)))
    )
    for fp in (desk, dresser):  # the true map holds them as obstacles
        c0, c1 = round(fp[0][0] / 0.05), round(fp[1][0] / 0.05)
        r0, r1 = round(fp[0][1] / 0.05), round(fp[2][1] / 0.05)
        cells[r0:r1, c0:c1] = 100
    oracle = Oracle(cells, info, truth, SETTINGS.mission.r_visit_m)
    view = mission("F(a & F b)", {"a": "desk", "b": "dresser"})
    robot = (4.0, 5.0)
    seen_desk = obj(7, "desk", 2.7, 2.2).model_copy(
        update={"footprint_xy_m": ((2.2, 2.0), (3.2, 2.0), (3.2, 2.4), (2.2, 2.4))}
    )
    seen_dresser = obj(8, "dresser", 4.8, 2.3).model_copy(update={"footprint_xy_m": dresser})

    def first(seen):  # type: ignore[no-untyped-def]
        inputs = PlanningInputs(
            pose=Pose2D(x_m=robot[0], y_m=robot[1], yaw_rad=0.0),
            cells=cells,
            info=info,
            frontiers_xy_m=np.zeros((0, 2)),
            objects=tuple(seen),
            mission=view,
        )
        geometry = PlanningGeometry(cells, info, robot, SETTINGS)
        return KnownMap(oracle).decide(inputs, geometry, SETTINGS).next

    shared = first(())
    assert shared is not None
    spot = np.array([[shared.x_m, shared.y_m]])
    r = SETTINGS.mission.r_visit_m
    assert polygon_distances(spot, desk)[0] <= r and polygon_distances(spot, dresser)[0] <= r
    waypoint = first((seen_desk, seen_dresser))
    assert waypoint is not None and waypoint.label.startswith("desk")
    here = np.array([[waypoint.x_m, waypoint.y_m]])
    assert polygon_distances(here, seen_desk.footprint_xy_m)[0] <= r

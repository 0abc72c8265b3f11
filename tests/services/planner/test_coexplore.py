"""The paper's strategy: eq. 5 centroids, eq. 6 semantic values, eq. 7-8 mission values,
the eq. 10 greedy order, and one planning stage on a hand-made map."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.ltlf.compiler import compile_ltlf
from common.msgs import AtomSpec, GridInfo, ObjectNode, Pose2D, RoomNode
from common.settings import Settings
from services.planner.geometry import PlanningGeometry
from services.planner.strategies.coexplore import (
    CoExplore,
    centroid,
    cluster_objects,
    greedy_order,
    mission_values,
)
from services.planner.world_model import MissionView, PlanningInputs

SETTINGS = Settings()
P = SETTINGS.planner


def obj(i: int, category: str, x: float, y: float, c: float = 0.9) -> ObjectNode:
    return ObjectNode(object_id=i, category=category, x_m=x, y_m=y, confidence=c, times_seen=1)


def singletons(atoms: str) -> list[frozenset[str]]:
    return [frozenset()] + [frozenset({a}) for a in atoms]


def test_centroid_is_confidence_weighted_eq5() -> None:
    cluster = [obj(1, "stool", 0.0, 0.0, 0.9), obj(2, "toaster", 3.0, 0.0, 0.3)]
    assert centroid(cluster) == pytest.approx((0.75, 0.0))


def test_clusters_group_within_the_radius() -> None:
    objects = [obj(1, "a", 0, 0), obj(2, "b", 1.0, 0), obj(3, "c", 5.0, 0)]
    clusters = cluster_objects(objects, radius_m=2.0)
    assert sorted(len(c) for c in clusters) == [1, 2]


def test_sequence_values_fall_with_the_remaining_stages_eq7() -> None:
    dfa = compile_ltlf("F(a & F(b & F c))")
    values = mission_values(dfa, singletons("abc"), "abc", P.v_max, P.beta_total, P.lambda_penalty)
    q0 = dfa.initial
    after_a = next(e.target for e in dfa.edges[q0] if e.target != q0 and e.matches(0b001))
    # r(q0) = 3 = r_max: beta = 0.15 / 3; one stage done is worth more than none.
    assert values.value[after_a] == pytest.approx(P.v_max - 0.05 * 2)
    assert values.value[after_a] > values.value[q0]
    assert max(values.value) == pytest.approx(P.v_max)


def test_a_branch_needing_an_unmapped_object_keeps_a_single_way_eq7() -> None:
    # (F a & G !c) | (F c & G !a): firing a commits to the first branch (b = 1 there).
    dfa = compile_ltlf("(F a & G !c) | (F c & G !a)")
    values = mission_values(dfa, singletons("ac"), {"a"}, P.v_max, P.beta_total, P.lambda_penalty)
    q0 = dfa.initial
    took_a = next(e.target for e in dfa.edges[q0] if e.matches(0b01))
    assert values.value[took_a] == pytest.approx(P.v_max)
    # The rejecting sink is worth -Λ.
    sinks = [
        q for q in dfa.states if q not in dfa.accepting and all(e.target == q for e in dfa.edges[q])
    ]
    assert all(values.value[q] == -P.lambda_penalty for q in sinks)


def test_greedy_order_trades_distance_for_value_eq10() -> None:
    robot_row = np.array([1.0, 3.0, 2.0])
    pairwise = np.array([[0.0, 2.0, 1.0], [2.0, 0.0, 1.0], [1.0, 1.0, 0.0]])
    # Worth 1.0 vs 0.1: gamma 4 m makes the far valuable one go first (3 - 4 < 1 - 0.4).
    order = greedy_order(robot_row, pairwise, [0.1, 1.0, 0.1], gamma_m=4.0)
    assert [j for j, _ in order] == [1, 2, 0]
    assert order[0][1] == pytest.approx(3.0 - 4.0)
    unreachable = greedy_order(np.array([np.inf, 1.0]), np.zeros((2, 2)), [1.0, 0.1], 4.0)
    assert [j for j, _ in unreachable] == [1]


def room_map() -> tuple[np.ndarray, GridInfo]:
    rows, cols = 100, 160
    cells = np.full((rows, cols), -1, np.int8)
    cells[10:90, 10:130] = 0
    cells[10:90, 9] = cells[10:90, 130] = 100
    cells[9, 10:130] = cells[90, 10:130] = 100
    cells[40:60, 130] = 0
    return cells, GridInfo(resolution_m=0.05, origin_x_m=0, origin_y_m=0, rows=rows, cols=cols)


def stage(objects: tuple[ObjectNode, ...], rooms: tuple[RoomNode, ...] = ()) -> PlanningInputs:
    cells, info = room_map()
    dfa = compile_ltlf("F fridge")
    view = MissionView(dfa, dfa.initial, {"fridge": AtomSpec(object="fridge", dwell_s=5.0)})
    return PlanningInputs(
        pose=Pose2D(x_m=1.0, y_m=2.5, yaw_rad=0.0),
        cells=cells,
        info=info,
        frontiers_xy_m=np.array([[6.3, 2.5]]),
        objects=objects,
        rooms=rooms,
        related={"fridge": ("microwave", "toaster", "kitchen")},
        mission=view,
    )


def decide(strategy: CoExplore, inputs: PlanningInputs):  # type: ignore[no-untyped-def]
    geometry = PlanningGeometry(inputs.cells, inputs.info, inputs.robot_xy_m, SETTINGS)
    return strategy.decide(inputs, geometry, SETTINGS)


def test_related_objects_draw_the_robot_before_the_frontier_eq6() -> None:
    hints = (obj(1, "microwave", 3.0, 3.5, 0.9), obj(2, "toaster", 3.4, 3.5, 0.9))
    decision = decide(CoExplore(), stage(hints))
    first = decision.next
    assert first is not None and first.kind == "semantic_object"
    assert first.value == pytest.approx(1.8 / P.n_ref)
    assert any(w.kind == "frontier" for w in decision.waypoints)


def test_a_related_room_is_worth_v_h() -> None:
    kitchen = (
        RoomNode(room_id=0, room_type="kitchen", x_m=4.0, y_m=2.0, extent_m=2.0, n_keyframes=3),
    )
    decision = decide(CoExplore(), stage((), kitchen))
    rooms = [w for w in decision.waypoints if w.kind == "semantic_room"]
    assert len(rooms) == 1 and rooms[0].value == pytest.approx(P.v_h)


def test_a_found_target_comes_first_and_its_hints_stop_mattering() -> None:
    seen = (obj(1, "fridge", 4.0, 1.0), obj(2, "microwave", 3.0, 3.5))
    decision = decide(CoExplore(), stage(seen))
    first = decision.next
    assert first is not None and first.kind == "mission" and first.value == pytest.approx(1.0)
    assert math.hypot(first.x_m - 4.0, first.y_m - 1.0) <= SETTINGS.mission.r_visit_m
    assert all(w.kind != "semantic_object" for w in decision.waypoints)


def test_a_visited_cluster_is_worth_nothing_afterwards() -> None:
    strategy = CoExplore()
    hints = (obj(1, "microwave", 3.0, 3.5, 0.9),)
    spot = decide(strategy, stage(hints)).next
    assert spot is not None and spot.kind == "semantic_object"
    there = stage(hints)
    there = PlanningInputs(
        **{**there.__dict__, "pose": Pose2D(x_m=spot.x_m, y_m=spot.y_m, yaw_rad=0.0)}
    )
    decide(strategy, there)
    again = decide(strategy, stage(hints))
    assert all(w.kind != "semantic_object" for w in again.waypoints)


@pytest.mark.parametrize("margin_s", [0.0, 2.0, 5.0])
def test_the_robot_stays_as_long_as_the_monitor_needs_and_a_second(margin_s: float) -> None:
    """Mission waypoints dwell τ + the monitor's ``dwell_margin_s`` + 1 s: a user who
    raises the monitor's margin need not touch the planner."""
    settings = SETTINGS.model_copy(
        update={"mission": SETTINGS.mission.model_copy(update={"dwell_margin_s": margin_s})}
    )
    inputs = stage((obj(1, "fridge", 4.0, 1.0),))
    geometry = PlanningGeometry(inputs.cells, inputs.info, inputs.robot_xy_m, settings)
    first = CoExplore().decide(inputs, geometry, settings).next
    assert first is not None and first.kind == "mission"
    assert first.dwell_s == pytest.approx(5.0 + margin_s + 1.0)

"""The first strategy on a hand-made map: frontiers first, then the target, forbidden
objects avoided by the path."""

from __future__ import annotations

import itertools

import numpy as np

from common.ltlf.compiler import compile_ltlf
from common.msgs import AtomSpec, GridInfo, ObjectNode, Pose2D
from common.settings import Settings
from services.planner.geometry import PlanningGeometry
from services.planner.strategies.base import APPROACH_FRACTION
from services.planner.strategies.frontier_then_target import FrontierThenTarget
from services.planner.world_model import MissionView, PlanningInputs

SETTINGS = Settings()
RES = 0.05


def room_map() -> tuple[np.ndarray, GridInfo]:
    """A known free 6 m x 4 m room with walls, and unknown space beyond x = 6 m."""
    rows, cols = 100, 160
    cells = np.full((rows, cols), -1, np.int8)
    cells[10:90, 10:130] = 0
    cells[10:90, 9] = cells[10:90, 130] = 100
    cells[9, 10:130] = cells[90, 10:130] = 100
    cells[40:60, 130] = 0  # a doorway into the unknown
    return cells, GridInfo(resolution_m=RES, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)


def obj(i: int, category: str, x: float, y: float) -> ObjectNode:
    return ObjectNode(object_id=i, category=category, x_m=x, y_m=y, confidence=0.9, times_seen=1)


def inputs(objects: tuple[ObjectNode, ...], formula: str, atoms: dict[str, str]) -> PlanningInputs:
    cells, info = room_map()
    dfa = compile_ltlf(formula)
    view = MissionView(
        dfa, dfa.initial, {a: AtomSpec(object=c, dwell_s=5.0) for a, c in atoms.items()}
    )
    return PlanningInputs(
        pose=Pose2D(x_m=1.0, y_m=2.5, yaw_rad=0.0),
        cells=cells,
        info=info,
        frontiers_xy_m=np.array([[6.3, 2.5]]),
        objects=objects,
        mission=view,
    )


def decide(inp: PlanningInputs):  # type: ignore[no-untyped-def]
    geometry = PlanningGeometry(inp.cells, inp.info, inp.robot_xy_m, SETTINGS)
    return FrontierThenTarget().decide(inp, geometry, SETTINGS), geometry


def test_explores_the_frontier_while_the_target_is_unknown() -> None:
    decision, _ = decide(inputs((obj(1, "sofa", 3.0, 3.0),), "F fridge", {"fridge": "fridge"}))
    assert decision.next is not None and decision.next.kind == "frontier"


def test_goes_to_a_seen_target_and_dwells_longer_than_tau() -> None:
    seen = (obj(1, "fridge", 4.0, 1.0),)
    decision, _ = decide(inputs(seen, "F fridge", {"fridge": "fridge"}))
    target = decision.next
    assert target is not None and target.kind == "mission"
    assert (
        np.hypot(target.x_m - 4.0, target.y_m - 1.0)
        <= APPROACH_FRACTION * SETTINGS.mission.r_visit_m
    )
    assert target.dwell_s > 5.0


def test_forbidden_object_becomes_a_disc_the_path_avoids() -> None:
    mission = inputs(
        (obj(1, "fridge", 5.0, 2.5), obj(2, "sofa", 3.0, 2.5)),
        "F fridge & G !sofa",
        {"fridge": "fridge", "sofa": "sofa"},
    )
    decision, _ = decide(mission)
    assert decision.forbidden and decision.forbidden[0][:2] == (3.0, 2.5)
    target = decision.next
    assert target is not None and target.kind == "mission"
    geometry = PlanningGeometry(mission.cells, mission.info, mission.robot_xy_m, SETTINGS)
    path = geometry.path_to(target.x_m, target.y_m, decision.forbidden)
    assert path is not None
    # Sample the path densely: it never enters the sofa's disc.
    for a, b in itertools.pairwise(path):
        for s in np.linspace(0.0, 1.0, 20):
            p = a + s * (b - a)
            assert np.hypot(p[0] - 3.0, p[1] - 2.5) > SETTINGS.mission.r_visit_m


def test_an_object_that_would_violate_is_never_a_target() -> None:
    # Visiting the sofa first violates the order of F(a & F b) & G !c only for c.
    decision, _ = decide(
        inputs(
            (obj(2, "sofa", 3.0, 2.5),), "F fridge & G !sofa", {"fridge": "fridge", "sofa": "sofa"}
        )
    )
    assert all(w.kind != "mission" for w in decision.waypoints)

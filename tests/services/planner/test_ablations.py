"""The ablations of the paper's planner: No hints (Table II) and the semantic value scale
of the value sweeps (Table IV)."""

from __future__ import annotations

import pytest

from common.settings import PlannerParams, Settings
from services.planner.geometry import PlanningGeometry
from services.planner.strategies.coexplore import CoExplore
from tests.services.planner.baseline_fixtures import mission, obj, room, stage

FIND = mission("F a", {"a": "fridge"})
RELATED = {"fridge": ("microwave", "kitchen")}
HINTS = (obj(1, "microwave", 3.0, 3.5, 0.9), obj(2, "microwave", 3.4, 3.5, 0.9))
ROOMS = (room(1, "kitchen", 6.0, 1.5),)


def values(strategy: CoExplore, settings: Settings) -> dict[str, float]:
    inputs = stage(FIND, HINTS, related=RELATED, rooms=ROOMS)
    geometry = PlanningGeometry(inputs.cells, inputs.info, inputs.robot_xy_m, settings)
    decision = strategy.decide(inputs, geometry, settings)
    return {w.kind: w.value for w in decision.waypoints}


def test_no_hints_builds_no_semantic_waypoint_and_keeps_the_rest() -> None:
    settings = Settings()
    with_hints = values(CoExplore(), settings)
    assert {"semantic_object", "semantic_room", "frontier"} <= set(with_hints)
    without = values(CoExplore(hints=False), settings)
    assert set(without) == {"frontier"}


def test_the_semantic_scale_scales_clusters_and_rooms() -> None:
    base = values(CoExplore(), Settings())
    half = values(CoExplore(), Settings(planner=PlannerParams(semantic_scale=0.5)))
    assert half["semantic_object"] == pytest.approx(0.5 * base["semantic_object"])
    assert half["semantic_room"] == pytest.approx(0.5 * base["semantic_room"])
    assert half["frontier"] == pytest.approx(base["frontier"])

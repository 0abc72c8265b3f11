"""A forbidden object beside the only door: the planner passes it at the narrow margin
when the full one closes every way, and keeps the full one wherever it leaves a way."""

from __future__ import annotations

import argparse
import asyncio
import itertools
import math
from collections import Counter

import numpy as np

from common import keys
from common.bus.service import TickContext
from common.msgs import GridInfo, GridSnapshot, Header, NDArray, Pose2D, PoseStamped
from common.settings import Settings
from services.planner import node
from services.planner.strategies.base import PlanDecision, Waypoint, forbidden_discs
from services.planner.strategies.frontier_then_target import (
    FORBIDDEN_MARGIN_M,
    NARROW_FORBIDDEN_MARGIN_M,
)
from tests.services.planner.baseline_fixtures import obj

SETTINGS = Settings()
R_VISIT = SETTINGS.mission.r_visit_m


def two_rooms(door_rows: slice) -> tuple[np.ndarray, GridInfo]:
    """Two 4 m x 4 m rooms side by side, the wall at x = 4.0-4.1 m, doors at the rows."""
    cells = np.zeros((80, 162), np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = 100
    cells[:, 80:82] = 100
    cells[door_rows, 80:82] = 0
    return cells, GridInfo(resolution_m=0.05, origin_x_m=0.0, origin_y_m=0.0, rows=80, cols=162)


class Fixed:
    """A strategy that plans one waypoint and forbids one object."""

    def __init__(self, waypoint: Waypoint, forbidden: tuple[tuple[float, float, float], ...]):
        self.decision = PlanDecision(waypoints=(waypoint,), forbidden=forbidden)

    def decide(self, inputs, geometry, settings):  # type: ignore[no-untyped-def]
        return self.decision


def goal_path(door_rows: slice, lamp_xy: tuple[float, float]) -> tuple[np.ndarray | None, Counter]:  # type: ignore[type-arg]
    service = node.build(SETTINGS, argparse.Namespace(strategy="coexplore", house="two_room"))
    service.supervisor.lookaround_done = True
    lamp = obj(1, "floor lamp", *lamp_xy)
    discs = forbidden_discs(lamp, R_VISIT + FORBIDDEN_MARGIN_M)
    target = Waypoint("mission", 6.0, 2.0, 1.0, 0.0, label="bed", dwell_s=5.0)
    service.strategy = Fixed(target, discs)  # type: ignore[assignment]
    cells, info = two_rooms(door_rows)
    r = service.robot
    header = Header(robot_id=r, stamp_s=0.0, seq=0)
    grid = GridSnapshot(header=header, info=info, cells=NDArray.from_array(cells))
    pose = PoseStamped(header=header, pose=Pose2D(x_m=2.0, y_m=2.0, yaw_rad=0.0))
    counters: Counter = Counter()  # type: ignore[type-arg]
    ctx = TickContext(r, 1, 0.5, 0.5, {keys.grid(r): [grid], keys.pose(r): [pose]}, counters, {})
    asyncio.run(service.on_tick(ctx))
    goals = [m for k, m in ctx.outbox if k == keys.nav_goal(r)]
    assert len(goals) == 1
    path = goals[0].path_xy_m.to_array()
    return (path if path.size else None), counters


def clearance(path: np.ndarray, xy: tuple[float, float]) -> float:
    return min(
        math.dist(tuple(a + (b - a) * t), xy)
        for a, b in itertools.pairwise(path)
        for t in np.linspace(0.0, 1.0, 50)
    )


def test_a_forbidden_lamp_beside_the_only_door_is_passed_at_the_narrow_margin() -> None:
    # A 1 m door (y 1.5-2.5 m), the lamp in the wall's line 0.1 m north of it: r_visit +
    # 0.25 m of it leaves 0.09 m of the door, r_visit + 0.1 m leaves 0.24 m (the robot
    # needs 0.19 m from the jamb cells' centres).
    path, counters = goal_path(slice(30, 50), (4.05, 2.6))
    assert path is not None and counters["narrow_margin_paths"] == 1
    assert math.dist(tuple(path[-1]), (6.0, 2.0)) < 0.06
    assert clearance(path, (4.05, 2.6)) > R_VISIT + NARROW_FORBIDDEN_MARGIN_M - 0.02


def test_the_full_margin_is_kept_where_it_leaves_a_way() -> None:
    # The door 2.25 m wide (y 0.25-2.5 m): the full margin leaves a way through it.
    path, counters = goal_path(slice(5, 50), (4.05, 2.6))
    assert path is not None and counters["narrow_margin_paths"] == 0
    assert clearance(path, (4.05, 2.6)) > R_VISIT + FORBIDDEN_MARGIN_M - 0.02

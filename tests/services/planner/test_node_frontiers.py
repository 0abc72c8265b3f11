"""The planner claims exploration done only once mapping's frontiers have arrived, and
not while a frontier lies behind a door the map closed after the robot came through."""

from __future__ import annotations

import argparse
import asyncio
from collections import Counter

import numpy as np

from common import keys
from common.bus.service import TickContext
from common.msgs import (
    Frontier,
    FrontierList,
    GridInfo,
    GridSnapshot,
    Header,
    NDArray,
    Plan,
    Pose2D,
    PoseStamped,
)
from common.settings import Settings
from services.planner import node


def tick(service: node.PlannerService, n: int, inbox: dict) -> Plan:  # type: ignore[type-arg]
    ctx = TickContext(service.robot, n, 0.5 * n, 0.5, inbox, Counter(), {})
    asyncio.run(service.on_tick(ctx))
    plans = [m for k, m in ctx.outbox if k == keys.plan(service.robot)]
    assert len(plans) == 1 and isinstance(plans[0], Plan)
    return plans[0]


def free_room(robot: str) -> tuple[Header, GridSnapshot, PoseStamped]:
    """A 2 m x 2 m free grid and the robot at its centre."""
    header = Header(robot_id=robot, stamp_s=0.0, seq=0)
    cells = np.zeros((40, 40), np.int8)
    info = GridInfo(resolution_m=0.05, origin_x_m=0.0, origin_y_m=0.0, rows=40, cols=40)
    grid = GridSnapshot(header=header, info=info, cells=NDArray.from_array(cells))
    pose = PoseStamped(header=header, pose=Pose2D(x_m=1.0, y_m=1.0, yaw_rad=0.0))
    return header, grid, pose


def test_no_frontier_list_yet_is_not_a_house_explored() -> None:
    service = node.build(Settings(), argparse.Namespace(strategy="coexplore", house="two_room"))
    service.supervisor.lookaround_done = True
    r = service.robot
    header, grid, pose = free_room(r)
    plan = tick(service, 1, {keys.grid(r): [grid], keys.pose(r): [pose]})
    assert not plan.exploration_done  # mapping has said nothing yet
    empty = FrontierList(header=header, frontiers=())
    plan = tick(service, 2, {keys.pose(r): [pose], keys.frontiers(r): [empty]})
    assert plan.exploration_done  # now an empty list means no frontier is left


def test_a_restarted_planner_resumes_its_memory(tmp_path: object) -> None:
    settings = Settings(state_dir=str(tmp_path), episode_id="ep1")
    args = argparse.Namespace(strategy="coexplore", house="two_room")
    service = node.build(settings, args)
    r = service.robot
    header, grid, pose = free_room(r)
    frontiers = FrontierList(header=header, frontiers=())
    for n in range(1, 4):
        tick(
            service, n, {keys.grid(r): [grid], keys.pose(r): [pose], keys.frontiers(r): [frontiers]}
        )
    service.strategy.frontiers.reached.append((1.5, 1.5))  # type: ignore[attr-defined]
    tick(service, 4, {keys.pose(r): [pose]})
    reborn = node.build(settings, args)
    assert reborn.resumed_stamp_s == 2.0
    # It joins at 2.5 s: the memory is its past.
    tick(reborn, 5, {keys.grid(r): [grid], keys.pose(r): [pose]})
    assert reborn.goal_id >= service.goal_id and reborn.frontiers_seen
    assert reborn.supervisor.lookaround_done == service.supervisor.lookaround_done
    assert (1.5, 1.5) in reborn.strategy.frontiers.reached  # type: ignore[attr-defined]
    # A planner whose first tick is earlier than the memory is in a new episode.
    fresh = node.build(settings, args)
    tick(fresh, 0, {keys.grid(r): [grid], keys.pose(r): [pose]})
    assert fresh.resumed_stamp_s is None
    assert (1.5, 1.5) not in fresh.strategy.frontiers.reached  # type: ignore[attr-defined]
    # Another strategy's memory is not taken.
    other = node.build(settings, argparse.Namespace(strategy="fuel", house="two_room"))
    assert other.resumed_stamp_s is None


def door_closed_behind(robot: str) -> tuple[Header, GridSnapshot, FrontierList]:
    """Two rooms; the 0.20 m door between them is closed by the planner's inflation, that of
    a squeeze too (the map drew its frame wider after the robot passed); a frontier in the
    left room."""
    header = Header(robot_id=robot, stamp_s=0.0, seq=0)
    cells = np.zeros((40, 80), np.int8)
    cells[:1, :] = cells[-1:, :] = cells[:, :1] = cells[:, -1:] = 100
    cells[:, 39:41] = 100
    cells[18:22, 39:41] = 0
    info = GridInfo(resolution_m=0.05, origin_x_m=0.0, origin_y_m=0.0, rows=40, cols=80)
    grid = GridSnapshot(header=header, info=info, cells=NDArray.from_array(cells))
    frontier = Frontier(
        frontier_id=1, x_m=0.4, y_m=1.0, centroid_x_m=0.3, centroid_y_m=1.0, size_cells=12
    )
    return header, grid, FrontierList(header=header, frontiers=(frontier,))


def test_a_frontier_behind_the_door_the_robot_came_through_is_not_given_up() -> None:
    def planner() -> node.PlannerService:
        service = node.build(Settings(), argparse.Namespace(strategy="coexplore", house="two_room"))
        service.supervisor.lookaround_done = True
        return service

    r = "robot1"
    header, grid, frontiers = door_closed_behind(r)

    def at(x: float) -> PoseStamped:
        return PoseStamped(header=header, pose=Pose2D(x_m=x, y_m=1.0, yaw_rad=0.0))

    # The robot drove from the left room through the door to x = 3 m.
    came = planner()
    tick(came, 1, {keys.grid(r): [grid], keys.pose(r): [at(1.0)], keys.frontiers(r): [frontiers]})
    for n, x0 in enumerate(np.arange(1.0, 3.0, 0.3), start=2):
        poses = [at(x) for x in np.linspace(x0, x0 + 0.3, 6)[1:]]
        plan = tick(came, n, {keys.pose(r): poses, keys.frontiers(r): [frontiers]})
    assert not plan.exploration_done
    assert [w.kind for w in plan.waypoints] == ["frontier"]
    # A robot put down at x = 3 m with the same map has no way there: exploration done.
    dropped = planner()
    plan = tick(
        dropped, 1, {keys.grid(r): [grid], keys.pose(r): [at(3.0)], keys.frontiers(r): [frontiers]}
    )
    assert plan.exploration_done and not plan.waypoints

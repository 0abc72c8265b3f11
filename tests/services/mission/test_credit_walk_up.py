"""Credit on a walk-up (beyond the paper): near by distance through a wall is no visit.

A desk against the wall of a room; the robot stands 0.3 m from it on the other side of
the wall (dev house_06's false accept), or in the desk's room."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from common import keys
from common.bus.service import TickContext
from common.grid.approach import walks_up as walk_up_on
from common.grid.occupancy import FREE, OCCUPIED, UNKNOWN
from common.ltlf.params import MissionParams
from common.msgs import (
    AtomSpec,
    GridInfo,
    GridSnapshot,
    Header,
    Message,
    MissionSpec,
    MissionState,
    NDArray,
    ObjectNode,
    Pose2D,
    PoseStamped,
    SceneGraph,
)
from common.polygon import polygon_distances
from common.scene.params import VerificationParams
from common.settings import Settings
from services.mission.monitor import MissionMonitor, SceneObject
from services.mission.node import MissionService
from services.planner.geometry import PlanningGeometry

RES = 0.05
ROBOT = "robot1"
DT = 0.1
#: The desk's footprint [m]: its back against the wall at y = 3.0-3.1.
DESK = ((1.0, 2.2), (2.2, 2.2), (2.2, 3.0), (1.0, 3.0))
#: 0.3 m from the desk, through the wall; 0.3 m from it, in its room.
BEHIND = (1.6, 3.3)
IN_FRONT = (1.6, 1.9)


def two_rooms() -> tuple[np.ndarray, GridInfo]:
    """Two rooms, 4 x 3 m each, one above the other, a 0.1 m wall between (y 3.0-3.1)
    with a door at x 3.2-3.9; the desk's cells occupied (the lidar sees it)."""
    rows, cols = round(6.1 / RES), round(4.0 / RES)
    cells = np.full((rows, cols), FREE, dtype=np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = OCCUPIED
    wall = slice(round(3.0 / RES), round(3.1 / RES))
    cells[wall, :] = OCCUPIED
    cells[wall, round(3.2 / RES) : round(3.9 / RES)] = FREE
    cells[round(2.2 / RES) : round(3.0 / RES), round(1.0 / RES) : round(2.2 / RES)] = OCCUPIED
    return cells, GridInfo(resolution_m=RES, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)


def walks_up(cells: np.ndarray, info: GridInfo, xy: tuple[float, float], fp: object = DESK) -> bool:
    return walk_up_on(cells, info, xy, fp)  # type: ignore[arg-type]


def test_a_wall_parts_the_robot_from_the_desk_a_chair_does_not() -> None:
    cells, info = two_rooms()
    for xy in (BEHIND, IN_FRONT):
        assert polygon_distances(np.array([xy]), DESK)[0] == pytest.approx(0.3)
    assert not walks_up(cells, info, BEHIND)  # the door is 3 m of walking away
    assert walks_up(cells, info, IN_FRONT)
    # An estimate 0.15 m off the true desk, reaching into its cells.
    shifted = tuple((x + 0.15, y - 0.1) for x, y in DESK)
    assert walks_up(cells, info, IN_FRONT, shifted)
    # Unknown cells are open; a chair between the robot and the desk is walked around.
    unknown = cells.copy()
    unknown[round(2.0 / RES) : round(2.2 / RES), :] = UNKNOWN
    assert walks_up(unknown, info, IN_FRONT)
    chair = cells.copy()
    chair[round(1.95 / RES) : round(2.15 / RES), round(1.35 / RES) : round(1.85 / RES)] = OCCUPIED
    assert walks_up(chair, info, IN_FRONT)
    # With the door next to it, behind the wall is a short walk: no test can tell then.
    door_near = cells.copy()
    door_near[round(3.0 / RES) : round(3.1 / RES), round(2.3 / RES) : round(2.9 / RES)] = FREE
    assert walks_up(door_near, info, (2.2, 3.35))


def test_the_monitor_credits_a_needed_atom_only_on_a_walk_up_and_avoids_by_distance() -> None:
    cells, info = two_rooms()

    def walk_up(x: float, y: float, obj: SceneObject) -> bool:
        return walks_up(cells, info, (x, y), obj.footprint)

    spec = MissionSpec(name="m", formula="F d", atoms={"d": AtomSpec(object="desk")})
    desk = SceneObject("desk", 1.6, 2.6, DESK, object_id=3)
    params = MissionParams(dwell_margin_s=0.0)
    mon = MissionMonitor.from_spec(spec, params)
    t = 0.0
    for _ in range(80):
        t += DT
        mon.step(*BEHIND, [desk], DT, t, walk_up)
    assert mon.state.status == "running" and "d" not in mon.state.stay_s
    for _ in range(52):
        t += DT
        mon.step(*IN_FRONT, [desk], DT, t, walk_up)
    assert str(mon.state.status) == "accepted"
    # Without a walk-up test (the paper's monitor, the judge's): by distance, through the wall.
    paper = MissionMonitor.from_spec(spec, params)
    for k in range(52):
        paper.step(*BEHIND, [desk], DT, (k + 1) * DT)
    assert paper.state.status == "accepted"
    # A forbidden desk is avoided by distance: behind the wall is in its range.
    avoid = MissionSpec(name="a", formula="G !d", atoms={"d": AtomSpec(object="desk", dwell_s=0.0)})
    guard = MissionMonitor.from_spec(avoid, params)
    guard.step(*BEHIND, [desk], DT, DT, walk_up)
    assert guard.state.status == "violated"


def _snapshot(cells: np.ndarray, info: GridInfo) -> GridSnapshot:
    return GridSnapshot(
        header=Header(robot_id=ROBOT, stamp_s=0.0, seq=1),
        info=info,
        cells=NDArray.from_array(cells),
    )


def _scene() -> SceneGraph:
    node = ObjectNode(
        object_id=3,
        category="desk",
        x_m=1.6,
        y_m=2.6,
        confidence=0.9,
        times_seen=5,
        footprint_xy_m=DESK,
        existence=0.99,
    )
    return SceneGraph(header=Header(robot_id=ROBOT, stamp_s=0.0, seq=0), objects=(node,), rooms=())


async def _stand(service: MissionService, xy: tuple[float, float], seconds: float) -> MissionState:
    cells, info = two_rooms()
    state: MissionState | None = None
    for tick in range(1, round(seconds / DT) + 1):
        stamp = tick * DT
        pose = PoseStamped(
            header=Header(robot_id=ROBOT, stamp_s=stamp, seq=tick, tick=tick),
            pose=Pose2D(x_m=xy[0], y_m=xy[1], yaw_rad=0.0),
        )
        inbox: dict[str, list[Message]] = {
            keys.pose(ROBOT): [pose],
            keys.scene_graph(ROBOT): [_scene()],
        }
        if tick == 1:
            inbox[keys.grid(ROBOT)] = [_snapshot(cells, info)]
        ctx = TickContext(ROBOT, tick, stamp, DT, inbox, Counter(), {})
        await service.on_tick(ctx)
        state = next(m for k, m in ctx.outbox if isinstance(m, MissionState))
    assert state is not None
    return state


@pytest.mark.asyncio
async def test_the_verified_mission_service_reads_the_map_and_credits_on_a_walk_up() -> None:
    spec = MissionSpec(name="m", formula="F d", atoms={"d": AtomSpec(object="desk")})
    verified = Settings(robot_id=ROBOT, strategy="coexplore_verified")
    service = MissionService(verified, spec)
    assert keys.grid(ROBOT) in {i.key for i in service.inputs}
    assert (await _stand(service, BEHIND, 10.0)).status == "running"
    assert (await _stand(MissionService(verified, spec), IN_FRONT, 10.0)).status == "accepted"
    # Turned off, or the paper's method: no map, credited by distance.
    off = Settings(
        robot_id=ROBOT,
        strategy="coexplore_verified",
        verification=VerificationParams(credit_walk_up=False),
    )
    for other in (off, Settings(robot_id=ROBOT, strategy="coexplore")):
        service = MissionService(other, spec)
        assert keys.grid(ROBOT) not in {i.key for i in service.inputs}
        assert (await _stand(service, BEHIND, 10.0)).status == "accepted"


def test_the_planner_stands_on_the_desks_side_of_the_wall() -> None:
    """The robot in the room above: the nearest spot within reach of the desk is behind
    the wall; with credit on a walk-up the planner sends it through the door to the desk's
    room instead."""
    cells, info = two_rooms()
    robot = (1.6, 4.5)
    settings = Settings(strategy="coexplore_verified")
    within = 0.55
    plain = PlanningGeometry(cells, info, robot, settings).approach_footprint(DESK, within)
    assert plain is not None and plain[1] > 3.1  # behind the wall
    walking = PlanningGeometry(cells, info, robot, settings, walk_up=True)
    spot = walking.approach_footprint(DESK, within)
    assert spot is not None and spot[1] < 3.0
    assert polygon_distances(np.array([spot]), DESK)[0] <= within
    assert walks_up(cells, info, spot)


def test_a_thin_wall_is_told_by_the_side_the_object_was_seen_from() -> None:
    """Dev house_10: a television on a 5 cm wall, its front to the living room above, the
    bathroom's cells 4 cm from it below. By distance and walk alone the bathroom side will
    do; seen from the living room only, it does not."""
    rows, cols = round(6.0 / RES), round(4.0 / RES)
    cells = np.full((rows, cols), FREE, dtype=np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = OCCUPIED
    cells[round(3.0 / RES), :] = OCCUPIED  # the wall: one row, y 3.00-3.05
    info = GridInfo(resolution_m=RES, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)
    tv = ((1.0, 3.02), (2.0, 3.02), (2.0, 3.09), (1.0, 3.09))
    living_room, bathroom = (1.5, 3.45), (1.5, 2.7)
    camera = ((1.8, 4.6),)
    assert walk_up_on(cells, info, bathroom, tv)
    assert not walk_up_on(cells, info, bathroom, tv, camera)
    assert walk_up_on(cells, info, living_room, tv, camera)
    # Seen from the bathroom too (through the door, say): either side.
    assert walk_up_on(cells, info, bathroom, tv, (*camera, (1.2, 1.0)))
    # A bed seen from its foot counts its long sides.
    bed = ((1.0, 1.0), (1.9, 1.0), (1.9, 2.6), (1.0, 2.6))
    open_room = np.full((rows, cols), FREE, dtype=np.int8)
    assert walk_up_on(open_room, info, (2.3, 1.8), bed, ((1.45, 0.2),))

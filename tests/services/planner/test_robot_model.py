"""One robot model: the planner's clearance lets the simulated base through every door of
the ProcTHOR-layout development houses and through a 0.7 m door."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from common.grid.paths import nearest_cell
from common.msgs import GridInfo
from common.settings import Settings
from common.world.load import load_house
from services.planner.geometry import PlanningGeometry

SETTINGS = Settings()
DEV = Path(__file__).resolve().parents[4] / "shared" / "data" / "procthor" / "dev"


def test_the_planner_and_the_base_share_the_robot_radius() -> None:
    assert SETTINGS.grid.robot_radius_m == SETTINGS.world.base.radius_m
    # A passage the houses' 0.2 m agent walks (0.4 m) plus a cell fits the planner.
    tight = SETTINGS.grid.robot_radius_m + SETTINGS.planner.min_clearance_margin_m
    assert 2 * tight <= 0.4 + 1e-9


def two_rooms_with_a_door(width_m: float) -> tuple[np.ndarray, GridInfo]:
    res = 0.05
    rows, cols = 80, 160
    cells = np.zeros((rows, cols), np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = 100
    cells[:, 80:82] = 100  # the wall between the rooms, 0.1 m thick
    half = round(width_m / res / 2)
    cells[40 - half : 40 + half, 80:82] = 0
    return cells, GridInfo(resolution_m=res, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)


def test_through_a_door_0_7_m_wide() -> None:
    cells, info = two_rooms_with_a_door(0.7)
    geometry = PlanningGeometry(cells, info, (2.0, 2.0), SETTINGS)
    path = geometry.path_to(6.0, 2.0)
    assert path is not None
    assert math.dist(tuple(path[-1]), (6.0, 2.0)) < 0.06


def drawn_map(lines: tuple[str, ...]) -> tuple[np.ndarray, GridInfo]:
    """A 5 cm map drawn north up (# occupied, . free, ? unknown), origin at its corner."""
    cells = np.array(
        [[{"#": 100, ".": 0, "?": -1}[ch] for ch in line] for line in reversed(lines)],
        dtype=np.int8,
    )
    rows, cols = cells.shape
    return cells, GridInfo(resolution_m=0.05, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)


#: The robot's own map of dev house_01 where an arm chair and a cart stand 0.42 m apart
#: corner to corner, the only way into its kitchen (5 cm cells, north up; # occupied,
#: . free, ? unknown). The lidar marks a cell wherever a beam ends in it, so each piece
#: of furniture is drawn up to a cell wider than it is.
CHAIR_AND_CART = (
    ".........................................",
    ".........................................",
    ".........................................",
    ".........................................",
    "........................?################",
    "........................#################",
    "........................##??????????????#",
    "........................##??????????????#",
    "........................##??????????????#",
    "#.......................##??????????????#",
    "##......................##??????????????#",
    "##......................##??????????????#",
    "##......................##??????????????#",
    "#.......................##??????????????#",
    "##......................##??????????????#",
    "################.............???????????#",
    "################..................??????#",
    "???????????????#.....................???#",
    "???????????????#.......................##",
    "???????????????#......................###",
    "???????????????#......................###",
    "???????????????#......................###",
    "???????????????#.....................?###",
    "???????????????#...................###??#",
    "???????????????#...................###??#",
    "???????????????#..................##????#",
    "???????????????#..................##????#",
    "???????????????#..................##????#",
    "???????????????#..................##????#",
    "???????????????#.....................???#",
    "???????????????#......................??#",
    "???????????????#.......................?#",
)


def test_between_furniture_where_the_houses_agent_walks_as_the_lidar_maps_it() -> None:
    cells, info = drawn_map(CHAIR_AND_CART)
    geometry = PlanningGeometry(cells, info, (0.5, 1.5), SETTINGS)  # beside the cart
    path = geometry.path_to(1.0, 0.3)  # past the chair, towards the kitchen
    assert path is not None
    assert math.dist(tuple(path[-1]), (1.0, 0.3)) < 0.06  # there, not the nearest point


def test_not_through_a_gap_narrower_than_the_robot() -> None:
    # Drawn 0.20 m wide, the gap is at most 0.30 m (a cell more each side): no squeeze.
    cells, info = two_rooms_with_a_door(0.2)
    geometry = PlanningGeometry(cells, info, (2.0, 2.0), SETTINGS)
    assert geometry.path_to(6.0, 2.0) is None
    assert not np.isfinite(geometry.robot_distances(np.array([[6.0, 2.0]]))).any()


def samples(path: np.ndarray, step_m: float = 0.01) -> np.ndarray:
    out = [
        a + (b - a) * t
        for a, b in itertools.pairwise(path)
        for t in np.linspace(0.0, 1.0, max(2, math.ceil(math.dist(a, b) / step_m)))
    ]
    return np.array(out)


def test_through_a_gap_the_lidar_drew_narrower_and_nowhere_else_as_close() -> None:
    # 0.30 m on the map: the houses' 0.40 m gap with a cell drawn on each side.
    cells, info = two_rooms_with_a_door(0.3)
    geometry = PlanningGeometry(cells, info, (2.0, 1.0), SETTINGS)
    assert not geometry.reachable[40, 120]  # closed at the robot's radius
    path = geometry.path_to(6.0, 3.0)
    assert path is not None
    assert math.dist(tuple(path[-1]), (6.0, 3.0)) < 0.06
    distance = geometry.robot_distances(np.array([[6.0, 3.0]]))[0]
    assert math.isfinite(distance) and distance >= math.dist((2.0, 1.0), (6.0, 3.0))
    # Off the robot's full inflation only in the doorway (x 4.0-4.1 m), there in its
    # middle cells, 0.15 m or more from the frame's cells (0.20 m from a true 0.40 m
    # gap's edges).
    nav = geometry.gmap.nav
    for x, y in samples(path):
        row, col = int(y / 0.05), int(x / 0.05)
        if not nav[row, col]:
            assert 3.8 < x < 4.3 and abs(y - 2.0) <= 0.05 + 1e-9


#: The robot's map of dev house_03 at 110 s (5 cm cells, north up): a table's corner
#: (the ## column) and a television stand (the long ## rows) 0.43 m apart corner to
#: corner, each drawn a cell thicker than it is: the only way from the living room (lower
#: right) to the hall and the bedroom (upper left).
TABLE_AND_STAND = (
    "??????????????????????????????????",
    "??????????????????????????????????",
    "??????????????????????????????????",
    "########??????????????????????????",
    "#######..?????????????????????????",
    "........############?????????#####",
    ".........############???????######",
    "....................?????????....#",
    "??..................????????#....#",
    "????................????????#....#",
    "?????...............##########...#",
    "??????..............#########....#",
    "????????.........................#",
    "?????????........................#",
    "??????????........................",
    "????????????......................",
    "??????????????....................",
    "???????????????...................",
    "????????????????.#................",
    "?????????????????##...............",
    "?????????????????##...............",
    "?????????????????##...............",
    "?????????????????##...............",
    "?????????????????##...............",
    "?????????????????##...............",
    "?????????????????##...............",
    "?????????????????##...............",
    "?????????????????##...............",
    "?????????????????##...............",
    "?????????????????##...............",
    "?????????????????##...............",
)


def test_between_a_table_and_a_stand_into_the_hall_as_the_lidar_maps_it() -> None:
    cells, info = drawn_map(TABLE_AND_STAND)
    geometry = PlanningGeometry(cells, info, (1.3, 0.5), SETTINGS)  # in the living room
    goal = (0.3, 1.05)  # in the hall
    assert not geometry.reachable[int(goal[1] / 0.05), int(goal[0] / 0.05)]
    path = geometry.path_to(*goal)
    assert path is not None
    assert math.dist(tuple(path[-1]), goal) < 0.06


@pytest.mark.slow
@pytest.mark.skipif(not DEV.is_dir(), reason="the development houses are not beside the project")
def test_every_door_of_every_development_house_is_passable() -> None:
    failures = []
    doors = 0
    for path in sorted(DEV.glob("house_*.json")):
        house = load_house(str(path))
        cells = np.where(house.occupancy, 100, 0).astype(np.int8)
        rows, cols = cells.shape
        info = GridInfo(
            resolution_m=house.resolution_m,
            origin_x_m=house.origin_x_m,
            origin_y_m=house.origin_y_m,
            rows=rows,
            cols=cols,
        )
        base = PlanningGeometry(cells, info, (house.start.x_m, house.start.y_m), SETTINGS)
        for door in house.doors:
            if door.room_b < 0:
                continue  # doors to the outside stay closed
            doors += 1
            (ax, ay), (bx, by) = door.a, door.b
            length = math.hypot(bx - ax, by - ay)
            nx, ny = -(by - ay) / length, (bx - ax) / length
            cx, cy = door.centre
            sides = [
                nearest_cell(base.gmap.nav, info, (cx + s * 0.6 * nx, cy + s * 0.6 * ny), 0.6)
                for s in (-1, 1)
            ]
            if sides[0] is None or sides[1] is None:
                failures.append(f"{path.name} {door.door_id}: no navigable cell beside it")
                continue
            a, b = (
                (
                    info.origin_x_m + (c + 0.5) * info.resolution_m,
                    info.origin_y_m + (r + 0.5) * info.resolution_m,
                )
                for r, c in sides
            )
            geometry = PlanningGeometry(cells, info, a, SETTINGS)
            if geometry.path_to(*b) is None:
                failures.append(f"{path.name} {door.door_id} ({door.width_m:.2f} m)")
    assert doors > 100
    assert not failures, failures

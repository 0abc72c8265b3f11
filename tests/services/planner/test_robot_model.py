"""One robot model: the planner's clearance lets the simulated base through every door of
the ProcTHOR-layout development houses and through a 0.7 m door."""

from __future__ import annotations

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
    rows = len(CHAIR_AND_CART)
    cells = np.array(
        [[{"#": 100, ".": 0, "?": -1}[ch] for ch in line] for line in reversed(CHAIR_AND_CART)],
        dtype=np.int8,
    )
    info = GridInfo(resolution_m=0.05, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=41)
    geometry = PlanningGeometry(cells, info, (0.5, 1.5), SETTINGS)  # beside the cart
    path = geometry.path_to(1.0, 0.3)  # past the chair, towards the kitchen
    assert path is not None
    assert math.dist(tuple(path[-1]), (1.0, 0.3)) < 0.06  # there, not the nearest point


def test_not_through_a_gap_narrower_than_the_robot() -> None:
    cells, info = two_rooms_with_a_door(0.3)
    assert PlanningGeometry(cells, info, (2.0, 2.0), SETTINGS).path_to(6.0, 2.0) is None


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

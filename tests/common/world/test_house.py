"""The ground-truth house model and the two-room fixture."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from common.world.fixtures import TWO_ROOM_FRIDGE_XY_M, two_room_house
from common.world.house import category_words, point_in_polygon, polygons_overlap_area, rectangle
from common.world.load import load_house


def test_two_room_house_layout() -> None:
    house = two_room_house()
    assert [r.room_type for r in house.rooms] == ["living room", "kitchen"]
    assert house.floor_area_m2 == pytest.approx(40.0)
    assert house.resolution_m == 0.05
    assert house.is_free(house.start.x_m, house.start.y_m)
    living = house.room_at(house.start.x_m, house.start.y_m)
    assert living is not None and living.room_type == "living room"
    kitchen = house.room_at(6.5, 2.0)
    assert kitchen is not None and kitchen.room_type == "kitchen"
    assert house.room_at(-1.0, 2.0) is None
    # The shared wall is blocked except at the door.
    assert not house.is_free(5.0, 2.0)
    door = house.doors[0]
    assert house.is_free(*door.centre)
    assert house.door_graph() == {1: {2}, 2: {1}}
    # Outside is blocked.
    assert not house.is_free(-0.3, 2.0)
    fridge = house.objects_of("fridge")
    assert len(fridge) == 1 and fridge[0].blocks
    assert (fridge[0].x_m, fridge[0].y_m) == TWO_ROOM_FRIDGE_XY_M
    assert not house.is_free(*TWO_ROOM_FRIDGE_XY_M)
    assert fridge[0].room_id == 2


def test_grid_geometry_follows_gridinfo_convention() -> None:
    house = two_room_house()
    info = house.grid_info
    assert (info.rows, info.cols) == house.occupancy.shape
    row, col = house.cell_of(1.52, 1.81)
    x, y = house.cell_centre(row, col)
    assert info.origin_x_m + col * info.resolution_m <= 1.52 < info.origin_x_m + (col + 1) * 0.05
    assert info.origin_y_m + row * info.resolution_m <= 1.81 < info.origin_y_m + (row + 1) * 0.05
    assert abs(x - 1.52) <= 0.025 + 1e-9 and abs(y - 1.81) <= 0.025 + 1e-9
    free = house.free_mask
    assert free.dtype == bool and free.sum() > 0.7 * 40.0 / 0.05**2
    assert not house.occupancy.flags.writeable


def test_load_two_room() -> None:
    assert load_house("two_room", 0).name == "two_room"
    with pytest.raises(ValueError):
        load_house("no such house", 0)


@pytest.mark.parametrize(
    ("object_type", "words"),
    [
        ("Fridge", "fridge"),
        ("DiningTable", "dining table"),
        ("TVStand", "tv stand"),
        ("GarbageCan", "garbage can"),
        ("ArmChair", "arm chair"),
        ("CD", "cd"),
        ("HousePlant", "house plant"),
    ],
)
def test_category_words(object_type: str, words: str) -> None:
    assert category_words(object_type) == words


def test_polygon_helpers() -> None:
    square = rectangle(1.0, 1.0, 2.0, 2.0)
    assert point_in_polygon(1.0, 1.0, square)
    assert not point_in_polygon(2.5, 1.0, square)
    rotated = rectangle(1.0, 1.0, 2.0, 2.0, math.pi / 4)
    assert polygons_overlap_area(square, square) == pytest.approx(4.0)
    assert polygons_overlap_area(square, rectangle(3.0, 1.0, 2.0, 2.0)) == pytest.approx(0.0)
    assert polygons_overlap_area(square, rectangle(2.0, 1.0, 2.0, 2.0)) == pytest.approx(2.0)
    assert 2.0 < polygons_overlap_area(square, rotated) < 4.0


def test_distance_to_footprint() -> None:
    house = two_room_house()
    fridge = house.objects_of("fridge")[0]  # footprint x in [7.2, 7.9], y in [0.1, 0.8]
    assert fridge.distance_to(7.55, 0.45) == 0.0
    assert fridge.distance_to(6.7, 0.45) == pytest.approx(0.5)
    assert fridge.distance_to(6.9, 1.2) == pytest.approx(0.5)


def test_a_door_on_a_wall_through_cell_centres_is_open() -> None:
    """Two rooms whose shared wall runs through a column of cell centres (x = k.k25 m or
    k.k75 m with the grid's origin at -0.5 m, common in procthor's layouts): rounding
    leaves those centres in neither room polygon, and the door in that wall must still be
    open across its whole width."""
    from common.msgs import Pose2D
    from common.world.house import Door, House, Room, WallSegment

    for k in range(40, 60):
        x = round(-0.5 + (k + 0.5) * 0.05, 3)
        left = Room(0, "bedroom", ((0.0, 0.0), (0.0, 3.0), (x, 3.0), (x, 0.0)))
        right = Room(1, "kitchen", ((x, 0.0), (x, 3.0), (x + 3.0, 3.0), (x + 3.0, 0.0)))
        house = House.build(
            name="aligned",
            rooms=(left, right),
            wall_segments=(WallSegment((x, 0.0), (x, 3.0)),),
            doors=(Door("door|0|1", 0, 1, (x, 1.0), (x, 1.9)),),
            objects=(),
            start=Pose2D(x_m=1.0, y_m=1.5, yaw_rad=0.0),
        )
        _, col = house.cell_of(x, 1.45)
        assert abs(house.origin_x_m + (col + 0.5) * house.resolution_m - x) < 1e-6
        for y in np.arange(1.05, 1.9, house.resolution_m):
            r, c = house.cell_of(x, float(y))
            assert not house.occupancy[r, c - 3 : c + 4].any(), f"x = {x}: closed at y = {y:.2f}"
        r, c = house.cell_of(x, 0.5)
        assert house.occupancy[r, c]  # the wall beside the door stays


DEV = Path(__file__).resolve().parents[4] / "shared" / "data" / "procthor" / "dev"


@pytest.mark.skipif(not DEV.is_dir(), reason="the development houses are not beside the project")
def test_a_wall_mounted_television_is_in_sight_from_its_front_only() -> None:
    """Dev house_11's living-room television hangs on a wall, its centre inside the wall's
    cells: a line of sight to the centre crossed a wall from everywhere, so the judge
    never credited a robot 0.55 m in front of it. The sight point is on its front side."""
    house = load_house(DEV / "house_11.json")
    (tv,) = [o for o in house.objects if o.category == "television" and o.x_m < 7.0]
    walls = house.wall_cells()
    front, behind = np.array([[6.2, 22.8]]), np.array([[7.3, 22.2]])
    assert not walls.clear(front, (tv.x_m, tv.y_m))[0]  # the centre is in the wall
    point = house.sight_point(tv)
    assert walls.clear(front, point)[0] and not walls.clear(behind, point)[0]
    assert tv.distance_to(6.2, 22.8) < 0.75
    # An object whose centre is clear keeps it.
    sofa = next(o for o in house.objects if o.category == "sofa")
    assert house.sight_point(sofa) == (sofa.x_m, sofa.y_m)

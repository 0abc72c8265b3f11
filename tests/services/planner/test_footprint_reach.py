"""Reach by footprint: a bed in a corner is visited from beside its long side, where the
robot can stand within r_visit of the footprint although not of the centre."""

from __future__ import annotations

import numpy as np

from common.msgs import GridInfo, ObjectNode
from common.polygon import polygon_distances
from common.settings import Settings
from services.mission.monitor import SceneObject
from services.planner.geometry import PlanningGeometry
from services.planner.strategies.base import APPROACH_FRACTION, forbidden_discs, target_spot

SETTINGS = Settings()
RES = 0.05
#: A 2 m x 1.6 m bed in the corner of a 4 m x 4 m room (x, y in [0.5, 4.5]).
BED = ((0.5, 2.9), (2.5, 2.9), (2.5, 4.5), (0.5, 4.5))


def corner_room() -> tuple[np.ndarray, GridInfo]:
    rows = cols = 100
    cells = np.full((rows, cols), -1, np.int8)
    cells[10:90, 10:90] = 0
    cells[9:91, 9] = cells[9:91, 90] = 100
    cells[9, 9:91] = cells[90, 9:91] = 100
    cells[58:90, 10:50] = 100  # the bed's cells, as the lidar maps them
    return cells, GridInfo(resolution_m=RES, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)


def bed(footprint: tuple[tuple[float, float], ...] = BED) -> ObjectNode:
    return ObjectNode(
        object_id=1,
        category="bed",
        x_m=1.5,
        y_m=3.7,
        confidence=0.9,
        times_seen=4,
        footprint_xy_m=footprint,
    )


def test_a_bed_in_a_corner_is_reached_beside_its_long_side() -> None:
    cells, info = corner_room()
    geometry = PlanningGeometry(cells, info, (3.5, 1.0), SETTINGS)
    within = APPROACH_FRACTION * SETTINGS.mission.r_visit_m
    # Its centre is 1.2 m and more from every spot the robot can stand on ...
    assert geometry.approach_point(1.5, 3.7, within) is None
    # ... but beside the footprint there is room.
    spot = target_spot(geometry, bed(), SETTINGS)
    assert spot is not None
    d = float(polygon_distances(np.array([spot]), BED)[0])
    assert d <= within
    assert geometry.path_to(*spot) is not None
    # The monitor measures the same distance: standing there, the bed is "near".
    near = SceneObject("bed", 1.5, 3.7, BED).distance_to(*spot)
    assert near <= SETTINGS.mission.r_visit_m


def test_without_a_footprint_the_centre_is_used() -> None:
    cells, info = corner_room()
    geometry = PlanningGeometry(cells, info, (3.5, 1.0), SETTINGS)
    assert target_spot(geometry, bed(()), SETTINGS) is None


def test_forbidden_discs_cover_the_range_of_the_footprint() -> None:
    discs = forbidden_discs(bed(), 1.0)
    probe = np.array([[x, y] for x in np.arange(-1, 5, 0.1) for y in np.arange(1, 6, 0.1)])
    in_range = polygon_distances(probe, BED) <= 1.0
    covered = np.zeros(len(probe), dtype=bool)
    for cx, cy, r in discs:
        covered |= np.hypot(probe[:, 0] - cx, probe[:, 1] - cy) <= r
    assert covered[in_range].all()
    # ... and not much more: nothing beyond 1.05 m of the footprint.
    far = polygon_distances(probe, BED) > 1.05
    assert not (covered & far).any()


def test_with_the_walls_known_the_spot_is_on_the_objects_side() -> None:
    """An oracle knows the walls: a microwave against a wall is approached from its own
    room, not from 0.5 m behind the wall (near by distance only)."""
    from common.world.sight import Walls

    rows = cols = 100
    cells = np.full((rows, cols), 0, np.int8)
    cells[:, 50:52] = 100  # a wall at x in [2.5, 2.6), a door at y in [0.5, 1.5)
    cells[10:30, 50:52] = 0
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = 100
    wall_cells = np.zeros((rows, cols), dtype=bool)
    wall_cells[:, 50:52] = True
    wall_cells[10:30, 50:52] = False
    info = GridInfo(resolution_m=RES, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)
    microwave = ((2.1, 3.0), (2.5, 3.0), (2.5, 3.4), (2.1, 3.4))
    cells[60:68, 42:50] = 100  # the microwave's cells, on a counter against the wall
    robot = (3.5, 3.2)  # in the next room, 1 m from it through the wall
    blind = PlanningGeometry(cells, info, robot, SETTINGS)
    spot = blind.approach_footprint(microwave, 0.6)
    assert spot is not None and spot[0] > 2.6  # behind the wall
    walls = Walls(wall_cells, 0.0, 0.0, RES)
    seeing = PlanningGeometry(cells, info, robot, SETTINGS, walls=walls)
    spot = seeing.approach_footprint(microwave, 0.6)
    assert spot is not None and spot[0] < 2.5  # in the microwave's room
    assert seeing.path_to(*spot) is not None  # through the door


def test_forbidden_discs_cover_the_other_footprints_too() -> None:
    """A forbidden category is kept away from every place it was seen: the footprints of
    a prototype's other groups of views (eq. 4 merged a second instance) get discs too."""
    shelf = ((6.0, 1.0), (6.0, 1.6), (6.2, 1.6), (6.2, 1.0))
    obj = bed().model_copy(update={"other_footprints_xy_m": (shelf,)})
    discs = forbidden_discs(obj, 1.0)
    probe = np.array([[x, y] for x in np.arange(4.5, 8, 0.1) for y in np.arange(-0.5, 3, 0.1)])
    in_range = polygon_distances(probe, shelf) <= 1.0
    covered = np.zeros(len(probe), dtype=bool)
    for cx, cy, r in discs:
        covered |= np.hypot(probe[:, 0] - cx, probe[:, 1] - cy) <= r
    assert in_range.any() and covered[in_range].all()
    assert len(discs) > len(forbidden_discs(bed(), 1.0))


def test_forbidden_discs_cover_the_footprint_grown_behind_its_faces() -> None:
    """Only the bed's front was seen; its footprint grown behind that face (perception's
    size prior) is what a forbidden bed's discs keep the robot from."""
    front = ((0.5, 2.9), (2.5, 2.9))
    obj = bed(front).model_copy(update={"behind_xy_m": BED})
    discs = forbidden_discs(obj, 1.0)
    back = np.array([[1.5, 5.4]])  # 0.9 m behind the bed's far side, 2.5 m from its front
    assert any(np.hypot(*(back[0] - (cx, cy))) <= r for cx, cy, r in discs)
    assert not any(
        np.hypot(*(back[0] - (cx, cy))) <= r for cx, cy, r in forbidden_discs(bed(front), 1.0)
    )

"""The robot's trail (common/grid/trail.py): passable whatever the map draws after."""

from __future__ import annotations

import itertools
import math

import numpy as np

from common.grid.geodesic import components
from common.grid.geometric_map import GeometricMap, plan_path
from common.grid.occupancy import FREE, OCCUPIED
from common.grid.params import GridParams
from common.grid.trail import Trail
from common.msgs import GridInfo

RES = 0.05


def info(rows: int, cols: int) -> GridInfo:
    return GridInfo(resolution_m=RES, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)


def test_points_are_filled_in_at_the_spacing_and_jumps_are_not() -> None:
    trail = Trail(spacing_m=0.02, max_step_m=1.0)
    assert trail.add(0.0, 0.0)
    assert not trail.add(0.01, 0.0)  # closer than the spacing: nothing new
    assert trail.add(0.1, 0.0)
    gaps = np.hypot(*np.diff(np.asarray(trail.points), axis=0).T)
    assert len(trail.points) == 6 and gaps.max() <= 0.02 + 1e-12
    before = len(trail.points)
    assert trail.add(3.0, 0.0)  # a jump of 2.9 m: the far end only
    assert len(trail.points) == before + 1
    assert not trail.add(math.nan, 1.0) and trail.points[-1] == (3.0, 0.0)


def test_the_mask_is_one_4_connected_line_of_the_cells_passed() -> None:
    rng = np.random.default_rng(3)
    grid = info(120, 120)
    trail = Trail()
    x, y, heading = 3.0, 3.0, 0.0
    for _ in range(400):  # a wandering drive at 0.6 m/s, poses every 0.1 s
        heading += rng.normal(0.0, 0.4)
        x = min(max(x + 0.06 * math.cos(heading), 0.3), 5.7)
        y = min(max(y + 0.06 * math.sin(heading), 0.3), 5.7)
        trail.add(x, y)
    mask = trail.mask(grid)
    _, count = components(mask)
    assert count == 1  # 4-connected: the coarse graph and the path search can use it
    # No wider than the line: every cell is within a cell's diagonal of the polyline.
    rr, cc = np.nonzero(mask)
    centres = np.stack([(cc + 0.5) * RES, (rr + 0.5) * RES], axis=1)
    pts = np.asarray(trail.points)
    nearest = np.min(np.hypot(*(centres[:, None, :] - pts[None, :, :]).transpose(2, 0, 1)), axis=1)
    assert nearest.max() <= RES * math.sqrt(2.0) / 2.0 + 0.02


def two_rooms_behind_a_narrowed_door() -> tuple[np.ndarray, GridInfo]:
    """2 m x 4 m, a wall at x = 2 m with a 0.30 m gap at y = 1 m: closed by the robot
    radius inflation (the map drew the frame a cell wider than it is)."""
    cells = np.full((40, 80), FREE, dtype=np.int8)
    cells[:1, :] = cells[-1:, :] = cells[:, :1] = cells[:, -1:] = OCCUPIED
    cells[:, 39:41] = OCCUPIED
    cells[17:23, 39:41] = FREE
    return cells, info(40, 80)


def test_a_door_the_robot_came_through_stays_open_on_the_map() -> None:
    cells, grid = two_rooms_behind_a_narrowed_door()
    params = GridParams(robot_radius_m=0.19)
    closed = GeometricMap(cells, grid, params)
    left, right = (1.0, 1.0), (3.0, 1.0)
    assert closed.component_at(left) != closed.component_at(right)
    assert plan_path(closed, right, left) is None
    trail = Trail()
    for i in range(41):
        trail.add(1.0 + 2.0 * i / 40, 1.0)
    opened = GeometricMap(cells, grid, params, trail.mask(grid))
    assert opened.component_at(left) == opened.component_at(right)
    path = plan_path(opened, right, left)
    assert path is not None
    # Through the door, on navigable or trail cells only (sampled every centimetre).
    for a, b in itertools.pairwise(path):
        for t in np.linspace(0.0, 1.0, max(2, int(np.hypot(*(b - a)) / 0.01) + 1)):
            x, y = a + t * (b - a)
            assert opened.nav[int(y / RES), int(x / RES)]
    assert not opened.nav[15, 39]  # beside the trail the frame is still closed


def test_a_mask_drawn_as_the_trail_grows_is_the_mask_of_the_whole_trail() -> None:
    rng = np.random.default_rng(5)
    grids = (
        info(120, 120),
        GridInfo(resolution_m=RES, origin_x_m=-1.6, origin_y_m=-1.6, rows=184, cols=184),
    )
    growing = Trail()
    x, y, heading = 3.0, 3.0, 0.0
    for k in range(300):
        heading += rng.normal(0.0, 0.5)
        x = min(max(x + 0.06 * math.cos(heading), 0.3), 5.7)
        y = min(max(y + 0.06 * math.sin(heading), 0.3), 5.7)
        growing.add(x, y)
        if k % 7 == 0:
            grid = grids[k % 2]  # the grid grows now and then: the mask starts afresh
            whole = Trail()
            whole.points = list(growing.points)
            assert np.array_equal(growing.mask(grid), whole.mask(grid))

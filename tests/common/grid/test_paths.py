"""Routes: never through walls, unknown cells or forbidden circles; unreachable reported."""

from __future__ import annotations

import itertools

import numpy as np

from common.grid.geometric_map import GeometricMap, plan_path, plan_route_on
from common.grid.inflation import rasterise_circles
from common.grid.occupancy import FREE, OCCUPIED, UNKNOWN
from common.grid.params import GridParams
from common.grid.paths import Route, Unreachable
from common.grid.synthetic import explore, synthetic_house
from common.msgs import GridInfo

P = GridParams()
RES = P.resolution_m


def two_rooms_with_door() -> GeometricMap:
    """Two 3 m x 3 m rooms side by side, a 0.9 m door at the top of the middle wall."""
    cells = np.full((60, 122), FREE, dtype=np.int8)
    cells[:2, :] = cells[-2:, :] = cells[:, :2] = cells[:, -2:] = OCCUPIED
    cells[:, 60:62] = OCCUPIED
    cells[40:58, 60:62] = FREE
    info = GridInfo(resolution_m=RES, origin_x_m=0.0, origin_y_m=0.0, rows=60, cols=122)
    return GeometricMap(cells, info, P)


def sample(path: np.ndarray, step_m: float = 0.01) -> np.ndarray:
    pts = [path[0]]
    for a, b in itertools.pairwise(path):
        n = max(2, int(np.hypot(*(b - a)) / step_m) + 1)
        t = np.linspace(0, 1, n)[:, None]
        pts.extend(a * (1 - t) + b * t)
    return np.array(pts)


def cells_on(gmap: GeometricMap, path: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pts = sample(path)
    col = np.floor((pts[:, 0] - gmap.info.origin_x_m) / RES).astype(int)
    row = np.floor((pts[:, 1] - gmap.info.origin_y_m) / RES).astype(int)
    return row, col


def test_route_goes_through_the_door_and_stays_navigable() -> None:
    gmap = two_rooms_with_door()
    start, goal = (1.0, 0.6), (5.0, 0.6)
    path = plan_path(gmap, start, goal)
    assert path is not None
    assert path.shape[1] == 2 and 2 <= path.shape[0] <= 12
    assert np.allclose(path[0], start) and np.allclose(path[-1], goal)
    row, col = cells_on(gmap, path)
    assert gmap.nav[row, col].all()
    assert row.max() >= 40  # through the door
    route = plan_route_on(gmap, start, goal)
    assert isinstance(route, Route)
    assert route.length_m > 5.0  # the straight line through the wall is 4 m


def test_route_avoids_unknown_cells() -> None:
    gmap = two_rooms_with_door()
    cells = np.array(gmap.cells)
    cells[10:50, 20:30] = UNKNOWN  # an unknown block between start and goal
    gmap = GeometricMap(cells, gmap.info, P)
    path = plan_path(gmap, (0.5, 1.5), (2.5, 1.5))
    assert path is not None
    row, col = cells_on(gmap, path)
    assert not np.any(gmap.cells[row, col] == UNKNOWN)
    assert gmap.nav[row, col].all()


def test_route_avoids_forbidden_circles() -> None:
    gmap = two_rooms_with_door()
    circle = (1.5, 1.5, 0.9)
    path = plan_path(gmap, (0.4, 1.5), (2.6, 1.5), forbidden_circles=[circle])
    assert path is not None
    row, col = cells_on(gmap, path)
    assert not rasterise_circles(gmap.info, [circle])[row, col].any()
    assert gmap.nav[row, col].all()
    # A circle that closes the door makes the other room unreachable.
    blocked = plan_route_on(gmap, (1.0, 0.6), (5.0, 0.6), forbidden_circles=[(3.05, 2.45, 0.8)])
    assert isinstance(blocked, Unreachable)
    assert "not connected" in blocked.reason


def test_start_inside_the_inflation_margin_or_a_circle_escapes_first() -> None:
    gmap = two_rooms_with_door()
    start = (0.15, 1.5)  # 0.05 m from the wall surface: inside the margin
    assert not gmap.nav[int(1.5 / RES), int(0.15 / RES)]
    path = plan_path(gmap, start, (2.0, 1.5))
    assert path is not None
    assert np.allclose(path[0], start)
    row, col = cells_on(gmap, path[1:])
    assert gmap.nav[row, col].all()
    inside = plan_path(gmap, (1.5, 1.5), (2.6, 1.5), forbidden_circles=[(1.5, 1.5, 0.5)])
    assert inside is not None
    row, col = cells_on(gmap, inside[1:])
    assert not rasterise_circles(gmap.info, [(1.5, 1.5, 0.5)])[row, col].any()


def test_unreachable_goals_are_reported() -> None:
    gmap = two_rooms_with_door()
    cells = np.array(gmap.cells)
    cells[:, 60:62] = OCCUPIED  # close the door
    closed = GeometricMap(cells, gmap.info, P)
    route = plan_route_on(closed, (1.0, 1.0), (5.0, 1.0))
    assert isinstance(route, Unreachable)
    assert plan_path(closed, (1.0, 1.0), (5.0, 1.0)) is None
    far = plan_route_on(closed, (1.0, 1.0), (40.0, 40.0))
    assert isinstance(far, Unreachable) and "goal" in far.reason
    stuck = plan_route_on(closed, (-5.0, -5.0), (1.0, 1.0))
    assert isinstance(stuck, Unreachable) and "start" in stuck.reason


def test_goal_inside_an_obstacle_is_snapped_next_to_it() -> None:
    gmap = two_rooms_with_door()
    route = plan_route_on(gmap, (1.0, 1.0), (1.5, 0.03))  # in the bottom wall
    assert isinstance(route, Route)
    gx, gy = route.goal_xy_m
    assert gmap.nav[int(gy / RES), int(gx / RES)]
    assert np.hypot(gx - 1.5, gy - 0.03) <= 1.0


def test_routes_in_explored_houses_stay_in_navigable_space() -> None:
    house = synthetic_house(240, 240, seed=2)
    grid = explore(house, P, n_poses=40, seed=2)
    gmap = GeometricMap(np.array(grid.cells), grid.info, P)
    rng = np.random.default_rng(0)
    rr, cc = np.nonzero(gmap.nav)
    found = 0
    for _ in range(10):
        a, b = rng.choice(rr.size, 2, replace=False)
        start = (
            grid.info.origin_x_m + (cc[a] + 0.5) * RES,
            grid.info.origin_y_m + (rr[a] + 0.5) * RES,
        )
        goal = (
            grid.info.origin_x_m + (cc[b] + 0.5) * RES,
            grid.info.origin_y_m + (rr[b] + 0.5) * RES,
        )
        route = plan_route_on(gmap, start, goal)
        same = gmap.coarse.fine_label[rr[a], cc[a]] == gmap.coarse.fine_label[rr[b], cc[b]]
        assert isinstance(route, Route) == bool(same)
        if isinstance(route, Route):
            found += 1
            row, col = cells_on(gmap, route.path_xy_m)
            assert gmap.nav[row, col].all()
            assert house.free[
                row - round(-grid.info.origin_y_m / RES), col - round(-grid.info.origin_x_m / RES)
            ].all()
    assert found >= 5


def test_a_goal_behind_a_wall_is_not_snapped_to_the_wall_s_near_side() -> None:
    """The room beyond the door is closed by a forbidden circle: a goal 0.4 m beyond the
    middle wall is within the snap radius of cells on the robot's side, but the robot
    standing there would face the wall, never the goal; the route says unreachable."""
    gmap = two_rooms_with_door()
    door = (3.05, 2.45, 0.8)
    goal = (3.5, 1.0)  # free cell of the right room, 0.4 m past the wall at x = 3.0-3.1
    route = plan_route_on(gmap, (1.0, 1.0), goal, forbidden_circles=[door])
    assert isinstance(route, Unreachable)
    assert "behind an obstacle" in route.reason
    # Without the circle the same goal is reached through the door, on the goal itself.
    through = plan_route_on(gmap, (1.0, 1.0), goal)
    assert isinstance(through, Route)
    assert np.allclose(through.goal_xy_m, goal, atol=RES)


def test_a_goal_inside_furniture_is_still_snapped_in_front_of_it() -> None:
    """An object's position on its own mapped furniture (occupied, then unknown inside)
    is snapped to the free cell in front: only a free cell beyond an obstacle makes the
    goal 'behind' it."""
    gmap = two_rooms_with_door()
    cells = np.array(gmap.cells)
    cells[20:30, 20:30] = UNKNOWN  # a cabinet's unseen inside ...
    cells[20, 20:30] = cells[29, 20:30] = OCCUPIED  # ... its mapped sides
    cells[20:30, 20] = cells[20:30, 29] = OCCUPIED
    furnished = GeometricMap(cells, gmap.info, P)
    route = plan_route_on(furnished, (1.25, 0.4), (1.25, 1.25))  # the cabinet's centre
    assert isinstance(route, Route)
    gx, gy = route.goal_xy_m
    assert furnished.nav[int(gy / RES), int(gx / RES)]
    assert np.hypot(gx - 1.25, gy - 1.25) <= 1.0

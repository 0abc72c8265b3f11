"""The differential-drive base and its pure-pursuit follower."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common.world.fixtures import one_room_house, two_room_house
from common.world.house import House
from common.world.load import load_house
from common.world.params import BaseParams
from services.sim_bridge.base import BaseGoal, DiffDriveBase

PARAMS = BaseParams()
HOUSE = two_room_house()


def _base(x: float, y: float, yaw: float = 0.0, house=HOUSE) -> DiffDriveBase:  # type: ignore[no-untyped-def]
    return DiffDriveBase(house=house, params=PARAMS, x_m=x, y_m=y, yaw_rad=yaw)


def _run(
    base: DiffDriveBase, goal: BaseGoal, seconds: float, dt: float = 0.1
) -> list[tuple[float, float]]:
    speeds = []
    for _ in range(round(seconds / dt)):
        base.step(dt, goal)
        speeds.append((base.v_mps, base.w_radps))
        if base.status in ("done", "blocked"):
            break
    return speeds


def test_reaches_goal_through_the_door_within_tolerance_and_limits() -> None:
    base = _base(1.5, 1.8)
    path = np.array([[1.5, 1.8], [3.0, 2.3], [4.5, 4.15], [5.5, 4.15], [6.2, 3.0], [6.6, 1.2]])
    speeds = _run(base, BaseGoal(path, goal_id=1), 60.0)
    assert base.status == "done"
    assert math.hypot(base.x_m - 6.6, base.y_m - 1.2) <= PARAMS.goal_tolerance_m
    v = np.array(speeds)
    assert np.all(np.abs(v[:, 0]) <= PARAMS.v_max_mps + 1e-9)
    assert np.all(np.abs(v[:, 1]) <= PARAMS.w_max_radps + 1e-9)
    assert v[:, 0].max() == pytest.approx(PARAMS.v_max_mps)  # it does go at full speed
    assert base.collisions == 0
    length = float(np.hypot(*np.diff(path, axis=0).T).sum())
    assert length - 0.2 < base.distance_m < length * 1.1


def test_straight_line_time_respects_speed_limit() -> None:
    house = one_room_house(width_m=10.0, depth_m=3.0)
    base = _base(1.0, 1.5, house=house)
    goal = BaseGoal(np.array([[1.0, 1.5], [7.0, 1.5]]), goal_id=1)
    elapsed = 0.0
    while base.status != "done" and elapsed < 30.0:
        base.step(0.1, goal)
        elapsed += 0.1
    assert base.status == "done"
    # 6 m at 0.6 m/s is 10 s at least; acceleration and braking add a little.
    assert 10.0 <= elapsed <= 12.5
    assert abs(base.y_m - 1.5) < 0.02


def test_turns_in_place_towards_a_goal_behind() -> None:
    house = one_room_house(width_m=6.0, depth_m=6.0)
    base = _base(3.0, 3.0, yaw=0.0, house=house)
    goal = BaseGoal(np.array([[1.0, 3.0]]), goal_id=1)
    base.step(0.5, goal)
    assert math.hypot(base.x_m - 3.0, base.y_m - 3.0) < 0.01  # still turning on the spot
    _run(base, goal, 20.0)
    assert base.status == "done"
    assert math.hypot(base.x_m - 1.0, base.y_m - 3.0) <= PARAMS.goal_tolerance_m


def test_dwells_then_done() -> None:
    house = one_room_house(width_m=6.0, depth_m=3.0)
    base = _base(1.0, 1.5, house=house)
    goal = BaseGoal(np.array([[1.0, 1.5], [2.0, 1.5]]), dwell_s=3.0, goal_id=1)
    t = 0.0
    while base.status != "dwelling":
        base.step(0.1, goal)
        t += 0.1
        assert t < 10.0
    dwell_start = t
    x = base.x_m
    while base.status == "dwelling":
        base.step(0.1, goal)
        t += 0.1
    assert base.status == "done"
    assert t - dwell_start == pytest.approx(3.0, abs=0.15)
    assert abs(base.x_m - x) < 0.02


def test_stop_halts_the_base() -> None:
    house = one_room_house(width_m=10.0, depth_m=3.0)
    base = _base(1.0, 1.5, house=house)
    _run(base, BaseGoal(np.array([[1.0, 1.5], [8.0, 1.5]]), goal_id=1), 2.0)
    assert base.v_mps > 0.3
    stop = BaseGoal(np.zeros((0, 2)), stop=True, goal_id=2)
    base.step(1.0, stop)
    x = base.x_m
    base.step(1.0, stop)
    assert base.status == "stopped" and base.v_mps == 0.0 and base.x_m == x


def test_same_goal_resent_keeps_progress_new_goal_replaces() -> None:
    house = one_room_house(width_m=10.0, depth_m=3.0)
    base = _base(1.0, 1.5, house=house)
    path = np.array([[1.0, 1.5], [8.0, 1.5]])
    base.step(1.0, BaseGoal(path, goal_id=1))
    first = base.goal
    base.step(0.1, BaseGoal(path.copy(), goal_id=1))
    assert base.goal is first
    base.step(0.1, BaseGoal(path, goal_id=2))
    assert base.goal is not first


def test_collision_with_wall_stops_and_is_reported() -> None:
    base = _base(3.0, 1.8)
    # Straight through the shared wall at x = 5 (no door there).
    goal = BaseGoal(np.array([[3.0, 1.8], [7.0, 1.8]]), goal_id=1)
    _run(base, goal, 20.0)
    assert base.status == "blocked"
    assert base.collisions == 1
    assert base.x_m < 5.0 - PARAMS.radius_m + 0.05
    assert base.clearance_at(base.x_m, base.y_m) >= PARAMS.radius_m - 0.03
    # Resending the same goal does not push further nor count again.
    _run(base, goal, 2.0)
    assert base.collisions == 1


@settings(
    max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow]
)
@given(
    st.lists(st.tuples(st.floats(-1.0, 9.0), st.floats(-1.0, 6.0)), min_size=1, max_size=5),
    st.floats(-math.pi, math.pi),
)
def test_never_passes_through_walls(points: list[tuple[float, float]], yaw: float) -> None:
    base = _base(1.5, 1.8, yaw)
    start_room = HOUSE.room_at(1.5, 1.8)
    path = np.array([(1.5, 1.8), *points])
    goal = BaseGoal(path, goal_id=1)
    for _ in range(150):
        base.step(0.1, goal)
        assert base.clearance_at(base.x_m, base.y_m) >= PARAMS.radius_m - 0.03
        assert HOUSE.is_free(base.x_m, base.y_m)
        assert abs(base.v_mps) <= PARAMS.v_max_mps + 1e-9
        assert abs(base.w_radps) <= PARAMS.w_max_radps + 1e-9
        if base.status in ("done", "blocked"):
            break
    # Leaving the living room means going through the door (near the top of the wall).
    if HOUSE.room_at(base.x_m, base.y_m) != start_room:
        assert base.distance_m > 3.0


def test_collision_retry_does_not_count_twice() -> None:
    base = _base(3.0, 1.8)
    goal = BaseGoal(np.array([[3.0, 1.8], [7.0, 1.8]]), goal_id=1)
    _run(base, goal, 20.0)
    assert base.status == "blocked" and base.collisions == 1
    for _ in range(round(3 * PARAMS.blocked_retry_s / 0.1)):
        base.step(0.1, goal)
    assert base.collisions == 1
    assert base.x_m < 5.0 - PARAMS.radius_m + 0.05


def _grid_path(house: House, margin_m: float, start: tuple[int, int], goal: tuple[int, int]):  # type: ignore[no-untyped-def]
    """A shortest 8-connected path through the cells whose centre is farther than
    radius + margin from every blocked cell centre (a planner's navigable space)."""
    from collections import deque

    from scipy import ndimage

    nav = ndimage.distance_transform_edt(~house.occupancy) * house.resolution_m
    nav = nav > PARAMS.radius_m + margin_m
    rows, cols = nav.shape
    prev = {start: start}
    queue = deque([start])
    while queue:
        cell = queue.popleft()
        if cell == goal:
            break
        r, c = cell
        for dr, dc in ((1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)):
            nxt = (r + dr, c + dc)
            if 0 <= nxt[0] < rows and 0 <= nxt[1] < cols and nav[nxt] and nxt not in prev:
                prev[nxt] = cell
                queue.append(nxt)
    if goal not in prev:
        return None
    path = [goal]
    while path[-1] != start:
        path.append(prev[path[-1]])
    return np.array([house.cell_centre(r, c) for r, c in reversed(path)])


def test_follows_grid_paths_planned_with_a_small_margin_without_contact() -> None:
    from common.world.generator import generate_house
    from common.world.reachability import robot_free_mask

    followed = 0
    for seed in (0, 3):
        house = generate_house(seed)
        free = robot_free_mask(house, 0.25)
        rr, cc = np.nonzero(free)
        rng = np.random.default_rng(seed)
        for _ in range(4):
            a, b = rng.choice(rr.size, 2, replace=False)
            path = _grid_path(house, 0.02, (int(rr[a]), int(cc[a])), (int(rr[b]), int(cc[b])))
            if path is None:
                continue
            base = DiffDriveBase(
                house=house, params=PARAMS, x_m=path[0, 0], y_m=path[0, 1], yaw_rad=0.0
            )
            _run(base, BaseGoal(path, goal_id=1), 200.0)
            assert base.status == "done" and base.collisions == 0, (seed, path[0], path[-1])
            followed += 1
    assert followed >= 6


def test_new_goal_starts_from_the_nearest_part_of_its_path() -> None:
    # A dense path from far behind the robot: the follower joins it where the robot is.
    house = one_room_house(width_m=10.0, depth_m=3.0)
    base = _base(6.0, 1.5, house=house)
    xs = np.arange(1.0, 9.0, 0.05)
    path = np.stack([xs, np.full_like(xs, 1.5)], axis=1)
    _run(base, BaseGoal(path, goal_id=1), 20.0)
    assert base.status == "done"
    assert base.distance_m < 3.3  # from x = 6 to x = 9, not back to x = 1


def test_a_turn_in_place_turns_the_angle_then_follows_the_path() -> None:
    house = two_room_house()
    x, y = house.start.x_m, house.start.y_m
    base = DiffDriveBase(house=house, params=BaseParams(), x_m=x, y_m=y, yaw_rad=0.3)
    goal = BaseGoal(path_xy_m=np.array([[x, y]]), turn_rad=2 * math.pi, goal_id=1)
    turned, last = 0.0, base.yaw_rad
    for _ in range(100):
        base.step(0.1, goal)
        turned += (base.yaw_rad - last + math.pi) % (2 * math.pi) - math.pi
        last = base.yaw_rad
        if base.status == "done":
            break
    assert base.status == "done"
    assert turned == pytest.approx(2 * math.pi, abs=0.05)
    assert (base.x_m, base.y_m) == (x, y)  # in place


def test_after_a_contact_the_base_faces_the_path_before_driving_on() -> None:
    """Between the sofa and the coffee table of the two-room house (clearance 0.2 m),
    heading 0.4 rad off the path: the first arc touches the coffee table; on the retry
    the base turns in place to the path and follows it out, instead of touching the table
    again and again for ever (a robot frozen there for the rest of an episode)."""
    base = _base(2.42, 3.65, -0.36)
    assert base.clearance_at(2.42, 3.65) == pytest.approx(0.2)
    goal = BaseGoal(np.array([[2.42, 3.65], [2.82, 3.67], [3.18, 3.67], [3.5, 3.67]]), goal_id=1)
    for _ in range(200):
        base.step(0.1, goal)
        if base.status == "done":
            break
    assert base.status == "done"
    assert base.x_m > 3.3
    assert base.collisions == 1


def _touching_the_south_wall(house: House) -> tuple[float, float]:
    """A spot 2 m along the south wall whose clearance is the radius exactly (the robot
    in contact)."""
    base = _base(2.0, 1.0, house=house)
    y = 1.0
    while base.clearance_at(2.0, y - 0.005) >= PARAMS.radius_m:
        y -= 0.005
    return 2.0, y


def test_a_path_grazing_the_wall_is_slid_off_not_pushed_into_for_ever() -> None:
    house = one_room_house(width_m=10.0, depth_m=3.0)
    x, y = _touching_the_south_wall(house)
    # The path first dips 3 cm into the wall's range, then runs along the room.
    path = np.array([[x, y], [x + 0.2, y - 0.03], [x + 3.0, y + 0.5]])
    base = _base(x, y, -0.15, house=house)
    goal = BaseGoal(path, goal_id=1)
    for _ in range(300):
        base.step(0.1, goal)
        assert base.clearance_at(base.x_m, base.y_m) >= PARAMS.radius_m - 0.03
        if base.status == "done":
            break
    assert base.status == "done"
    assert math.hypot(base.x_m - (x + 3.0), base.y_m - (y + 0.5)) <= PARAMS.goal_tolerance_m


def test_a_goal_straight_into_a_wall_slides_a_little_then_gives_up() -> None:
    base = _base(3.0, 1.8)
    goal = BaseGoal(np.array([[3.0, 1.8], [7.0, 1.8]]), goal_id=1)
    for _ in range(300):
        base.step(0.1, goal)
    assert base.status == "blocked" and base.x_m < 5.0 - PARAMS.radius_m + 0.05
    # At most _ESCAPES slides of 8 cm each, within 120 degrees of the way on.
    assert abs(base.y_m - 1.8) <= 3 * 0.08 * math.sin(math.radians(60.0)) + 0.05


DEV = Path(__file__).resolve().parents[4] / "shared" / "data" / "procthor" / "dev"


@pytest.mark.skipif(not DEV.is_dir(), reason="the development houses are not beside the project")
def test_a_robot_stopped_at_a_cell_corner_in_a_tight_passage_gets_out() -> None:
    # Dev house_10, recorded: the robot stopped 0.1 mm east of a cell boundary and 4 mm
    # south of another, in a 0.41 m passage between two pieces of furniture; every
    # heading within 60 degrees of the way west starts in the cell to the west (nearer an
    # obstacle: the bumper refuses it); north-east, into the cell beside, is the way out.
    house = load_house(str(DEV / "house_10.json"))
    base = DiffDriveBase(house, PARAMS, 3.8500893955906013, 0.745577800527573, 2.341748989828611)
    path = np.array(
        [[3.8500894, 0.7455778], [3.825, 0.775], [3.575, 0.825], [2.475, 0.825], [2.375, 0.725]]
    )
    goal = BaseGoal(path, goal_id=18)
    for _ in range(200):
        base.step(0.1, goal)
        if base.status == "done":
            break
    assert base.status == "done"
    assert math.hypot(base.x_m - 2.375, base.y_m - 0.725) <= PARAMS.goal_tolerance_m

"""The simulator: determinism by seed, sensors from the true pose, coverage."""

from __future__ import annotations

import numpy as np
import pytest

from common.msgs import Header, NavGoal, NDArray, Pose2D
from common.world.fixtures import two_room_house
from common.world.frame_truth import decode_truth
from common.world.params import CameraParams, WorldParams
from services.sim_bridge.base import BaseGoal
from services.sim_bridge.simulator import Simulator, goal_from_msg

PATH = np.array([[1.5, 1.8], [3.0, 2.3], [4.5, 4.15], [5.5, 4.15], [6.2, 3.0], [6.6, 1.2]])


def _episode(seed: int) -> tuple[list[tuple[float, float, float]], list[np.ndarray], float]:
    sim = Simulator(two_room_house(), WorldParams(), seed)
    goal = BaseGoal(PATH, goal_id=1)
    poses, scans = [], []
    for _ in range(150):
        sim.step(0.1, goal)
        p = sim.pose
        poses.append((p.x_m, p.y_m, p.yaw_rad))
        scans.append(sim.scan()[3])
    return poses, scans, sim.observed_free_fraction()


def test_same_seed_same_episode() -> None:
    a, b = _episode(3), _episode(3)
    assert a[0] == b[0]
    for x, y in zip(a[1], b[1], strict=True):
        np.testing.assert_array_equal(x, y)
    assert a[2] == b[2]
    c = _episode(4)
    assert not np.array_equal(a[1][0], c[1][0])  # noise differs with the seed


def test_coverage_grows_and_is_a_fraction() -> None:
    sim = Simulator(two_room_house(), WorldParams(), 0)
    assert sim.observed_free_fraction() == 0.0
    sim.scan()
    first = sim.observed_free_fraction()
    assert 0.05 < first < 0.6
    goal = BaseGoal(PATH, goal_id=1)
    for _ in range(200):
        sim.step(0.1, goal)
        sim.scan()
    assert first < sim.observed_free_fraction() <= 1.0
    assert sim.base_status == "done"
    assert sim.collisions == 0 and sim.distance_m > 5.0


def test_scan_and_camera_outputs() -> None:
    sim = Simulator(two_room_house(), WorldParams(), 0)
    angle_min, inc, range_max, ranges = sim.scan()
    assert ranges.dtype == np.float32 and ranges.shape == (220,)
    assert angle_min == pytest.approx(-np.radians(55.0))
    assert angle_min + inc * 219 == pytest.approx(np.radians(55.0))
    assert range_max == 4.0
    png, depth, k = sim.camera()
    assert png[:8] == b"\x89PNG\r\n\x1a\n"
    assert depth.shape == (240, 320) and depth.dtype == np.float32
    assert (k.width_px, k.height_px) == (320, 240)
    assert decode_truth(png).room_type == "living room"
    row_sim = Simulator(two_room_house(), WorldParams(camera=CameraParams(depth="row")), 0)
    assert row_sim.camera()[1].shape == (320,)


def test_goal_from_msg() -> None:
    header = Header(robot_id="r", stamp_s=0.0, seq=0)
    msg = NavGoal(
        header=header,
        goal_id=5,
        goal=Pose2D(x_m=2.0, y_m=1.0, yaw_rad=0.0),
        path_xy_m=NDArray.from_array(np.array([[0.0, 0.0], [2.0, 1.0]])),
        dwell_s=4.0,
    )
    goal = goal_from_msg(msg)
    assert goal.goal_id == 5 and goal.dwell_s == 4.0 and not goal.stop
    np.testing.assert_array_equal(goal.path_xy_m, [[0.0, 0.0], [2.0, 1.0]])
    empty = msg.model_copy(update={"path_xy_m": NDArray.from_array(np.zeros((0, 2)))})
    np.testing.assert_array_equal(goal_from_msg(empty).path_xy_m, [[2.0, 1.0]])


def test_reported_pose_noise_is_optional() -> None:
    sim = Simulator(two_room_house(), WorldParams(), 0)
    assert sim.reported_pose() == sim.pose
    noisy = WorldParams(base=WorldParams().base.model_copy(update={"pose_noise_std_m": 0.05}))
    sim = Simulator(two_room_house(), noisy, 0)
    assert sim.reported_pose() != sim.pose


def test_a_full_turn_in_a_small_room_covers_it() -> None:
    from common.world.fixtures import one_room_house

    sim = Simulator(one_room_house(), WorldParams(), 0)
    for k in range(8):
        sim.base.yaw_rad = k * np.pi / 4
        sim.scan()
    assert sim.observed_free_fraction() > 0.99


def test_depth_row_agrees_with_the_lidar_on_walls() -> None:
    from common.world.fixtures import one_room_house

    params = WorldParams(lidar=WorldParams().lidar.model_copy(update={"range_noise_std_m": 0.0}))
    sim = Simulator(one_room_house(width_m=5.0, depth_m=3.0), params, 0)
    sim.base.x_m, sim.base.y_m, sim.base.yaw_rad = 1.5, 1.2, 0.3
    angle_min, inc, _, ranges = sim.scan()
    _, depth, k = sim.camera()
    row = depth[int(k.cy_px)]
    checked = 0
    for col in range(0, k.width_px, 8):
        angle = -np.arctan((col + 0.5 - k.cx_px) / k.fx_px)  # left of the axis is positive
        beam = round((angle - angle_min) / inc)
        if not 1 <= beam < len(ranges) - 1 or abs(ranges[beam + 1] - ranges[beam - 1]) > 0.05:
            continue  # a corner between neighbouring beams
        # The depth image holds z along the axis: range times the cosine off the axis.
        assert row[col] == pytest.approx(ranges[beam] * np.cos(angle), abs=0.03)
        checked += 1
    assert checked > 20

"""Projection geometry: a box at a known column and depth lands at the right world point."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from common.msgs import CameraIntrinsics, Pose2D
from common.scene.projection import box_depth_m, column_bearing_rad, project_box
from common.scene.synthetic import instance_box

FX = 160.0 / math.tan(math.radians(79.0) / 2.0)
K = CameraIntrinsics(width_px=320, height_px=240, fx_px=FX, fy_px=FX, cx_px=160.0, cy_px=120.0)


def test_centre_column_is_straight_ahead() -> None:
    assert column_bearing_rad(160.0, K) == 0.0
    assert column_bearing_rad(0.0, K) == pytest.approx(math.radians(79.0) / 2.0)
    assert column_bearing_rad(320.0, K) == pytest.approx(-math.radians(79.0) / 2.0)


def test_box_ahead_of_a_robot_facing_north() -> None:
    pose = Pose2D(x_m=1.0, y_m=2.0, yaw_rad=math.pi / 2)
    x, y = project_box((150.0, 0.0, 170.0, 240.0), 3.0, K, pose)
    assert (x, y) == pytest.approx((1.0, 5.0))


def test_box_right_of_the_axis() -> None:
    # column cx + fx: one metre right per metre of depth
    pose = Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    u = 160.0 + FX * 0.5
    x, y = project_box((u - 5, 0, u + 5, 240), 2.0, K, pose)
    assert (x, y) == pytest.approx((2.0, -1.0))


@given(
    st.floats(-0.6, 0.6),
    st.floats(0.5, 6.0),
    st.floats(-math.pi, math.pi),
    st.floats(-5, 5),
    st.floats(-5, 5),
)
def test_known_point_round_trip(bearing: float, z: float, yaw: float, x0: float, y0: float) -> None:
    pose = Pose2D(x_m=x0, y_m=y0, yaw_rad=yaw)
    # the true point at z-depth z and bearing b (left positive): lateral z tan(b)
    left = z * math.tan(bearing)
    tx = x0 + z * math.cos(yaw) - left * math.sin(yaw)
    ty = y0 + z * math.sin(yaw) + left * math.cos(yaw)
    u = 160.0 - FX * math.tan(bearing)
    x, y = project_box((u - 3, 50, u + 3, 200), z, K, pose)
    assert math.hypot(x - tx, y - ty) < 1e-6


def test_box_depth_is_the_median_of_valid_values() -> None:
    depth = np.full((240, 320), 5.0, dtype=np.float32)
    depth[100:200, 40:120] = 2.0
    depth[100:110, 40:120] = np.inf  # no return
    depth[190:200, 40:120] = 0.0  # invalid
    assert box_depth_m(depth, (40, 100, 120, 200), K) == pytest.approx(2.0)
    # a box mostly over the wall gives the wall
    assert box_depth_m(depth, (100, 100, 300, 200), K) == pytest.approx(5.0)
    assert box_depth_m(np.full((240, 320), np.inf, dtype=np.float32), (0, 0, 10, 10), K) is None


def test_box_depth_from_a_row_and_other_resolution() -> None:
    row = np.full(320, 4.0, dtype=np.float32)
    row[40:120] = 2.5
    assert box_depth_m(row, (40, 0, 120, 240), K) == pytest.approx(2.5)
    half = np.full((120, 160), 4.0, dtype=np.float32)
    half[50:100, 20:60] = 1.5
    assert box_depth_m(half, (40, 100, 120, 200), K) == pytest.approx(1.5)
    with pytest.raises(ValueError):
        box_depth_m(np.zeros((2, 2, 2), dtype=np.float32), (0, 0, 1, 1), K)


def test_synthetic_box_projects_back_to_the_object() -> None:
    pose = Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.3)
    box = instance_box(0.2, 3.0, 0.8, FX, 160.0)
    x, y = project_box(box, 3.0, K, pose)
    want = (
        3.0 * math.cos(0.3) - 3.0 * math.tan(0.2) * math.sin(0.3),
        3.0 * math.sin(0.3) + 3.0 * math.tan(0.2) * math.cos(0.3),
    )
    assert math.hypot(x - want[0], y - want[1]) < 0.02


def test_median_is_numpys_bit_for_bit() -> None:
    from common.scene.projection import _median

    rng = np.random.default_rng(0)
    for n in [*range(1, 40), 101, 1000, 1001]:
        for _ in range(50):
            v = rng.uniform(0.1, 10.0, n)
            if rng.random() < 0.3:
                v = np.round(v, 1)  # ties
            if rng.random() < 0.3:
                v = v.astype(np.float32).astype(np.float64)  # depth images are float32
            assert np.float64(_median(v)).tobytes() == np.float64(np.median(v)).tobytes()

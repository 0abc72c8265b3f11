"""The simulated lidar against the ground truth: a known wall and a known object."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.world.fixtures import box_object, one_room_house
from common.world.params import LidarParams
from services.sim_bridge.lidar import Lidar

NOISELESS = LidarParams(range_noise_std_m=0.0)


def _beam_angles(lidar: Lidar) -> np.ndarray:
    return lidar.angle_min_rad + lidar.angle_increment_rad * np.arange(lidar.params.beams)


def test_geometry_is_110_degrees_centred_on_heading() -> None:
    lidar = Lidar(one_room_house(), LidarParams())
    angles = _beam_angles(lidar)
    assert angles[0] == pytest.approx(-math.radians(55.0))
    assert angles[-1] == pytest.approx(math.radians(55.0))
    assert lidar.params.range_max_m == 4.0


def test_known_wall_distance() -> None:
    # Room [0, 4]^2, inner wall faces at 0.05 and 3.95; robot at (2, 2) facing +x.
    house = one_room_house()
    lidar = Lidar(house, NOISELESS)
    scan = lidar.scan(2.0, 2.0, 0.0, np.random.default_rng(0))
    angles = _beam_angles(lidar)
    # Beams within +-44 deg hit the east face x = 3.95 at 1.95 / cos(angle).
    east = np.abs(angles) < math.radians(44.0)
    expected = 1.95 / np.cos(angles[east])
    np.testing.assert_allclose(scan.ranges_m[east], expected, atol=1e-4)
    assert scan.ranges_m.dtype == np.float32


def test_known_wall_distance_rotated_pose() -> None:
    house = one_room_house()
    lidar = Lidar(house, NOISELESS)
    # Facing +y from (1, 1): the north face at y = 3.95 is 2.95 away along the axis.
    scan = lidar.scan(1.0, 1.0, math.pi / 2, np.random.default_rng(0))
    centre = lidar.params.beams // 2
    angles = _beam_angles(lidar)
    assert scan.ranges_m[centre] == pytest.approx(2.95 / math.cos(angles[centre]), abs=1e-4)


def test_known_object_blocks_beams() -> None:
    # A box whose near face is at x = 3.0, 1 m ahead of the robot.
    sofa = box_object("Sofa|1|0", "sofa", 3.0, 1.7, 3.5, 2.3, 0.8)
    house = one_room_house(objects=(sofa,))
    lidar = Lidar(house, NOISELESS)
    scan = lidar.scan(2.0, 2.0, 0.0, np.random.default_rng(0))
    angles = _beam_angles(lidar)
    # Beams whose ray meets x = 3 within the box's y extent hit it at 1 / cos(angle).
    y_at = 2.0 + np.tan(angles)
    on_box = (np.abs(angles) < 1.0) & (y_at > 1.72) & (y_at < 2.28)
    assert on_box.sum() > 10
    np.testing.assert_allclose(scan.ranges_m[on_box], 1.0 / np.cos(angles[on_box]), atol=1e-4)


def test_inf_beyond_range() -> None:
    house = one_room_house(width_m=12.0, depth_m=12.0)
    lidar = Lidar(house, NOISELESS)
    scan = lidar.scan(6.0, 6.0, 0.0, np.random.default_rng(0))
    assert np.all(np.isinf(scan.ranges_m))
    near = lidar.scan(9.0, 6.0, 0.0, np.random.default_rng(0))
    centre = lidar.params.beams // 2
    assert near.ranges_m[centre] == pytest.approx(2.95, abs=0.02)
    assert np.all(near.ranges_m[np.isfinite(near.ranges_m)] <= 4.0)


def test_noise_is_seeded_and_of_the_configured_size() -> None:
    house = one_room_house()
    params = LidarParams(range_noise_std_m=0.02, beams=2000)
    lidar = Lidar(house, params)
    a = lidar.scan(2.0, 2.0, 0.0, np.random.default_rng(7)).ranges_m
    b = lidar.scan(2.0, 2.0, 0.0, np.random.default_rng(7)).ranges_m
    np.testing.assert_array_equal(a, b)
    clean = Lidar(house, params.model_copy(update={"range_noise_std_m": 0.0}))
    truth = clean.scan(2.0, 2.0, 0.0, np.random.default_rng(0)).ranges_m
    err = (a - truth).astype(np.float64)
    assert abs(err.std() - 0.02) < 0.003
    assert abs(err.mean()) < 0.003


def test_swept_cells_stop_at_the_hit() -> None:
    house = one_room_house()
    lidar = Lidar(house, NOISELESS)
    scan = lidar.scan(2.0, 2.0, 0.0, np.random.default_rng(0))
    rows, cols = np.unravel_index(scan.swept_flat, house.occupancy.shape)
    xs = house.origin_x_m + (cols + 0.5) * house.resolution_m
    # Nothing behind the east wall (x > 4.0) was swept; the hit cells were.
    assert xs.max() < 4.0
    assert house.occupancy[rows, cols].any()
    assert house.free_mask[rows, cols].sum() > 100

"""The compiled ray march gives the numpy march's hits exactly: distances, faces, hit and
last-free cells, and the same swept cells, on real houses from random points."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.world.load import load_house
from common.world.reachability import robot_free_mask
from services.sim_bridge.raycast import GridRayCaster


@pytest.mark.parametrize("name,seed", [("generated", 3), ("generated", 7), ("two_room", 0)])
def test_compiled_march_equals_numpy(name: str, seed: int) -> None:
    house = load_house(name, seed)
    rng = np.random.default_rng(seed)
    free = robot_free_mask(house, 0.1)
    rows, cols = np.nonzero(free)
    for blocked in (house.occupancy, house.walls | (house.room_index < 0)):
        args = (blocked, house.origin_x_m, house.origin_y_m, house.resolution_m)
        numpy_caster = GridRayCaster(*args)
        compiled_caster = GridRayCaster(*args, compiled=True)
        for k in rng.choice(rows.size, 60):
            x, y = house.cell_centre(int(rows[k]), int(cols[k]))
            x += float(rng.uniform(-0.02, 0.02))
            angles = float(rng.uniform(-math.pi, math.pi)) + np.linspace(-1.0, 1.0, 200)
            angles[:4] = (0.0, math.pi / 2, math.pi, -math.pi / 2)  # along the axes
            range_m = float(rng.choice([0.3, 4.0, 40.0]))
            swept = bool(rng.random() < 0.5)
            a = numpy_caster.cast(x, y, angles, range_m, want_swept=swept)
            b = compiled_caster.cast(x, y, angles, range_m, want_swept=swept)
            for field in ("distance_m", "x_face", "hit_row", "hit_col", "free_row", "free_col"):
                assert np.array_equal(getattr(a, field), getattr(b, field)), field
            assert np.array_equal(np.unique(a.swept_flat), np.unique(b.swept_flat))
            assert swept or b.swept_flat.size == 0


def test_a_blocked_origin_is_the_same_on_both() -> None:
    blocked = np.ones((10, 10), dtype=bool)
    angles = np.linspace(0.0, 1.0, 5)
    a = GridRayCaster(blocked, 0.0, 0.0, 0.1).cast(0.5, 0.5, angles, 2.0, want_swept=True)
    b = GridRayCaster(blocked, 0.0, 0.0, 0.1, compiled=True).cast(0.5, 0.5, angles, 2.0)
    assert np.array_equal(a.distance_m, b.distance_m) and (a.distance_m == 0.0).all()

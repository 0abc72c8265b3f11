"""The compiled object pass of the camera (no pixels) gives the numpy renderer's depth,
object index and ground truth exactly, on real houses from random poses, many of them
next to furniture (objects cut by the image border, seen from inside their disc)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from common.world.house import House
from common.world.load import load_house
from common.world.params import CameraParams
from common.world.procthor import load_procthor
from common.world.reachability import robot_free_mask
from services.sim_bridge.camera import Camera

PROCTHOR_DEV = Path(__file__).resolve().parents[3].parent / "shared/data/procthor/dev"


def _poses(house: House, rng: np.random.Generator, n: int) -> list[tuple[float, float, float]]:
    free = robot_free_mask(house, 0.1)
    rows, cols = np.nonzero(free)
    xy = np.array([house.cell_centre(int(r), int(c)) for r, c in zip(rows, cols, strict=True)])
    poses = []
    for k in range(n):
        if k % 2 and house.objects:
            # Near an object: the free cell nearest a point beside it.
            obj = house.objects[int(rng.integers(len(house.objects)))]
            a = float(rng.uniform(-math.pi, math.pi))
            tx, ty = obj.x_m + 0.6 * math.cos(a), obj.y_m + 0.6 * math.sin(a)
            j = int(np.argmin(np.hypot(xy[:, 0] - tx, xy[:, 1] - ty)))
            yaw = math.atan2(obj.y_m - xy[j, 1], obj.x_m - xy[j, 0]) + float(rng.normal(0, 0.5))
        else:
            j = int(rng.integers(len(xy)))
            yaw = float(rng.uniform(-math.pi, math.pi))
        poses.append((float(xy[j, 0]) + float(rng.uniform(-0.02, 0.02)), float(xy[j, 1]), yaw))
    return poses


def _assert_same_frames(house: House, seed: int, n: int) -> None:
    params = CameraParams()
    reference = Camera(house, params)
    compiled = Camera(house, params, compiled=True)
    rng = np.random.default_rng(seed)
    drawn = 0
    for x, y, yaw in _poses(house, rng, n):
        a = reference.render(x, y, yaw, pixels=False)
        b = compiled.render(x, y, yaw, pixels=False)
        c = reference.render(x, y, yaw, pixels=True)
        for other in (b, c):
            assert np.array_equal(a.depth_m, other.depth_m)
            assert np.array_equal(a.object_index, other.object_index)
            assert a.truth == other.truth
        drawn += len(a.truth.instances)
    assert drawn > n  # objects were in view: a real comparison


@pytest.mark.parametrize("name,seed", [("generated", 3), ("generated", 5), ("two_room", 0)])
def test_compiled_objects_equal_numpy(name: str, seed: int) -> None:
    _assert_same_frames(load_house(name, seed), seed, 40)


def test_compiled_objects_equal_numpy_on_procthor_houses() -> None:
    paths = sorted(PROCTHOR_DEV.glob("house_0*.json"))[:3]
    if not paths:
        pytest.skip("no ProcTHOR development houses here")
    for i, path in enumerate(paths):
        _assert_same_frames(load_procthor(path), i, 40)

"""Inflation and forbidden circles (navigable space, paper §IV-A, §IV-C)."""

from __future__ import annotations

import numpy as np
import pytest

from common.grid.inflation import (
    disk_offsets,
    inflate,
    inflate_reference,
    navigable,
    rasterise_circles,
)
from common.msgs import GridInfo


@pytest.mark.parametrize("radius", [1.0, 1.5, 2.0, 3.6, 4.0, 5.3, 7.0])
def test_inflation_by_rectangles_equals_stamping_the_disk(radius: float) -> None:
    rng = np.random.default_rng(int(radius * 10))
    for _ in range(5):
        shape = (int(rng.integers(5, 80)), int(rng.integers(5, 80)))
        mask = rng.random(shape) < rng.uniform(0.005, 0.2)
        assert np.array_equal(inflate(mask, radius), inflate_reference(mask, radius))


def test_one_occupied_cell_blocks_the_disk_of_the_robot_radius() -> None:
    cells = np.zeros((21, 21), dtype=np.int8)
    cells[10, 10] = 100
    cells[0, :] = -1
    nav = navigable(cells, 0.05, 0.18)
    dy, dx = disk_offsets(0.18 / 0.05)
    blocked = np.zeros((21, 21), dtype=bool)
    blocked[10 + dy, 10 + dx] = True
    assert np.array_equal(~nav[1:], blocked[1:])
    assert not nav[0].any()  # unknown is not navigable (and not inflated)
    assert nav[1].all()


def test_circles_are_rasterised_by_cell_centre() -> None:
    info = GridInfo(resolution_m=0.1, origin_x_m=0.0, origin_y_m=0.0, rows=20, cols=20)
    mask = rasterise_circles(info, [(1.0, 1.0, 0.3), (5.0, 5.0, 1.0)])
    rr, cc = np.nonzero(mask)
    x, y = (cc + 0.5) * 0.1, (rr + 0.5) * 0.1
    assert np.all(np.hypot(x - 1.0, y - 1.0) <= 0.3 + 1e-9)
    assert int(mask.sum()) == 32  # 6 x 6 centres but the 4 corners; the far one is outside

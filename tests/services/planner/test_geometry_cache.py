"""A planning stage reuses the last stage's geometric map while the grid is unchanged, and
answers exactly as a map built afresh."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from common.grid.synthetic import synthetic_house
from common.msgs import GridInfo
from common.settings import Settings
from services.planner.geometry import GeometryCache, PlanningGeometry

SETTINGS = Settings()


def _grid() -> tuple[npt.NDArray[np.int8], GridInfo]:
    house = synthetic_house(120, 160, seed=2)
    cells = np.where(house.occupied, 100, 0).astype(np.int8)
    return cells, house.info


def test_unchanged_grid_reuses_the_map_and_answers_the_same() -> None:
    cells, info = _grid()
    cache = GeometryCache()
    robot = (1.0, 1.0)
    targets = np.array([[6.5, 4.5], [2.0, 5.0], [7.0, 1.2]])
    first = PlanningGeometry(cells, info, robot, SETTINGS, cache)
    again = PlanningGeometry(cells.copy(), info, (1.2, 1.1), SETTINGS, cache)
    fresh = PlanningGeometry(cells, info, (1.2, 1.1), SETTINGS)
    assert again.gmap is first.gmap and cache.hits == 1
    assert np.array_equal(again.robot_distances(targets), fresh.robot_distances(targets))
    forbidden = [(4.0, 3.0, 0.8)]
    for x, y in targets:
        a, b = again.path_to(x, y, forbidden), fresh.path_to(x, y, forbidden)
        assert (a is None) == (b is None)
        if a is not None and b is not None:
            assert np.array_equal(a, b)
    assert first.gmap.avoiding(forbidden) is first.gmap.avoiding(list(forbidden))


def test_a_changed_cell_or_an_update_in_place_makes_a_new_map() -> None:
    cells, info = _grid()
    cache = GeometryCache()
    first = PlanningGeometry(cells, info, (1.0, 1.0), SETTINGS, cache)
    cells[60, 80] = 100 if cells[60, 80] == 0 else 0  # the grid updated in place
    assert first.gmap.cells[60, 80] != cells[60, 80]  # the cached map kept its own copy
    second = PlanningGeometry(cells, info, (1.0, 1.0), SETTINGS, cache)
    assert second.gmap is not first.gmap and cache.hits == 0

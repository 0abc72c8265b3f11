"""Geodesic distances against exact fine-grid Dijkstra, within the documented bounds."""

from __future__ import annotations

import numpy as np
import pytest

from common.grid.geodesic import components, exact_pairwise, grid_graph, voronoi_pairwise
from common.grid.geometric_map import (
    GeometricMap,
    distance_step,
    distances_from,
    pairwise_distances,
)
from common.grid.occupancy import FREE, OCCUPIED, UNKNOWN
from common.grid.params import GridParams
from common.grid.synthetic import explore, synthetic_house
from common.msgs import GridInfo

P = GridParams()
S = P.geodesic_resolution_m
S_PAIR = P.pairwise_resolution_m


def sample_points(gmap: GeometricMap, n: int, seed: int) -> np.ndarray:
    rr, cc = np.nonzero(gmap.nav)
    pick = np.random.default_rng(seed).choice(rr.size, n, replace=False)
    info = gmap.info
    return np.stack(
        [
            info.origin_x_m + (cc[pick] + 0.5) * info.resolution_m,
            info.origin_y_m + (rr[pick] + 0.5) * info.resolution_m,
        ],
        axis=1,
    )


def exact_fine(gmap: GeometricMap, pts: np.ndarray) -> np.ndarray:
    labels, _ = components(gmap.nav)
    graph = grid_graph(labels, gmap.info)
    return exact_pairwise(graph, graph.nodes_near(pts, 1.0))


@pytest.mark.parametrize("seed", range(6))
def test_distances_match_exact_dijkstra_within_the_bound(seed: int) -> None:
    house = synthetic_house(220, 260, seed=seed)
    grid = explore(house, P, n_poses=40, seed=seed)
    gmap = GeometricMap(np.array(grid.cells), grid.info, P)
    pts = sample_points(gmap, 21, seed)
    step = distance_step(gmap, (float(pts[0, 0]), float(pts[0, 1])), pts[1:])
    exact = exact_fine(gmap, pts)

    row, row_exact = step.robot_row, exact[0, 1:]
    assert np.array_equal(np.isfinite(row), np.isfinite(row_exact))
    ok = np.isfinite(row_exact)
    assert np.all(np.abs(row[ok] - row_exact[ok]) <= 2 * S + 0.03 * row_exact[ok])

    pw, pw_exact = step.pairwise, exact[1:, 1:]
    assert np.array_equal(np.isfinite(pw), np.isfinite(pw_exact))
    assert np.array_equal(pw, pw.T)
    ok = np.isfinite(pw_exact)
    d, e = pw[ok], pw_exact[ok]
    assert np.all(d >= e - (2 * S_PAIR + 0.03 * e))
    assert np.all(d <= 1.25 * e + 2 * S_PAIR)
    assert np.all(np.diag(pw) == 0.0)


def test_pairwise_is_an_upper_bound_of_the_coarse_distance() -> None:
    house = synthetic_house(200, 200, seed=9)
    grid = explore(house, P, n_poses=30, seed=9)
    gmap = GeometricMap(np.array(grid.cells), grid.info, P)
    pts = sample_points(gmap, 25, 1)
    coarse = gmap.pairwise_coarse
    nodes = coarse.nodes_for(pts, 1.0)
    approx = voronoi_pairwise(coarse.graph, nodes)
    exact = exact_pairwise(coarse.graph, nodes)
    ok = np.isfinite(exact)
    assert np.array_equal(np.isfinite(approx), ok)
    assert np.all(approx[ok] >= exact[ok] - 1e-9)


def two_rooms() -> tuple[np.ndarray, GridInfo]:
    """Two free rooms separated by a wall, known everywhere."""
    cells = np.full((60, 120), FREE, dtype=np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = OCCUPIED
    cells[:, 60:62] = OCCUPIED
    info = GridInfo(resolution_m=0.05, origin_x_m=0.0, origin_y_m=0.0, rows=60, cols=120)
    return cells, info


def test_disconnected_and_unknown_targets_are_unreachable() -> None:
    cells, info = two_rooms()
    cells[20:40, 90:110] = UNKNOWN
    gmap = GeometricMap(cells, info, P)
    targets = np.array([[2.0, 1.5], [4.0, 1.5], [5.0, 1.5], [50.0, 50.0]])
    row = distances_from(gmap, (1.0, 1.5), targets)
    assert abs(row[0] - 1.0) <= 2 * S
    assert np.isinf(row[1:]).all()
    pw = pairwise_distances(gmap, targets)
    assert np.isinf(pw[0, 1:]).all()
    assert np.isinf(pw[1:, 0]).all()


def test_a_door_connects_the_rooms_at_the_length_of_the_detour() -> None:
    cells, info = two_rooms()
    cells[45:58, 60:62] = FREE  # a 0.65 m door at the far end of the wall
    gmap = GeometricMap(cells, info, P)
    a, b = (1.5, 1.5), (4.5, 1.5)
    d = distances_from(gmap, a, [b])[0]
    exact = exact_fine(gmap, np.array([a, b]))[0, 1]
    assert np.isfinite(d) and d > 3.0
    assert abs(d - exact) <= 2 * S + 0.03 * exact


def test_pairwise_in_an_empty_room_is_within_the_bound_of_the_coarse_distance() -> None:
    cells = np.zeros((200, 200), dtype=np.int8)
    cells[:2, :] = cells[-2:, :] = cells[:, :2] = cells[:, -2:] = OCCUPIED
    info = GridInfo(resolution_m=0.05, origin_x_m=0.0, origin_y_m=0.0, rows=200, cols=200)
    gmap = GeometricMap(cells, info, P)
    pts = np.random.default_rng(0).uniform(0.5, 9.5, (30, 2))
    approx = pairwise_distances(gmap, pts)
    coarse = gmap.pairwise_coarse
    exact = exact_pairwise(coarse.graph, coarse.nodes_for(pts, 1.0))
    assert np.all(approx >= exact - 1e-9)
    assert np.all(approx <= 1.25 * exact + 2 * S_PAIR)


def test_a_sliver_is_not_cut_through_by_the_coarser_pairwise_graph() -> None:
    """A one-cell wall of non-navigable cells with a gap at one end: the pair on either
    side near the closed end is far apart, on every graph."""
    rows, cols = 100, 100
    cells = np.zeros((rows, cols), dtype=np.int8)
    info = GridInfo(resolution_m=0.05, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)
    gmap = GeometricMap(cells, info, P)
    nav = np.ones((rows, cols), dtype=bool)
    nav[:80, 41] = False  # the sliver (inflation alone never leaves one this thin)
    gmap.__dict__["nav"] = nav
    pts = np.array([[1.9, 0.5], [2.3, 0.5]])  # either side of x = 2.05 m, near y = 0
    exact = exact_fine(gmap, pts)[0, 1]
    assert exact > 7.0  # round the end of the sliver at y = 4 m
    assert gmap.pairwise_coarse.factor == 4
    pw = pairwise_distances(gmap, pts)[0, 1]
    row = distances_from(gmap, (1.9, 0.5), pts[1:])[0]
    assert pw >= exact - (2 * S_PAIR + 0.03 * exact)
    assert abs(row - exact) <= 2 * S + 0.03 * exact

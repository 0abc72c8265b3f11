"""Frontiers: exactly the free cells bordering unknown ones, clustered, split, snapped."""

from __future__ import annotations

import numpy as np

from common.grid.frontiers import extract_frontiers, frontier_mask
from common.grid.geometric_map import GeometricMap
from common.grid.occupancy import FREE, OCCUPIED, UNKNOWN
from common.grid.params import GridParams
from common.grid.synthetic import explore, synthetic_house
from common.msgs import GridInfo

P = GridParams()


def info_for(cells: np.ndarray) -> GridInfo:
    return GridInfo(
        resolution_m=P.resolution_m,
        origin_x_m=0.0,
        origin_y_m=0.0,
        rows=cells.shape[0],
        cols=cells.shape[1],
    )


def brute_force_frontier(cells: np.ndarray) -> np.ndarray:
    rows, cols = cells.shape
    out = np.zeros(cells.shape, dtype=bool)
    for r in range(rows):
        for c in range(cols):
            if cells[r, c] != FREE:
                continue
            for dr in (-1, 0, 1):
                for dc in (-1, 0, 1):
                    rr, cc = r + dr, c + dc
                    if not (0 <= rr < rows and 0 <= cc < cols) or cells[rr, cc] == UNKNOWN:
                        out[r, c] = True
    return out


def test_frontier_cells_are_exactly_free_cells_next_to_unknown() -> None:
    rng = np.random.default_rng(0)
    for _ in range(5):
        cells = rng.choice(np.array([UNKNOWN, FREE, OCCUPIED], dtype=np.int8), size=(30, 40))
        assert np.array_equal(frontier_mask(cells), brute_force_frontier(cells))


def half_known(rows: int = 80, cols: int = 120) -> np.ndarray:
    """Free on the left, unknown on the right; a wall closes the border's lower half."""
    cells = np.full((rows, cols), UNKNOWN, dtype=np.int8)
    cells[:, : cols // 2] = FREE
    cells[: rows // 2, cols // 2] = OCCUPIED
    cells[0, : cols // 2] = OCCUPIED
    cells[-1, : cols // 2] = OCCUPIED
    cells[:, 0] = OCCUPIED
    return cells


def test_frontier_clusters_lie_on_the_free_unknown_border() -> None:
    cells = half_known()
    clusters = extract_frontiers(cells, info_for(cells), P)
    border = brute_force_frontier(cells)
    got = np.zeros_like(border)
    for f in clusters:
        got[f.cells_rc[:, 0], f.cells_rc[:, 1]] = True
    assert np.array_equal(got, border)
    # The open border is rows 40..78 of column 59 (1.95 m): one piece.
    assert len(clusters) == 1
    f = clusters[0]
    assert f.size_cells == int(border.sum())
    msg = f.to_msg()
    assert msg.size_cells == f.size_cells
    col = int(msg.x_m / P.resolution_m)
    row = int(msg.y_m / P.resolution_m)
    assert cells[row, col] == FREE


def test_tiny_clusters_are_dropped_and_long_ones_split() -> None:
    cells = np.full((200, 200), FREE, dtype=np.int8)
    cells[50, 50] = UNKNOWN  # a hole: 8 frontier cells around it
    cells[100:102, 100:102] = UNKNOWN
    cells[0, :] = cells[-1, :] = cells[:, 0] = OCCUPIED
    cells[:, 180:] = UNKNOWN  # a 10 m border
    small = GridParams(frontier_min_cells=9)
    clusters = extract_frontiers(cells, info_for(cells), small)
    sizes = sorted(c.size_cells for c in clusters)
    assert 8 not in sizes  # the hole is dropped
    border = [c for c in clusters if c.centroid_xy_m[0] > 8.5]
    assert len(border) == 5  # 10 m in ~2 m pieces
    for c in border:
        extent = (c.cells_rc[:, 0].max() - c.cells_rc[:, 0].min()) * P.resolution_m
        assert extent <= P.frontier_split_m + 0.1


def test_waypoints_are_snapped_to_cells_the_robot_can_reach() -> None:
    house = synthetic_house(240, 240, seed=4)
    grid = explore(house, P, n_poses=30, seed=1)
    gmap = GeometricMap(np.array(grid.cells), grid.info, P)
    rr, cc = np.nonzero(gmap.nav)
    robot = (
        grid.info.origin_x_m + (cc[0] + 0.5) * P.resolution_m,
        grid.info.origin_y_m + (rr[0] + 0.5) * P.resolution_m,
    )
    reach = gmap.reachable(robot)
    clusters = gmap.frontiers(robot)
    assert clusters
    for f in clusters:
        col = int((f.waypoint_xy_m[0] - grid.info.origin_x_m) / P.resolution_m)
        row = int((f.waypoint_xy_m[1] - grid.info.origin_y_m) / P.resolution_m)
        assert reach[row, col]
        cx, cy = f.centroid_xy_m
        assert np.hypot(f.waypoint_xy_m[0] - cx, f.waypoint_xy_m[1] - cy) <= (
            P.frontier_snap_m + P.frontier_split_m
        )
    assert [f.frontier_id for f in clusters] == list(range(len(clusters)))


def room_behind_a_gap(gap_cells: int) -> tuple[np.ndarray, GridInfo]:
    """A mapped room (left) and, behind a wall with a gap ``gap_cells`` cells wide, a room
    whose far half is unknown: its frontier is reached only through the gap."""
    cells = np.zeros((40, 100), np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = 100
    cells[:, 40:42] = 100
    top = 20 - gap_cells // 2
    cells[top : top + gap_cells, 40:42] = FREE
    cells[:, 70:] = UNKNOWN
    return cells, GridInfo(resolution_m=0.05, origin_x_m=0.0, origin_y_m=0.0, rows=40, cols=100)


def test_a_frontier_behind_a_squeeze_keeps_its_waypoint_there() -> None:
    # A 0.40 m gap drawn a cell thicker each side: 6 free cells, 0.30 m.
    cells, info = room_behind_a_gap(6)
    gmap = GeometricMap(cells, info, P)
    squeezed = GeometricMap(cells, info, P.squeezed())
    robot = (1.0, 1.0)
    assert gmap.frontiers(robot) == []  # closed at the robot's radius
    (frontier,) = gmap.frontiers(robot, squeezed)
    assert frontier.waypoint_xy_m[0] > 2.1  # beyond the wall, in the far room
    col = int(frontier.waypoint_xy_m[0] / 0.05)
    row = int(frontier.waypoint_xy_m[1] / 0.05)
    assert squeezed.reachable(robot)[row, col]
    # Closed to a squeeze too when narrower than the robot however it was drawn.
    cells, info = room_behind_a_gap(4)
    assert (
        GeometricMap(cells, info, P).frontiers(robot, GeometricMap(cells, info, P.squeezed())) == []
    )


def test_the_squeeze_is_not_looked_at_when_every_frontier_is_reachable() -> None:
    cells, info = room_behind_a_gap(12)
    asked: list[int] = []

    def squeeze() -> np.ndarray:
        asked.append(1)
        return np.zeros(cells.shape, bool)

    gmap = GeometricMap(cells, info, P)
    reach = gmap.reachable((1.0, 1.0))
    plain = [f.to_msg() for f in extract_frontiers(cells, info, P, reach)]
    assert [f.to_msg() for f in extract_frontiers(cells, info, P, reach, squeeze)] == plain
    assert plain and not asked


def test_a_frontier_at_the_end_of_a_slot_is_no_waypoint() -> None:
    # A slot 0.30 m wide on the map (a cupboard beside a wall) running from the room into
    # unknown space: the robot would pass it only squeezed, and has nowhere to stand in it.
    cells = np.zeros((40, 100), np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = 100
    cells[:, 40:] = 100
    cells[17:23, 40:] = FREE
    cells[17:23, 70:] = UNKNOWN
    info = GridInfo(resolution_m=0.05, origin_x_m=0.0, origin_y_m=0.0, rows=40, cols=100)
    gmap = GeometricMap(cells, info, P)
    squeezed = GeometricMap(cells, info, P.squeezed())
    assert squeezed.reachable((1.0, 1.0))[20, 65]  # the squeeze would go down it
    assert gmap.frontiers((1.0, 1.0), squeezed) == []

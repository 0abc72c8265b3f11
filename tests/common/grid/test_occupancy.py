"""Occupancy grid: ray casting, classification, growth, wire round trip, coverage."""

from __future__ import annotations

import math

import numpy as np

from common.codec import decode, encode
from common.grid.occupancy import (
    FREE,
    OCCUPIED,
    UNKNOWN,
    GridAssembler,
    OccupancyGrid,
    cells_of,
    coverage,
)
from common.grid.params import GridParams
from common.grid.synthetic import SyntheticHouse, simulate_scan
from common.msgs import GridDelta, GridInfo, GridSnapshot, Header, LaserScan, NDArray, Pose2D

P = GridParams()
RES = P.resolution_m


def room(width_m: float = 4.0, height_m: float = 3.0) -> SyntheticHouse:
    """A closed rectangular room with 0.1 m walls; the interior is [0.1, w-0.1]^2."""
    rows, cols = round(height_m / RES), round(width_m / RES)
    occ = np.zeros((rows, cols), dtype=bool)
    occ[:2, :] = occ[-2:, :] = True
    occ[:, :2] = occ[:, -2:] = True
    info = GridInfo(resolution_m=RES, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)
    return SyntheticHouse(occupied=occ, info=info)


def cells_in_house_frame(grid: OccupancyGrid, house: SyntheticHouse) -> np.ndarray:
    """The grid's classes on the house's cells."""
    rr, cc = np.mgrid[0 : house.info.rows, 0 : house.info.cols]
    xy = np.stack([(cc.ravel() + 0.5) * RES, (rr.ravel() + 0.5) * RES], axis=1)
    rc = cells_of(grid.info, xy)
    return np.asarray(grid.cells[rc[:, 0], rc[:, 1]].reshape(house.info.rows, house.info.cols))


def test_single_beam_marks_cells_up_to_the_hit() -> None:
    grid = OccupancyGrid(P)
    grid.integrate_ranges(0.025, 0.025, 0.0, 0.0, 0.0, 4.0, [1.0])
    cells = grid.cells
    r0, c0 = cells_of(grid.info, [[0.025, 0.025]])[0]
    assert np.all(cells[r0, c0 : c0 + 20] == FREE)
    assert cells[r0, c0 + 20] == OCCUPIED
    assert np.count_nonzero(cells == FREE) == 20
    assert np.count_nonzero(cells == OCCUPIED) == 1


def test_inf_beam_is_free_up_to_range_max_and_nan_is_ignored() -> None:
    grid = OccupancyGrid(P)
    grid.integrate_ranges(0.025, 0.025, math.pi / 2, 0.0, 0.1, 2.0, [np.inf, np.nan])
    cells = grid.cells
    r0, c0 = cells_of(grid.info, [[0.025, 0.025]])[0]
    assert np.all(cells[r0 : r0 + 40, c0] == FREE)
    assert np.count_nonzero(cells == FREE) == 40
    assert np.count_nonzero(cells == OCCUPIED) == 0


def test_scan_of_a_known_room_gives_the_expected_cells() -> None:
    house = room()
    grid = OccupancyGrid(P)
    x, y = 1.52, 1.47
    amin, inc, ranges = simulate_scan(
        house, x, y, 0.3, fov_rad=2 * math.pi * (1 - 1 / 1440), beams=1440, range_max_m=5.0
    )
    grid.integrate_ranges(x, y, 0.3, amin, inc, 5.0, ranges)
    got = cells_in_house_frame(grid, house)
    interior = np.zeros_like(house.occupied)
    interior[3:-3, 3:-3] = True  # at least one cell away from the wall surface
    assert np.all(got[interior] == FREE)
    inner_surface = np.zeros_like(house.occupied)
    inner_surface[1:-1, 1:-1] = house.occupied[1:-1, 1:-1]
    inner_surface[2:-2, 2:-2] = False
    assert np.mean(got[inner_surface] == OCCUPIED) > 0.95
    # Nothing occupied off the walls, nothing free inside them.
    assert not np.any(got[~house.occupied] == OCCUPIED)
    assert not np.any(got[house.occupied] == FREE)
    # Beyond the walls the grid stays unknown.
    outside = np.ones(grid.cells.shape, dtype=bool)
    r0, c0 = cells_of(grid.info, [[0.0, 0.0]])[0]
    outside[r0 : r0 + house.info.rows, c0 : c0 + house.info.cols] = False
    assert np.all(grid.cells[outside] == UNKNOWN)


def test_repeated_misses_clear_a_cell_once_hit() -> None:
    grid = OccupancyGrid(P)
    grid.integrate_ranges(0.025, 0.025, 0.0, 0.0, 0.0, 4.0, [1.0])
    r0, c0 = cells_of(grid.info, [[0.025, 0.025]])[0]
    assert grid.cells[r0, c0 + 20] == OCCUPIED
    for _ in range(4):
        grid.integrate_ranges(0.025, 0.025, 0.0, 0.0, 0.0, 4.0, [2.0])
    assert grid.cells[r0, c0 + 20] == FREE
    assert grid.log_odds.min() >= P.log_odds_min


def test_grid_grows_in_tiles_and_keeps_what_it_saw() -> None:
    grid = OccupancyGrid(P)
    grid.integrate_ranges(0.025, 0.025, 0.0, 0.0, 0.0, 4.0, [1.0])
    before = grid.info
    grid.integrate_ranges(-20.0, -30.0, 0.0, 0.0, 0.0, 4.0, [1.0])
    after = grid.info
    assert after.rows > before.rows and after.cols > before.cols
    assert after.rows % P.tile_cells == 0 and after.cols % P.tile_cells == 0
    r0, c0 = cells_of(after, [[0.025, 0.025]])[0]
    assert grid.cells[r0, c0 + 20] == OCCUPIED
    r1, c1 = cells_of(after, [[-20.0, -30.0]])[0]
    assert grid.cells[r1, c1 + 20] == OCCUPIED


def test_integrate_accepts_a_laser_scan_message() -> None:
    house = room()
    amin, inc, ranges = simulate_scan(house, 2.0, 1.5, 1.0)
    scan = LaserScan(
        header=Header(robot_id="r", stamp_s=0.0, seq=0),
        pose=Pose2D(x_m=2.0, y_m=1.5, yaw_rad=1.0),
        angle_min_rad=amin,
        angle_increment_rad=inc,
        range_max_m=4.0,
        ranges_m=NDArray.from_array(ranges),
    )
    a, b = OccupancyGrid(P), OccupancyGrid(P)
    a.integrate(scan)
    b.integrate_ranges(2.0, 1.5, 1.0, amin, inc, 4.0, ranges)
    assert np.array_equal(a.cells, b.cells)
    assert a.known_area().known_m2 > 1.0


def header(seq: int) -> Header:
    return Header(robot_id="r", stamp_s=float(seq), seq=seq)


def test_snapshot_then_deltas_rebuild_the_grid_through_the_codec() -> None:
    house = room(6.0, 5.0)
    grid = OccupancyGrid(P)
    assembler = GridAssembler()
    rng = np.random.default_rng(3)
    version = grid.version
    for seq in range(12):
        x, y = rng.uniform(0.5, 5.5), rng.uniform(0.5, 4.5)
        if seq == 8:
            x, y = 15.0, 12.0  # far away: the grid grows up and right
        if seq == 10:
            x, y = -12.0, -9.0  # ... and down and left (the origin moves)
        amin, inc, ranges = simulate_scan(house, x, y, float(rng.uniform(-3, 3)))
        if seq == 10:
            ranges = np.full_like(ranges, np.inf)  # outside the house: free space
        before = grid.info
        grid.integrate_ranges(x, y, 0.0, amin, inc, 4.0, ranges)
        if seq == 10:
            assert grid.info.origin_x_m < before.origin_x_m
            assert grid.info.origin_y_m < before.origin_y_m
        msg: GridSnapshot | GridDelta
        if seq == 0:
            msg = grid.to_snapshot(header(seq))
        else:
            msg = grid.delta_since(version, header(seq), base_seq=seq - 1)
        version = grid.version
        wire = decode(encode(msg), (GridSnapshot, GridDelta))
        assert isinstance(wire, GridSnapshot | GridDelta)
        assert assembler.apply(wire)
        assert assembler.info == grid.info
        assert assembler.cells is not None
        assert np.array_equal(assembler.cells, grid.cells)


def test_delta_only_carries_changed_tiles() -> None:
    grid = OccupancyGrid(P)
    grid.integrate_ranges(0.025, 0.025, 0.0, 0.0, 0.0, 4.0, [1.0])
    v = grid.version
    assert grid.delta_since(v, header(1), 0).tiles == ()
    grid.integrate_ranges(0.025, 0.025, 0.0, 0.0, 0.0, 4.0, [1.0])  # no class change
    assert grid.delta_since(v, header(1), 0).tiles == ()
    grid.integrate_ranges(0.025, 0.025, math.pi / 2, 0.0, 0.0, 4.0, [0.5])
    tiles = grid.delta_since(v, header(1), 0).tiles
    assert 1 <= len(tiles) <= 2


def test_assembler_rejects_a_delta_on_the_wrong_base_until_a_snapshot() -> None:
    grid = OccupancyGrid(P)
    grid.integrate_ranges(0.025, 0.025, 0.0, 0.0, 0.0, 4.0, [1.0])
    assembler = GridAssembler()
    assert not assembler.apply(grid.delta_since(0, header(0), 0))  # nothing to apply on
    assert assembler.apply(grid.to_snapshot(header(5)))
    assert not assembler.apply(grid.delta_since(0, header(7), base_seq=6))
    assert assembler.needs_snapshot
    assert not assembler.apply(grid.delta_since(0, header(8), base_seq=7))
    assert assembler.apply(grid.to_snapshot(header(9)))
    assert assembler.apply(grid.delta_since(grid.version, header(10), base_seq=9))
    assert assembler.rejected == 3


def test_assembler_absorbs_an_inbox_and_counts_what_it_rejected() -> None:
    grid = OccupancyGrid(P)
    grid.integrate_ranges(0.025, 0.025, 0.0, 0.0, 0.0, 4.0, [1.0])
    assembler = GridAssembler()
    inbox = [
        grid.delta_since(0, header(1), 0),  # before any snapshot: rejected
        "not a grid",  # skipped, not counted
        grid.to_snapshot(header(2)),
        grid.delta_since(grid.version, header(3), base_seq=2),
    ]
    assert assembler.absorb(inbox) == 1
    assert assembler.last_seq == 3 and assembler.cells is not None


def test_from_cells_and_load_log_odds_restore_the_classes() -> None:
    house = room()
    grid = OccupancyGrid(P)
    amin, inc, ranges = simulate_scan(house, 2.0, 1.5, 0.0)
    grid.integrate_ranges(2.0, 1.5, 0.0, amin, inc, 4.0, ranges)
    copy = OccupancyGrid.from_cells(P, np.array(grid.cells), grid.info)
    assert np.array_equal(copy.cells, grid.cells)
    restored = OccupancyGrid(P)
    restored.load_log_odds(grid.log_odds, grid.info.origin_x_m, grid.info.origin_y_m)
    assert np.array_equal(restored.log_odds, grid.log_odds)
    assert restored.info == grid.info


def test_coverage_counts_true_free_cells_observed() -> None:
    house = room()
    grid = OccupancyGrid(P)
    assert coverage(grid.cells, grid.info, house.free, house.info) == 0.0
    amin, inc, ranges = simulate_scan(
        house, 2.0, 1.5, 0.0, fov_rad=2 * math.pi * (1 - 1 / 1440), beams=1440
    )
    grid.integrate_ranges(2.0, 1.5, 0.0, amin, inc, 4.0, ranges)
    assert coverage(grid.cells, grid.info, house.free, house.info) > 0.97
    half = OccupancyGrid(P)
    amin, inc, ranges = simulate_scan(house, 2.0, 1.5, 0.0, fov_rad=math.pi / 2, beams=300)
    half.integrate_ranges(2.0, 1.5, 0.0, amin, inc, 4.0, ranges)
    assert 0.1 < coverage(half.cells, half.info, house.free, house.info) < 0.5


def test_assembler_ignores_deltas_its_snapshot_already_contains() -> None:
    grid = OccupancyGrid(P)
    grid.integrate_ranges(0.025, 0.025, 0.0, 0.0, 0.0, 4.0, [1.0])
    assembler = GridAssembler()
    assert assembler.apply(grid.to_snapshot(header(4)))
    assert not assembler.apply(grid.delta_since(0, header(4), base_seq=3))
    assert not assembler.apply(grid.delta_since(0, header(2), base_seq=1))
    assert not assembler.needs_snapshot and assembler.rejected == 0
    assert assembler.apply(grid.delta_since(grid.version, header(5), base_seq=4))


def test_compiled_scan_marking_gives_the_same_grid() -> None:
    from common.world.load import load_house
    from common.world.params import LidarParams
    from common.world.reachability import robot_free_mask
    from services.sim_bridge.lidar import Lidar

    rng = np.random.default_rng(11)
    for name, seed in (("generated", 3), ("generated", 8), ("two_room", 0)):
        house = load_house(name, seed)
        lidar = Lidar(house, LidarParams())
        free = robot_free_mask(house, 0.1)
        rows, cols = np.nonzero(free)
        grids = [OccupancyGrid(GridParams(compiled_scans=c)) for c in (False, True)]
        for k in rng.choice(rows.size, 40):
            x, y = house.cell_centre(int(rows[k]), int(cols[k]))
            x += float(rng.uniform(-0.02, 0.02))
            yaw = float(rng.uniform(-math.pi, math.pi))
            scan = lidar.scan(x, y, yaw, rng)
            for grid in grids:
                grid.integrate_ranges(
                    x,
                    y,
                    yaw,
                    scan.angle_min_rad,
                    scan.angle_increment_rad,
                    scan.range_max_m,
                    scan.ranges_m,
                )
            a, b = grids
            assert np.array_equal(a.log_odds, b.log_odds)
            assert np.array_equal(a.cells, b.cells)
            assert a.version == b.version
        assert int((grids[0].cells != UNKNOWN).sum()) > 1000  # a real map

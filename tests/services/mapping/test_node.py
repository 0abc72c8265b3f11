"""The mapping service, driven tick by tick with hand-built contexts."""

from __future__ import annotations

import argparse
import itertools
import math
from collections import Counter
from pathlib import Path

import numpy as np

from common import keys
from common.bus.service import TickContext
from common.codec import decode, encode
from common.grid.occupancy import GridAssembler
from common.grid.synthetic import SyntheticHouse, simulate_scan, synthetic_house
from common.msgs import (
    FrontierList,
    GridDelta,
    GridSnapshot,
    Header,
    LaserScan,
    Message,
    NDArray,
    Pose2D,
    SnapshotRequest,
)
from common.settings import Settings
from services.mapping.node import MappingService, add_arguments, build

ROBOT = "robot1"
DT = 0.1


def settings(state_dir: Path | None = None) -> Settings:
    s = Settings()
    grid = s.grid.model_copy(update={"state_dir": str(state_dir) if state_dir else None})
    return s.model_copy(update={"grid": grid})


def scan_at(house: SyntheticHouse, seq: int, x: float, y: float, yaw: float) -> LaserScan:
    amin, inc, ranges = simulate_scan(house, x, y, yaw)
    return LaserScan(
        header=Header(robot_id=ROBOT, stamp_s=seq * DT, seq=seq, tick=seq),
        pose=Pose2D(x_m=x, y_m=y, yaw_rad=yaw),
        angle_min_rad=amin,
        angle_increment_rad=inc,
        range_max_m=4.0,
        ranges_m=NDArray.from_array(ranges),
    )


class Driver:
    """Calls on_tick like the runtime does, keeping sequence numbers across ticks."""

    def __init__(self, service: MappingService) -> None:
        self.service = service
        self.next_seq: dict[str, int] = {}
        self.counters: Counter[str] = Counter()

    async def tick(self, tick: int, scans: list[LaserScan]) -> list[tuple[str, Message]]:
        inbox: dict[str, list[Message]] = {keys.scan(ROBOT): list(scans)}
        ctx = TickContext(
            robot_id=ROBOT,
            tick=tick,
            stamp_s=tick * DT,
            dt_s=DT,
            inbox=inbox,
            counters=self.counters,
            _next_seq=self.next_seq,
        )
        await self.service.on_tick(ctx)
        return ctx.outbox


def trajectory(house: SyntheticHouse, n: int) -> list[tuple[float, float, float]]:
    """Poses along a loop through the middle of the house."""
    cx, cy = house.info.cols * 0.025, house.info.rows * 0.025
    return [
        (cx + 1.5 * math.cos(k * 0.3), cy + 1.5 * math.sin(k * 0.3), k * 0.3 + math.pi / 2)
        for k in range(n)
    ]


def grid_msgs(outbox: list[tuple[str, Message]]) -> list[GridSnapshot | GridDelta]:
    return [
        m for k, m in outbox if k == keys.grid(ROBOT) and isinstance(m, GridSnapshot | GridDelta)
    ]


async def test_publishes_a_snapshot_then_deltas_that_rebuild_the_grid() -> None:
    house = synthetic_house(200, 200, seed=3)
    service = MappingService(settings())
    assert service.name == "mapping"
    assert [i.key for i in service.inputs] == [keys.scan(ROBOT)]
    driver = Driver(service)
    assembler = GridAssembler()
    poses = trajectory(house, 40)
    kinds = []
    for tick in range(30):
        scans = [scan_at(house, 2 * tick + j, *poses[(tick + j) % 40]) for j in range(2)]
        outbox = await driver.tick(tick, scans)
        grids = grid_msgs(outbox)
        assert len(grids) == 1
        kinds.append(grids[0].kind)
        wire = decode(encode(grids[0]), (GridSnapshot, GridDelta))
        assert isinstance(wire, GridSnapshot | GridDelta)
        assert assembler.apply(wire)
        assert assembler.cells is not None
        assert np.array_equal(assembler.cells, service.grid.cells)
        fl = [m for k, m in outbox if k == keys.frontiers(ROBOT)]
        assert len(fl) == 1 and isinstance(fl[0], FrontierList)
        assert fl[0].known_m2 > 0
    assert service.grid.scans_integrated == 60
    assert kinds[0] == "snapshot"
    # 2 s snapshot period at 0.1 s ticks: snapshots at ticks 0 and 20.
    assert [i for i, k in enumerate(kinds) if k == "snapshot"] == [0, 20]
    assert driver.counters["scans_integrated"] == 60


async def test_snapshot_queryable_matches_the_last_grid_message() -> None:
    house = synthetic_house(200, 200, seed=3)
    service = MappingService(settings())
    driver = Driver(service)
    assembler = GridAssembler()
    poses = trajectory(house, 10)
    for tick in range(5):
        outbox = await driver.tick(tick, [scan_at(house, tick, *poses[tick])])
        last = grid_msgs(outbox)[-1]
    (handler,) = service.queryables().values()
    reply = decode(await handler(encode(SnapshotRequest(robot_id=ROBOT))), GridSnapshot)
    assert reply.header.seq == last.header.seq
    assert assembler.apply(reply)
    outbox = await driver.tick(5, [scan_at(house, 5, *poses[5])])
    assert assembler.apply(grid_msgs(outbox)[0])  # the next delta applies on top
    assert assembler.cells is not None
    assert np.array_equal(assembler.cells, service.grid.cells)


async def test_a_deleted_and_restarted_node_republishes_the_same_map(tmp_path: Path) -> None:
    house = synthetic_house(200, 200, seed=5)
    poses = trajectory(house, 40)
    service = MappingService(settings(tmp_path))
    driver = Driver(service)
    for tick in range(27):  # a snapshot at tick 20, then 6 ticks only in the journal
        await driver.tick(tick, [scan_at(house, tick, *poses[tick])])
    expected_cells = np.array(service.grid.cells)
    expected_log_odds = np.array(service.grid.log_odds)
    expected_info = service.grid.info
    del service, driver

    restarted = MappingService(settings(tmp_path))
    driver = Driver(restarted)
    outbox = await driver.tick(27, [])
    (first,) = grid_msgs(outbox)
    assert isinstance(first, GridSnapshot)
    assert first.info == expected_info
    assert np.array_equal(first.cells.to_array(), expected_cells)
    assert np.array_equal(restarted.grid.log_odds, expected_log_odds)
    # It goes on integrating as the old one would have.
    reference = MappingService(settings())
    ref_driver = Driver(reference)
    for tick in range(29):
        await ref_driver.tick(tick, [scan_at(house, tick, *poses[tick])])
    await driver.tick(28, [scan_at(house, 27, *poses[27]), scan_at(house, 28, *poses[28])])
    assert np.array_equal(restarted.grid.log_odds, reference.grid.log_odds)


async def test_a_torn_journal_record_is_ignored_and_a_new_episode_starts_afresh(
    tmp_path: Path,
) -> None:
    house = synthetic_house(200, 200, seed=5)
    poses = trajectory(house, 10)
    service = MappingService(settings(tmp_path))
    driver = Driver(service)
    for tick in range(4):
        await driver.tick(tick, [scan_at(house, tick, *poses[tick])])
    assert service.store is not None
    journal = service.store.journal_path
    blob = journal.read_bytes()
    journal.write_bytes(blob[:-10])  # the last record cut short
    restarted = MappingService(settings(tmp_path))
    assert restarted.grid.scans_integrated == 3
    fresh = MappingService(settings(tmp_path))
    outbox = await Driver(fresh).tick(0, [])  # the clock went back: a new episode
    (first,) = grid_msgs(outbox)
    assert isinstance(first, GridSnapshot)
    assert fresh.grid.scans_integrated == 0


def test_build_takes_the_state_dir_argument(tmp_path: Path) -> None:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    service = build(Settings(), parser.parse_args(["--state-dir", str(tmp_path)]))
    assert service.params.state_dir == str(tmp_path)
    assert build(Settings(), parser.parse_args([])).store is None


async def test_frontiers_follow_the_map_at_the_frontier_period() -> None:
    house = synthetic_house(200, 200, seed=3)
    service = MappingService(settings())
    driver = Driver(service)
    poses = trajectory(house, 40)
    recomputed = []
    last: tuple[object, ...] | None = None
    for tick in range(12):
        outbox = await driver.tick(tick, [scan_at(house, tick, *poses[tick])])
        (fl,) = [m for k, m in outbox if k == keys.frontiers(ROBOT)]
        assert isinstance(fl, FrontierList)
        assert fl.known_m2 == service.grid.known_area().known_m2
        if fl.frontiers != last:
            recomputed.append(tick)
        last = fl.frontiers
        if tick % 5 == 0:  # recomputed on this tick: every waypoint is a free cell
            info = service.grid.info
            for f in fl.frontiers:
                row = int((f.y_m - info.origin_y_m) / info.resolution_m)
                col = int((f.x_m - info.origin_x_m) / info.resolution_m)
                assert service.grid.cells[row, col] == 0
    assert recomputed[0] == 0
    assert all(b - a >= 5 for a, b in itertools.pairwise(recomputed))


async def test_a_scan_that_would_grow_the_grid_too_far_is_refused_and_not_journalled(
    tmp_path: Path,
) -> None:
    house = synthetic_house(200, 200, seed=5)
    poses = trajectory(house, 3)
    service = MappingService(settings(tmp_path))
    driver = Driver(service)
    await driver.tick(0, [scan_at(house, 0, *poses[0])])
    before = service.grid.info
    # Finite and within the wire bounds, but 5 km away: 10^10 cells if it were mapped.
    far = scan_at(house, 1, *poses[1]).model_copy(
        update={"pose": Pose2D(x_m=5000.0, y_m=-5000.0, yaw_rad=0.0)}
    )
    await driver.tick(1, [far, scan_at(house, 2, *poses[2])])
    assert driver.counters["scans_refused"] == 1
    assert service.grid.scans_integrated == 2
    assert service.grid.info.rows * service.grid.info.cols <= service.params.max_cells
    assert service.grid.info == before  # the near scans fit the first growth
    # A restart replays the journal without meeting the refused scan again.
    restarted = MappingService(settings(tmp_path))
    assert restarted.grid.scans_integrated == 2
    assert np.array_equal(restarted.grid.log_odds, service.grid.log_odds)

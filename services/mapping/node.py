"""mapping: scans -> the occupancy layer M_k, its frontiers and known area (paper §IV-A,
§IV-C, §V "Mapping").

Each tick the service integrates every scan of the tick in order, then publishes on
``map/grid`` a :class:`GridSnapshot` (on the first tick and every
``grid.snapshot_period_s``) or a :class:`GridDelta` of the tiles changed since the
previous grid message (its ``base_seq``), and on ``map/frontiers`` the frontier pieces
with the known areas (recomputed at most every ``grid.frontier_period_s`` when the grid
changed). ``map/snapshot`` answers a :class:`SnapshotRequest` with the grid as
of the last grid message (same ``seq``), so a consumer that missed a delta or restarted
catches up.

**Persistence.** With ``grid.state_dir`` set, the log-odds grid is written (atomically)
to ``<state_dir>/mapping_<robot>.npz`` at every snapshot, and every integrated scan is
appended to ``<state_dir>/mapping_<robot>.scans`` in between. A restarted service loads
the grid, replays the scans integrated after it, and publishes a snapshot first: it holds
exactly the map it had, so a crash loses nothing the robot saw. A first tick earlier than
the last one persisted means a new episode: the service starts afresh.
"""

from __future__ import annotations

import argparse
import logging
import os
import struct
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from common import keys
from common.bus.service import Input, RequestHandler, TickContext
from common.codec import DecodeError, decode, encode
from common.grid.geometric_map import GeometricMap
from common.grid.occupancy import GridTooLarge, OccupancyGrid
from common.grid.trail import Trail
from common.msgs import (
    Frontier,
    FrontierList,
    GridDelta,
    GridSnapshot,
    Header,
    LaserScan,
    SnapshotRequest,
)
from common.settings import Settings

log = logging.getLogger("coexplore.mapping")

_STATE_FORMAT = 1
#: A journal record: scan index (int64), payload length (uint32), then the encoded scan.
_RECORD = struct.Struct("<qI")


class MapStore:
    """The persisted grid of one robot: a snapshot file plus a journal of later scans."""

    def __init__(self, state_dir: str | os.PathLike[str], robot_id: str) -> None:
        self.dir = Path(state_dir)
        self.grid_path = self.dir / f"mapping_{robot_id}.npz"
        self.journal_path = self.dir / f"mapping_{robot_id}.scans"

    def save(self, grid: OccupancyGrid, stamp_s: float) -> None:
        """Write the grid atomically, then start an empty journal."""
        self.dir.mkdir(parents=True, exist_ok=True)
        tmp = self.grid_path.with_name(self.grid_path.name + ".tmp")
        with open(tmp, "wb") as fh:
            np.savez(
                fh,
                format=np.int64(_STATE_FORMAT),
                log_odds=grid.log_odds,
                origin=np.array([grid.info.origin_x_m, grid.info.origin_y_m]),
                scans=np.int64(grid.scans_integrated),
                stamp_s=np.float64(stamp_s),
            )
        os.replace(tmp, self.grid_path)
        # Records at indices below the snapshot's count are skipped on load, so a crash
        # between the two writes replays nothing twice.
        with open(self.journal_path, "wb"):
            pass

    def append(self, index: int, scan: LaserScan) -> None:
        payload = encode(scan)
        self.dir.mkdir(parents=True, exist_ok=True)
        with open(self.journal_path, "ab") as fh:
            fh.write(_RECORD.pack(index, len(payload)) + payload)

    def load(self, grid: OccupancyGrid) -> float | None:
        """Restore ``grid`` (empty on entry); returns the stamp of the last scan, or None
        when nothing was persisted."""
        if not self.grid_path.exists():
            return None
        with np.load(self.grid_path) as data:
            if int(data["format"]) != _STATE_FORMAT:
                raise ValueError(f"format {int(data['format'])}")
            origin = data["origin"]
            grid.load_log_odds(data["log_odds"], float(origin[0]), float(origin[1]))
            grid.scans_integrated = int(data["scans"])
            stamp: float = float(data["stamp_s"])
        if self.journal_path.exists():
            blob = self.journal_path.read_bytes()
            pos = 0
            while pos + _RECORD.size <= len(blob):
                index, size = _RECORD.unpack_from(blob, pos)
                start = pos + _RECORD.size
                if start + size > len(blob):
                    break  # a record cut short by the crash
                pos = start + size
                if index < grid.scans_integrated:
                    continue
                try:
                    scan = decode(blob[start:pos], LaserScan)
                except DecodeError:
                    break
                grid.integrate(scan)
                stamp = max(stamp, scan.header.stamp_s)
        return stamp


class MappingService:
    """The mapping process: a thin shell around :class:`OccupancyGrid`."""

    name = "mapping"
    period_ticks = 1

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.params = settings.grid
        self.robot = r = settings.robot_id
        self.inputs: Sequence[Input] = (Input(keys.scan(r), LaserScan, producer="sim_bridge"),)
        self.grid = OccupancyGrid(self.params)
        self.store = MapStore(self.params.state_dir, r) if self.params.state_dir else None
        self.resumed_stamp_s: float | None = None
        if self.store is not None:
            try:
                self.resumed_stamp_s = self.store.load(self.grid)
            except (OSError, ValueError, KeyError) as exc:
                log.warning("cannot resume from %s (%s); starting afresh", self.store.dir, exc)
                self.grid = OccupancyGrid(self.params)
            if self.resumed_stamp_s is not None:
                log.info(
                    "resumed the map after %d scans (%.1f m^2 known)",
                    self.grid.scans_integrated,
                    self.grid.known_area().known_m2,
                )
        self._first_tick = True
        self._last_grid_seq: int | None = None
        self._last_header: Header | None = None
        self._published_version = -1
        self._last_snapshot_s = -float("inf")
        self._frontiers_version = -1
        self._frontiers_s = -float("inf")
        self._frontier_msgs: tuple[Frontier, ...] = ()
        self._robot_xy: tuple[float, float] | None = None
        #: Where the robot has been (navigable for the frontiers' reachability whatever the
        #: map has drawn since; not kept across a restart: it grows again from there).
        self.trail = Trail()

    # -- map/snapshot ------------------------------------------------------------------

    def queryables(self) -> dict[str, RequestHandler]:
        return {keys.map_snapshot(self.robot): self._handle_snapshot}

    async def _handle_snapshot(self, payload: bytes) -> bytes:
        try:
            decode(payload, SnapshotRequest)
        except DecodeError as exc:
            log.warning("bad map/snapshot request: %s", exc)
        return encode(self.snapshot())

    def snapshot(self) -> GridSnapshot:
        """The grid as of the last grid message (with its header), or an empty one."""
        header = self._last_header or Header(robot_id=self.robot, stamp_s=0.0, seq=0)
        return self.grid.to_snapshot(header)

    # -- ticks -------------------------------------------------------------------------

    def _start_episode(self, ctx: TickContext) -> None:
        self._first_tick = False
        last = self.resumed_stamp_s
        if last is not None and ctx.stamp_s < last:
            log.info("clock restarted (%.2f s < %.2f s): new episode", ctx.stamp_s, last)
            self.grid = OccupancyGrid(self.params)
            self.resumed_stamp_s = None

    async def on_tick(self, ctx: TickContext) -> None:
        if self._first_tick:
            self._start_episode(ctx)
        for scan in ctx.inbox.get(keys.scan(self.robot), []):
            if not isinstance(scan, LaserScan):
                continue
            index = self.grid.scans_integrated
            try:
                self.grid.integrate(scan)
            except GridTooLarge as exc:
                # Refused before anything changed, and not journalled: a restart must not
                # repeat it.
                ctx.counters["scans_refused"] += 1
                log.warning("refused a scan: %s", exc)
                continue
            if self.store is not None:
                self.store.append(index, scan)
            self._robot_xy = (scan.pose.x_m, scan.pose.y_m)
            self.trail.add(*self._robot_xy)
            ctx.counters["scans_integrated"] += 1
        self._publish_grid(ctx)
        self._publish_frontiers(ctx)

    def _publish_grid(self, ctx: TickContext) -> None:
        key = keys.grid(self.robot)
        header = ctx.header(key)
        message: GridSnapshot | GridDelta
        due = ctx.stamp_s - self._last_snapshot_s >= self.params.snapshot_period_s
        if self._last_grid_seq is None or due:
            message = self.grid.to_snapshot(header)
            self._last_snapshot_s = ctx.stamp_s
            if self.store is not None:
                self.store.save(self.grid, ctx.stamp_s)
            ctx.counters["grid_snapshots"] += 1
        else:
            message = self.grid.delta_since(self._published_version, header, self._last_grid_seq)
            ctx.counters["grid_tiles"] += len(message.tiles)
        ctx.publish(key, message)
        self._published_version = self.grid.version
        self._last_grid_seq = header.seq
        self._last_header = header

    def _publish_frontiers(self, ctx: TickContext) -> None:
        stale = self._frontiers_version != self.grid.version
        due = ctx.stamp_s - self._frontiers_s >= self.params.frontier_period_s
        if self._frontiers_s == -float("inf") or (stale and due):
            self._frontiers_s = ctx.stamp_s
            self._frontiers_version = self.grid.version
            info = self.grid.info
            trail = self.trail.mask(info)
            gmap = GeometricMap(self.grid.cells, info, self.params, trail)
            squeezed = GeometricMap(self.grid.cells, info, self.params.squeezed(), trail)
            clusters = gmap.frontiers(self._robot_xy, squeezed) if info.rows else []
            self._frontier_msgs = tuple(c.to_msg() for c in clusters)
        key = keys.frontiers(self.robot)
        area = self.grid.known_area()
        ctx.publish(
            key,
            FrontierList(
                header=ctx.header(key),
                frontiers=self._frontier_msgs,
                known_free_m2=area.free_m2,
                known_m2=area.known_m2,
            ),
        )

    def health_detail(self) -> tuple[str, str]:
        area = self.grid.known_area()
        return (
            "ok",
            f"{self.grid.scans_integrated} scans, {area.known_m2:.1f} m^2 known, "
            f"{len(self._frontier_msgs)} frontiers",
        )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--state-dir",
        default=None,
        help="directory to persist the map in, to survive a restart "
        "(default: settings grid.state_dir, i.e. COEXPLORE_GRID__STATE_DIR)",
    )


def build(settings: Settings, args: argparse.Namespace) -> MappingService:
    state_dir = getattr(args, "state_dir", None)
    if state_dir:
        grid = settings.grid.model_copy(update={"state_dir": state_dir})
        settings = settings.model_copy(update={"grid": grid})
    return MappingService(settings)


__all__ = ["MapStore", "MappingService", "add_arguments", "build"]

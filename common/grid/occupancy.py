"""The geometric layer M_k of the scene graph: a 2D log-odds occupancy grid (paper §IV-A,
§V "Mapping": 0.05 m per cell from a 2D lidar).

Each scan updates every cell once: ``log_odds_miss`` where at least one beam passed
through, ``log_odds_hit`` where at least one beam ended (a hit wins over a pass in the same
scan), clamped to [``log_odds_min``, ``log_odds_max``]. Cells are classified occupied
(log-odds >= ``occupied_threshold``), free (<= ``free_threshold``) or unknown (between,
including never observed). Ray casting is vectorised: every beam is sampled every
``ray_step_cells`` cells and the samples are counted with ``np.bincount`` in a square window
around the robot, so a scan costs a few numpy calls whatever its number of beams.

The grid grows in whole tiles of ``tile_cells`` as the robot sees new space (or is sized
from a given extent), so tile (i, j) always covers the same patch of the world and a
receiver can follow growth. On the wire a grid is a :class:`GridSnapshot` or a
:class:`GridDelta` of the tiles whose class changed since a version;
:class:`GridAssembler` rebuilds it on the receiving side.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from common.grid.params import GridParams
from common.jit import compiled
from common.msgs import GridDelta, GridInfo, GridSnapshot, GridTile, Header, LaserScan, NDArray

#: Wire values of a cell.
UNKNOWN: int = -1
FREE: int = 0
OCCUPIED: int = 100

Int8Array = npt.NDArray[np.int8]
BoolArray = npt.NDArray[np.bool_]
FloatArray = npt.NDArray[np.float64]


class GridTooLarge(ValueError):
    """A scan or an extent that would grow the grid beyond ``GridParams.max_cells``; the
    grid is left unchanged."""


def classify(log_odds: npt.NDArray[np.float32], params: GridParams) -> Int8Array:
    """Wire classes (-1 unknown, 0 free, 100 occupied) of log-odds values."""
    out = np.full(log_odds.shape, UNKNOWN, dtype=np.int8)
    out[log_odds <= params.free_threshold] = FREE
    out[log_odds >= params.occupied_threshold] = OCCUPIED
    return out


def cell_of(info: GridInfo, x_m: float, y_m: float) -> tuple[int, int]:
    """(row, col) of the cell containing the point (may lie outside the grid)."""
    col = math.floor((x_m - info.origin_x_m) / info.resolution_m)
    row = math.floor((y_m - info.origin_y_m) / info.resolution_m)
    return row, col


def cells_of(info: GridInfo, xy_m: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """(N, 2) array of (row, col) of the cells containing the (N, 2) points (x, y)."""
    xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
    col = np.floor((xy[:, 0] - info.origin_x_m) / info.resolution_m).astype(np.int64)
    row = np.floor((xy[:, 1] - info.origin_y_m) / info.resolution_m).astype(np.int64)
    return np.stack([row, col], axis=1)


def centre_of(info: GridInfo, row: npt.ArrayLike, col: npt.ArrayLike) -> FloatArray:
    """(N, 2) array of (x, y) [m] of the centres of the cells (row, col)."""
    r = np.asarray(row, dtype=np.float64).reshape(-1)
    c = np.asarray(col, dtype=np.float64).reshape(-1)
    x = info.origin_x_m + (c + 0.5) * info.resolution_m
    y = info.origin_y_m + (r + 0.5) * info.resolution_m
    return np.stack([x, y], axis=1)


@dataclass(frozen=True)
class KnownArea:
    """Areas [m^2] of the cells classified free, occupied, and known (free or occupied)."""

    free_m2: float
    occupied_m2: float

    @property
    def known_m2(self) -> float:
        return self.free_m2 + self.occupied_m2


def known_area(cells: Int8Array, resolution_m: float) -> KnownArea:
    """Known-area statistics of a wire grid."""
    cell_m2 = resolution_m * resolution_m
    return KnownArea(
        free_m2=float(np.count_nonzero(cells == FREE)) * cell_m2,
        occupied_m2=float(np.count_nonzero(cells == OCCUPIED)) * cell_m2,
    )


class OccupancyGrid:
    """A growing log-odds occupancy grid with per-tile change versions.

    ``version`` counts the updates that changed at least one cell class; every tile
    remembers the version of its last class change, so :meth:`delta_since` sends only
    the tiles that changed after a given version.
    """

    def __init__(self, params: GridParams, info: GridInfo | None = None) -> None:
        """An empty grid (it grows on the first scan), or one covering ``info`` (its
        rows and cols are rounded up to whole tiles)."""
        self.params = params
        self._res = params.resolution_m
        self._tile = params.tile_cells
        if info is None:
            self._ox, self._oy = 0.0, 0.0
            rows = cols = 0
        else:
            if not math.isclose(info.resolution_m, self._res):
                raise ValueError("info resolution differs from params.resolution_m")
            self._ox, self._oy = info.origin_x_m, info.origin_y_m
            rows = -(-info.rows // self._tile) * self._tile
            cols = -(-info.cols // self._tile) * self._tile
        self._log_odds = np.zeros((rows, cols), dtype=np.float32)
        self._cells = np.full((rows, cols), UNKNOWN, dtype=np.int8)
        self._tile_version = np.zeros((rows // self._tile, cols // self._tile), dtype=np.int64)
        self.version = 0
        self.scans_integrated = 0

    @classmethod
    def sized(
        cls, params: GridParams, x_min_m: float, y_min_m: float, x_max_m: float, y_max_m: float
    ) -> OccupancyGrid:
        """A grid covering the rectangle [x_min, x_max] x [y_min, y_max] (metres)."""
        res = params.resolution_m
        info = GridInfo(
            resolution_m=res,
            origin_x_m=x_min_m,
            origin_y_m=y_min_m,
            rows=max(1, math.ceil((y_max_m - y_min_m) / res)),
            cols=max(1, math.ceil((x_max_m - x_min_m) / res)),
        )
        return cls(params, info)

    # ------------------------------------------------------------------ accessors

    @property
    def info(self) -> GridInfo:
        rows, cols = self._log_odds.shape
        return GridInfo(
            resolution_m=self._res,
            origin_x_m=self._ox,
            origin_y_m=self._oy,
            rows=rows,
            cols=cols,
        )

    @property
    def cells(self) -> Int8Array:
        """The wire classes (-1/0/100), shape (rows, cols). Read-only view."""
        view = self._cells.view()
        view.flags.writeable = False
        return view

    @property
    def log_odds(self) -> npt.NDArray[np.float32]:
        """The log-odds, shape (rows, cols). Read-only view."""
        view = self._log_odds.view()
        view.flags.writeable = False
        return view

    def known_area(self) -> KnownArea:
        return known_area(self._cells, self._res)

    # ------------------------------------------------------------------ growth

    def ensure_contains(
        self, x_min_m: float, y_min_m: float, x_max_m: float, y_max_m: float
    ) -> bool:
        """Grow (in whole tiles, plus ``grow_margin_m``) so the rectangle is inside the
        grid. Returns whether the grid grew."""
        rows, cols = self._log_odds.shape
        res, tile = self._res, self._tile
        tile_m = tile * res
        margin = self.params.grow_margin_m
        if rows and cols:
            c0 = math.floor((x_min_m - self._ox) / res)
            r0 = math.floor((y_min_m - self._oy) / res)
            c1 = math.floor((x_max_m - self._ox) / res)
            r1 = math.floor((y_max_m - self._oy) / res)
            if r0 >= 0 and c0 >= 0 and r1 < rows and c1 < cols:
                return False
            # Whole tiles to add on each side.
            add_left = math.ceil((self._ox - (x_min_m - margin)) / tile_m) if c0 < 0 else 0
            add_down = math.ceil((self._oy - (y_min_m - margin)) / tile_m) if r0 < 0 else 0
            x_hi, y_hi = self._ox + cols * res, self._oy + rows * res
            add_right = math.ceil((x_max_m + margin - x_hi) / tile_m) if c1 >= cols else 0
            add_up = math.ceil((y_max_m + margin - y_hi) / tile_m) if r1 >= rows else 0
            origin_x, origin_y = self._ox - add_left * tile_m, self._oy - add_down * tile_m
        else:
            # First growth: tiles aligned with the world origin, so two grids built from
            # the same scans agree cell for cell.
            tx0 = math.floor((x_min_m - margin) / tile_m)
            ty0 = math.floor((y_min_m - margin) / tile_m)
            add_left = add_down = 0
            add_right = math.ceil((x_max_m + margin) / tile_m) - tx0
            add_up = math.ceil((y_max_m + margin) / tile_m) - ty0
            origin_x, origin_y = tx0 * tile_m, ty0 * tile_m
        shift_r, shift_c = add_down * tile, add_left * tile
        nrows = rows + (add_down + add_up) * tile
        ncols = cols + (add_left + add_right) * tile
        if nrows * ncols > self.params.max_cells:
            raise GridTooLarge(
                f"covering x [{x_min_m:.1f}, {x_max_m:.1f}] y [{y_min_m:.1f}, {y_max_m:.1f}] m "
                f"needs {nrows} x {ncols} cells (at most {self.params.max_cells})"
            )
        log_odds = np.zeros((nrows, ncols), dtype=np.float32)
        cells = np.full((nrows, ncols), UNKNOWN, dtype=np.int8)
        versions = np.zeros((nrows // tile, ncols // tile), dtype=np.int64)
        log_odds[shift_r : shift_r + rows, shift_c : shift_c + cols] = self._log_odds
        cells[shift_r : shift_r + rows, shift_c : shift_c + cols] = self._cells
        versions[add_down : add_down + rows // tile, add_left : add_left + cols // tile] = (
            self._tile_version
        )
        self._log_odds, self._cells, self._tile_version = log_odds, cells, versions
        self._ox, self._oy = origin_x, origin_y
        return True

    # ------------------------------------------------------------------ scans

    def integrate(self, scan: LaserScan) -> None:
        """Integrate a :class:`LaserScan` (beams relative to ``scan.pose.yaw_rad``)."""
        self.integrate_ranges(
            scan.pose.x_m,
            scan.pose.y_m,
            scan.pose.yaw_rad,
            scan.angle_min_rad,
            scan.angle_increment_rad,
            scan.range_max_m,
            scan.ranges_m.to_array(),
        )

    def integrate_ranges(
        self,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        angle_min_rad: float,
        angle_increment_rad: float,
        range_max_m: float,
        ranges_m: npt.ArrayLike,
    ) -> None:
        """Integrate one scan taken at pose (x_m, y_m, yaw_rad).

        Beam i points at ``yaw_rad + angle_min_rad + i * angle_increment_rad``; a finite
        range <= ``range_max_m`` is a hit; ``inf`` (or a range beyond ``range_max_m``)
        means free space up to ``range_max_m``; NaN and ranges < ``range_min_m`` are
        ignored.
        """
        p = self.params
        res = self._res
        ranges = np.asarray(ranges_m, dtype=np.float64).reshape(-1)
        with np.errstate(invalid="ignore"):
            valid = ~np.isnan(ranges) & (ranges >= p.range_min_m)
            is_hit = valid & (ranges <= range_max_m)
        if not np.any(valid):
            self.scans_integrated += 1
            return
        # The window below must fit in the grid, so the samples never need clipping.
        reach = range_max_m + 4 * res
        self.ensure_contains(x_m - reach, y_m - reach, x_m + reach, y_m + reach)
        beam = np.flatnonzero(valid)
        angles = yaw_rad + angle_min_rad + angle_increment_rad * beam
        length = np.where(is_hit[beam], ranges[beam], range_max_m) / res  # in cells
        hit_sel = is_hit[beam]
        cos_a, sin_a = np.cos(angles), np.sin(angles)

        # Window around the robot, in grid cells; local coordinates are >= 1 cell, so
        # truncation is floor.
        fx = (x_m - self._ox) / res
        fy = (y_m - self._oy) / res
        half = math.ceil(range_max_m / res) + 2
        cols = self._log_odds.shape[1]
        r0 = math.floor(fy) - half
        c0 = math.floor(fx) - half
        wc = 2 * half + 1
        lx, ly = fx - c0, fy - r0

        # Ragged samples: beam b gets ceil(length_b / step) samples from the robot out.
        step = p.ray_step_cells
        counts = np.ceil(length / step).astype(np.intp)
        # The samples lie in the box of the robot and the beam ends (plus a cell for
        # rounding): mark only that box, not the whole window.
        ex, ey = lx + cos_a * length, ly + sin_a * length
        bx0 = max(0, math.floor(min(lx, float(ex.min()))) - 1)
        by0 = max(0, math.floor(min(ly, float(ey.min()))) - 1)
        bx1 = min(wc - 1, math.floor(max(lx, float(ex.max()))) + 1)
        by1 = min(wc - 1, math.floor(max(ly, float(ey.max()))) + 1)
        bw = bx1 - bx0 + 1
        mark = np.zeros((by1 - by0 + 1) * bw, dtype=np.int8)
        box = (bx0, by0, bw)
        if not p.compiled_scans or not compiled(_mark_samples_loop)(
            counts, cos_a.astype(np.float32), sin_a.astype(np.float32), lx, ly, step, box, mark
        ):
            mark[:] = 0
            _mark_samples(counts, cos_a, sin_a, lx, ly, step, box, mark)
        # Hit cells: the end point of each beam that hit something.
        flat_hit = (ey[hit_sel].astype(np.intp) - by0) * bw + (ex[hit_sel].astype(np.intp) - bx0)
        mark[flat_hit] = 2
        touched = np.flatnonzero(mark)
        kind = mark[touched]
        gidx = (touched // bw + by0 + r0) * cols + (touched % bw + bx0 + c0)
        lo_flat = self._log_odds.reshape(-1)
        values = lo_flat[gidx]
        values += np.where(kind == 2, np.float32(p.log_odds_hit), np.float32(p.log_odds_miss))
        np.clip(values, p.log_odds_min, p.log_odds_max, out=values)
        lo_flat[gidx] = values
        self._reclassify_cells(gidx, values)
        self.scans_integrated += 1

    def _reclassify_cells(
        self, gidx: npt.NDArray[np.intp], values: npt.NDArray[np.float32]
    ) -> None:
        """Update the classes of the cells with flat indices ``gidx`` (new log-odds
        ``values``) and the versions of their tiles."""
        new = classify(values, self.params)
        cells_flat = self._cells.reshape(-1)
        changed = new != cells_flat[gidx]
        if not np.any(changed):
            return
        self.version += 1
        g = gidx[changed]
        cells_flat[g] = new[changed]
        cols = self._cells.shape[1]
        tile = self._tile
        self._tile_version[(g // cols) // tile, (g % cols) // tile] = self.version

    # ------------------------------------------------------------------ wire

    def to_snapshot(self, header: Header) -> GridSnapshot:
        return GridSnapshot(header=header, info=self.info, cells=NDArray.from_array(self._cells))

    def changed_tiles(self, since_version: int) -> list[tuple[int, int]]:
        """(tile_row, tile_col) of the tiles whose class changed after ``since_version``."""
        tr, tc = np.nonzero(self._tile_version > since_version)
        return [(int(r), int(c)) for r, c in zip(tr, tc, strict=True)]

    def delta_since(self, since_version: int, header: Header, base_seq: int) -> GridDelta:
        """A delta of the tiles changed after ``since_version``, on top of the message
        ``base_seq`` (the receiver holds the grid as of that version)."""
        tile = self._tile
        tiles = tuple(
            GridTile(
                row0=r * tile,
                col0=c * tile,
                cells=NDArray.from_array(
                    self._cells[r * tile : (r + 1) * tile, c * tile : (c + 1) * tile]
                ),
            )
            for r, c in self.changed_tiles(since_version)
        )
        return GridDelta(header=header, info=self.info, base_seq=base_seq, tiles=tiles)

    @classmethod
    def from_cells(cls, params: GridParams, cells: Int8Array, info: GridInfo) -> OccupancyGrid:
        """A grid whose classes are ``cells`` (log-odds set to the clamping bounds:
        free -> ``log_odds_min``, occupied -> ``log_odds_max``, unknown -> 0)."""
        grid = cls(params, info)
        lo = np.zeros(grid._log_odds.shape, dtype=np.float32)
        lo[: info.rows, : info.cols][cells == FREE] = params.log_odds_min
        lo[: info.rows, : info.cols][cells == OCCUPIED] = params.log_odds_max
        grid.load_log_odds(lo, grid._ox, grid._oy)
        return grid

    def load_log_odds(self, log_odds: npt.ArrayLike, origin_x_m: float, origin_y_m: float) -> None:
        """Replace the whole state (crash recovery): the log-odds array must be a whole
        number of tiles. Every tile counts as changed."""
        lo = np.array(log_odds, dtype=np.float32)
        tile = self._tile
        if lo.ndim != 2 or lo.shape[0] % tile or lo.shape[1] % tile:
            raise ValueError(f"log-odds shape {lo.shape} is not a whole number of tiles")
        self._log_odds = lo
        self._ox, self._oy = float(origin_x_m), float(origin_y_m)
        self._cells = classify(lo, self.params)
        self.version += 1
        self._tile_version = np.full(
            (lo.shape[0] // tile, lo.shape[1] // tile), self.version, dtype=np.int64
        )


class GridAssembler:
    """Rebuilds a grid on the receiving side from a snapshot followed by deltas.

    A delta applies only on top of the message its ``base_seq`` names (the last one
    applied); otherwise it is rejected and :attr:`needs_snapshot` stays true until the
    next snapshot (request one on ``map/snapshot``). A delta whose own ``seq`` is not
    newer than the last applied message (a duplicate, or one a snapshot obtained by
    request already contains) is ignored.
    """

    def __init__(self) -> None:
        self.info: GridInfo | None = None
        self._cells: Int8Array | None = None
        self.last_seq: int | None = None
        self.needs_snapshot = True
        self.rejected = 0

    @property
    def cells(self) -> Int8Array | None:
        return self._cells

    def apply(self, update: GridSnapshot | GridDelta) -> bool:
        """Apply a snapshot (always) or a delta (if its base matches). Returns whether it
        was applied."""
        if isinstance(update, GridSnapshot):
            self.info = update.info
            self._cells = np.array(update.cells.to_array(), dtype=np.int8)
            self.last_seq = update.header.seq
            self.needs_snapshot = False
            return True
        if self._cells is None or self.info is None or self.needs_snapshot:
            self.rejected += 1
            return False
        if self.last_seq is not None and update.header.seq <= self.last_seq:
            return False  # a duplicate or a delta the held snapshot already contains
        if update.base_seq != self.last_seq:
            self.rejected += 1
            self.needs_snapshot = True
            return False
        if update.info != self.info:
            self._regrid(update.info)
        cells = self._cells
        for t in update.tiles:
            block = t.cells.to_array()
            cells[t.row0 : t.row0 + block.shape[0], t.col0 : t.col0 + block.shape[1]] = block
        self.last_seq = update.header.seq
        return True

    def absorb(self, messages: Iterable[object]) -> int:
        """Apply every snapshot and delta among ``messages`` in order (anything else is
        skipped); returns how many were rejected (:meth:`apply`)."""
        rejected = 0
        for msg in messages:
            if isinstance(msg, GridSnapshot | GridDelta) and not self.apply(msg):
                rejected += 1
        return rejected

    def _regrid(self, info: GridInfo) -> None:
        """Re-embed the held cells in a grown grid."""
        assert self.info is not None and self._cells is not None
        old = self.info
        res = info.resolution_m
        shift_c = round((old.origin_x_m - info.origin_x_m) / res)
        shift_r = round((old.origin_y_m - info.origin_y_m) / res)
        new = np.full((info.rows, info.cols), UNKNOWN, dtype=np.int8)
        # Overlap of the old grid inside the new one (a grid only grows, but be safe).
        r_lo, c_lo = max(0, shift_r), max(0, shift_c)
        r_hi = min(info.rows, shift_r + old.rows)
        c_hi = min(info.cols, shift_c + old.cols)
        if r_hi > r_lo and c_hi > c_lo:
            new[r_lo:r_hi, c_lo:c_hi] = self._cells[
                r_lo - shift_r : r_hi - shift_r, c_lo - shift_c : c_hi - shift_c
            ]
        self.info, self._cells = info, new


def coverage(
    cells: Int8Array,
    info: GridInfo,
    true_free: BoolArray,
    true_info: GridInfo,
) -> float:
    """Fraction of the true free space observed: of the cells of ``true_free`` (a mask on
    the grid ``true_info``), the share whose centre falls in a known (free or occupied)
    cell of the estimated grid. 0.0 when there is no true free space."""
    rr, cc = np.nonzero(true_free)
    if rr.size == 0:
        return 0.0
    centres = centre_of(true_info, rr, cc)
    rc = cells_of(info, centres)
    inside = (rc[:, 0] >= 0) & (rc[:, 0] < info.rows) & (rc[:, 1] >= 0) & (rc[:, 1] < info.cols)
    known = np.zeros(rr.size, dtype=bool)
    sel = rc[inside]
    known[inside] = cells[sel[:, 0], sel[:, 1]] != UNKNOWN
    return float(np.count_nonzero(known)) / float(rr.size)


def _mark_samples(
    counts: npt.NDArray[np.intp],
    cos_a: npt.NDArray[np.float64],
    sin_a: npt.NDArray[np.float64],
    lx: float,
    ly: float,
    step: float,
    box: tuple[int, int, int],
    mark: npt.NDArray[np.int8],
) -> None:
    """Set ``mark`` (the flat box of width ``box[2]`` from cell ``box[:2]`` of the scan
    window) to 1 at the cells of the beam samples: beam b's k-th sample, k < counts[b],
    at (lx, ly) + k * step * (cos_a[b], sin_a[b]) in float32 (window cells)."""
    bx0, by0, bw = box
    total = int(counts.sum())
    owner = np.repeat(np.arange(counts.size), counts)
    starts = np.cumsum(counts) - counts
    t = (np.arange(total, dtype=np.intp) - np.repeat(starts, counts)).astype(np.float32)
    t *= np.float32(step)
    sx = (np.float32(lx) + cos_a.astype(np.float32)[owner] * t).astype(np.intp)
    sy = (np.float32(ly) + sin_a.astype(np.float32)[owner] * t).astype(np.intp)
    mark[(sy - by0) * bw + (sx - bx0)] = 1


def _mark_samples_loop(
    counts: npt.NDArray[np.intp],
    cos32: npt.NDArray[np.float32],
    sin32: npt.NDArray[np.float32],
    lx: float,
    ly: float,
    step: float,
    box: tuple[int, int, int],
    mark: npt.NDArray[np.int8],
) -> bool:
    """:func:`_mark_samples` in a loop, with its float32 arithmetic operation for
    operation (compiled by numba); False, leaving ``mark`` partly set, when a sample
    falls outside the box (the caller then takes the numpy version, which raises)."""
    bx0, by0, bw = box
    lx32, ly32, step32 = np.float32(lx), np.float32(ly), np.float32(step)
    n = mark.shape[0]
    for b in range(counts.shape[0]):
        c, s = cos32[b], sin32[b]
        for k in range(counts[b]):
            t = np.float32(k) * step32
            sx = int(lx32 + c * t)
            sy = int(ly32 + s * t)
            i = (sy - by0) * bw + (sx - bx0)
            if sx < bx0 or sx >= bx0 + bw or i < 0 or i >= n:
                return False
            mark[i] = 1
    return True

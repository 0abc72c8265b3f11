"""Synthetic multi-room occupancy maps and a simulated 2D lidar, for tests and benchmarks
of the geometric layer (paper §IV-A) without a full house model.

A house is a rectangle split recursively into rooms (binary space partition) with 0.1 m
walls, one 0.9 m door in every split wall (so every room is reachable) and a few pieces
of furniture away from the doors. ``simulate_scan`` casts beams on such a mask;
``explore`` scans from poses spread over part of the house, giving a partially known grid
with real frontiers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from common.grid.occupancy import OccupancyGrid
from common.grid.params import GridParams
from common.msgs import GridInfo

BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class SyntheticHouse:
    """A ground-truth occupancy mask (True = occupied) on the grid ``info``."""

    occupied: BoolArray
    info: GridInfo

    @property
    def free(self) -> BoolArray:
        return ~self.occupied


def synthetic_house(
    rows: int,
    cols: int,
    seed: int,
    resolution_m: float = 0.05,
    min_room_m: float = 2.6,
    wall_m: float = 0.1,
    door_m: float = 0.9,
    furniture_per_room: int = 2,
) -> SyntheticHouse:
    """A house of ``rows`` x ``cols`` cells with origin (0, 0), deterministic in ``seed``."""
    rng = np.random.default_rng(seed)
    occ = np.zeros((rows, cols), dtype=bool)
    wall = max(1, round(wall_m / resolution_m))
    door = round(door_m / resolution_m)
    min_room = round(min_room_m / resolution_m)
    occ[:wall, :] = occ[-wall:, :] = True
    occ[:, :wall] = occ[:, -wall:] = True
    leaves: list[tuple[int, int, int, int]] = []
    doors: list[tuple[int, int, int, int]] = []

    def split(r0: int, c0: int, r1: int, c1: int) -> None:
        h, w = r1 - r0, c1 - c0
        can_h, can_w = h >= 2 * min_room, w >= 2 * min_room
        if not (can_h or can_w) or (h * w < 2.5 * min_room * min_room and rng.random() < 0.5):
            leaves.append((r0, c0, r1, c1))
            return
        horizontal = can_h and (not can_w or h > w or (h == w and rng.random() < 0.5))
        if horizontal:
            r = int(rng.integers(r0 + min_room, r1 - min_room + 1))
            occ[r : r + wall, c0:c1] = True
            d = int(rng.integers(c0 + wall, max(c0 + wall + 1, c1 - door - wall)))
            occ[r : r + wall, d : d + door] = False
            doors.append((r - door, d, r + wall + door, d + door))
            split(r0, c0, r, c1)
            split(r + wall, c0, r1, c1)
        else:
            c = int(rng.integers(c0 + min_room, c1 - min_room + 1))
            occ[r0:r1, c : c + wall] = True
            d = int(rng.integers(r0 + wall, max(r0 + wall + 1, r1 - door - wall)))
            occ[d : d + door, c : c + wall] = False
            doors.append((d, c - door, d + door, c + wall + door))
            split(r0, c0, r1, c)
            split(r0, c + wall, r1, c1)

    split(wall, wall, rows - wall, cols - wall)
    keep_clear = np.zeros_like(occ)
    for r0, c0, r1, c1 in doors:
        keep_clear[max(0, r0) : r1, max(0, c0) : c1] = True
    margin = round(0.6 / resolution_m)
    for r0, c0, r1, c1 in leaves:
        for _ in range(furniture_per_room):
            h = int(rng.integers(round(0.4 / resolution_m), round(1.2 / resolution_m)))
            w = int(rng.integers(round(0.4 / resolution_m), round(1.2 / resolution_m)))
            lo_r, hi_r = r0 + margin, r1 - margin - h
            lo_c, hi_c = c0 + margin, c1 - margin - w
            if hi_r <= lo_r or hi_c <= lo_c:
                continue
            fr = int(rng.integers(lo_r, hi_r))
            fc = int(rng.integers(lo_c, hi_c))
            if keep_clear[fr : fr + h, fc : fc + w].any():
                continue
            occ[fr : fr + h, fc : fc + w] = True
    info = GridInfo(resolution_m=resolution_m, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)
    return SyntheticHouse(occupied=occ, info=info)


def simulate_scan(
    house: SyntheticHouse,
    x_m: float,
    y_m: float,
    yaw_rad: float,
    fov_rad: float = math.radians(110.0),
    beams: int = 220,
    range_max_m: float = 4.0,
) -> tuple[float, float, npt.NDArray[np.float32]]:
    """Ranges of a lidar at (x, y, yaw) on the house: ``(angle_min_rad,
    angle_increment_rad, ranges_m)``, ``inf`` where nothing is hit within range."""
    info = house.info
    res = info.resolution_m
    inc = fov_rad / (beams - 1) if beams > 1 else 0.0
    angle_min = -fov_rad / 2 if beams > 1 else 0.0
    angles = yaw_rad + angle_min + inc * np.arange(beams)
    step = 0.25 * res
    t = np.arange(0.0, range_max_m + step, step)
    xs = x_m + np.cos(angles)[:, None] * t[None, :]
    ys = y_m + np.sin(angles)[:, None] * t[None, :]
    col = np.floor((xs - info.origin_x_m) / res).astype(np.int64)
    row = np.floor((ys - info.origin_y_m) / res).astype(np.int64)
    outside = (row < 0) | (row >= info.rows) | (col < 0) | (col >= info.cols)
    hit = outside.copy()
    ok = ~outside
    hit[ok] = house.occupied[row[ok], col[ok]]
    first = np.argmax(hit, axis=1)
    any_hit = hit[np.arange(beams), first]
    ranges = np.where(any_hit & (t[first] <= range_max_m), t[first], np.inf)
    return angle_min, inc, ranges.astype(np.float32)


def reachable_free(house: SyntheticHouse, x_m: float, y_m: float) -> BoolArray:
    """The free cells 4-connected to the cell of (x, y)."""
    labels, _ = ndimage.label(house.free)
    info = house.info
    row = math.floor((y_m - info.origin_y_m) / info.resolution_m)
    col = math.floor((x_m - info.origin_x_m) / info.resolution_m)
    lab = labels[row, col]
    return np.asarray(labels == lab, dtype=bool) if lab else np.zeros_like(house.free)


def explore(
    house: SyntheticHouse,
    params: GridParams,
    n_poses: int,
    seed: int,
    fraction: float = 0.6,
    beams: int = 360,
    range_max_m: float = 4.0,
) -> OccupancyGrid:
    """A grid built by 360° scans (``beams`` beams) from ``n_poses`` random free poses in
    the part of the house nearest the centre (about ``fraction`` of its free area), so
    the rest stays unknown and frontiers appear at the border."""
    rng = np.random.default_rng(seed)
    info = house.info
    res = info.resolution_m
    clearance = ndimage.distance_transform_edt(house.free) * res
    ok = clearance > 0.35
    rr, cc = np.nonzero(ok)
    centre = np.array([info.rows / 2, info.cols / 2])
    d = np.hypot(rr - centre[0], cc - centre[1])
    keep = d <= np.quantile(d, fraction)
    rr, cc = rr[keep], cc[keep]
    grid = OccupancyGrid.sized(
        params,
        info.origin_x_m,
        info.origin_y_m,
        info.origin_x_m + info.cols * res,
        info.origin_y_m + info.rows * res,
    )
    pick = rng.choice(rr.size, size=min(n_poses, rr.size), replace=False)
    for k in pick:
        x = info.origin_x_m + (cc[k] + 0.5) * res
        y = info.origin_y_m + (rr[k] + 0.5) * res
        yaw = float(rng.uniform(-math.pi, math.pi))
        amin, inc, ranges = simulate_scan(
            house,
            x,
            y,
            yaw,
            fov_rad=2 * math.pi * (1 - 1 / beams),
            beams=beams,
            range_max_m=range_max_m,
        )
        grid.integrate_ranges(x, y, yaw, amin, inc, range_max_m, ranges)
    return grid

"""Navigable space of the geometric layer (paper §IV-A): free cells farther than the robot
radius from any occupied cell, minus forbidden regions (paper §IV-C: objects to avoid are
obstacles for the path).

Inflation dilates the occupied cells by a digital disk (cells whose centre lies within
``radius_m`` of an occupied cell's centre), as a union of rectangles, each two 1-D
dilations by shifted ORs.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

import numpy as np
import numpy.typing as npt

from common.msgs import GridInfo

BoolArray = npt.NDArray[np.bool_]

#: A forbidden circle (x_m, y_m, radius_m) in the map frame.
Circle = tuple[float, float, float]


def disk_offsets(radius_cells: float) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp]]:
    """(drow, dcol) of the cells whose centre is within ``radius_cells`` of the origin."""
    r = math.floor(radius_cells)
    dy, dx = np.mgrid[-r : r + 1, -r : r + 1]
    inside = dx * dx + dy * dy <= radius_cells * radius_cells + 1e-9
    return dy[inside].astype(np.intp), dx[inside].astype(np.intp)


def _dilate_1d(mask: BoolArray, half: int, axis: int) -> BoolArray:
    """OR over the window [i - half, i + half] along ``axis`` (cells beyond are False),
    by doubling: O(log half) shifted ORs."""
    if half <= 0:
        return mask.copy()
    work = np.moveaxis(mask, axis, 0)
    n = work.shape[0]
    length = 2 * half + 1
    pad = np.zeros((n + length - 1, *work.shape[1:]), dtype=bool)
    pad[half : half + n] = work  # pad[j] holds work[j - half]
    done = 1  # pad[j] is the OR over [j, j + done)
    while done < length:
        step = min(done, length - done)
        pad[:-step] |= pad[step:]
        done += step
    return np.moveaxis(pad[:n], 0, axis)


def inflate(mask: BoolArray, radius_cells: float) -> BoolArray:
    """``mask`` dilated by a disk of ``radius_cells`` (cells beyond the array ignored).

    The digital disk is the union of rectangles (half-height dy, half-width
    floor(sqrt(r^2 - dy^2))), and a rectangle dilation is two 1-D dilations, each a few
    shifted ORs: far cheaper than a dense 2-D dilation."""
    if radius_cells < 1.0 or not mask.any():
        return mask.copy()
    r = math.floor(radius_cells)
    widths = [
        math.floor(math.sqrt(radius_cells * radius_cells - dy * dy) + 1e-9) for dy in range(r + 1)
    ]
    out = np.zeros_like(mask)
    column = mask
    for dy in range(r + 1):
        if dy:
            column = _dilate_1d(mask, dy, axis=0)
        if dy < r and widths[dy] == widths[dy + 1]:
            continue  # the taller rectangle of the same width covers this one
        out |= _dilate_1d(column, widths[dy], axis=1)
    return out


def inflate_reference(mask: BoolArray, radius_cells: float) -> BoolArray:
    """The same dilation by stamping the disk around every cell (the plain way)."""
    if radius_cells < 1.0 or not mask.any():
        return mask.copy()
    pad = math.floor(radius_cells)
    rows, cols = mask.shape
    width = cols + 2 * pad
    out = np.zeros((rows + 2 * pad, width), dtype=bool)
    rr, cc = np.nonzero(mask)
    dy, dx = disk_offsets(radius_cells)
    base = (rr + pad) * width + (cc + pad)
    out.reshape(-1)[(base[:, None] + (dy * width + dx)[None, :]).reshape(-1)] = True
    return out[pad : pad + rows, pad : pad + cols]


def rasterise_circles(info: GridInfo, circles: Iterable[Circle]) -> BoolArray:
    """Cells of the grid ``info`` whose centre lies inside any of the circles."""
    out = np.zeros((info.rows, info.cols), dtype=bool)
    res = info.resolution_m
    for x_m, y_m, radius_m in circles:
        c0 = max(0, math.floor((x_m - radius_m - info.origin_x_m) / res))
        c1 = min(info.cols, math.ceil((x_m + radius_m - info.origin_x_m) / res) + 1)
        r0 = max(0, math.floor((y_m - radius_m - info.origin_y_m) / res))
        r1 = min(info.rows, math.ceil((y_m + radius_m - info.origin_y_m) / res) + 1)
        if c1 <= c0 or r1 <= r0:
            continue
        xs = info.origin_x_m + (np.arange(c0, c1) + 0.5) * res - x_m
        ys = info.origin_y_m + (np.arange(r0, r1) + 0.5) * res - y_m
        out[r0:r1, c0:c1] |= ys[:, None] ** 2 + xs[None, :] ** 2 <= radius_m * radius_m
    return out


def navigable(
    cells: npt.NDArray[np.int8],
    resolution_m: float,
    robot_radius_m: float,
) -> BoolArray:
    """Free cells (class 0) not within ``robot_radius_m`` of an occupied cell (class 100).
    Unknown cells are not navigable, and are not inflated."""
    blocked = inflate(cells == 100, robot_radius_m / resolution_m)
    return np.asarray((cells == 0) & ~blocked, dtype=bool)

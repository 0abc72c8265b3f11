"""The robot's own trail: free space proved by the robot's passage (paper §IV-A, the
navigable part of M_k).

The navigable space of :func:`common.grid.inflation.navigable` is the free space outside
the robot-radius inflation of what the lidar has drawn. An obstacle seen only after the
robot passed it (a wardrobe's side, a door frame seen edge-on) can grow that inflation
across the passage the robot came through: the robot then stands in a pocket of the map
that no longer connects to the rest, every frontier outside it counts as unreachable,
and exploration ends with the house half seen. The world is static, so the cells the
robot's centre has already passed through are passable: :class:`Trail` keeps the poses
and :meth:`Trail.mask` rasterises them as a 4-connected line of cells (no wider: a cell
beside the line may lie within the robot's radius of an obstacle, and a path cut through
it would end on the bumper), for :class:`common.grid.geometric_map.GeometricMap` to add
to its navigable space.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from common.msgs import GridInfo

BoolArray = npt.NDArray[np.bool_]

#: Trail points are kept this far apart [m] (the stretch between two poses filled in):
#: under half a 0.05 m cell, so consecutive points are in the same or adjacent cells.
TRAIL_SPACING_M = 0.02
#: A step longer than this [m] between two poses is a jump (a reset, a teleport in a
#: test), not a passage: the two ends are not joined.
TRAIL_MAX_STEP_M = 1.0


class Trail:
    """The positions the robot's centre has passed through [m], in the map frame."""

    def __init__(
        self, spacing_m: float = TRAIL_SPACING_M, max_step_m: float = TRAIL_MAX_STEP_M
    ) -> None:
        self.spacing_m = spacing_m
        self.max_step_m = max_step_m
        self.points: list[tuple[float, float]] = []
        # The last mask, the grid it is of, and how many points it holds: a mask of the
        # same grid only rasterises the points added since (a planning cycle, not the
        # whole episode's trail).
        self._mask: BoolArray | None = None
        self._mask_info: GridInfo | None = None
        self._masked = 0

    def __getstate__(self) -> dict[str, object]:
        # The cached mask is not part of the trail (nor of a saved planner memory).
        return {**self.__dict__, "_mask": None, "_mask_info": None, "_masked": 0}

    def add(self, x_m: float, y_m: float) -> bool:
        """Record the robot at (x, y); the stretch from the last point is filled in at
        ``spacing_m`` (poses arrive every 0.1 s, up to 6 cm apart at full speed; a step
        over ``max_step_m`` is not filled in). Whether the trail grew."""
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            return False
        if self.points:
            lx, ly = self.points[-1]
            step = math.hypot(x_m - lx, y_m - ly)
            if step < self.spacing_m:
                return False
            if step <= self.max_step_m:
                n = math.ceil(step / self.spacing_m)
                self.points += [
                    (lx + (x_m - lx) * i / n, ly + (y_m - ly) * i / n) for i in range(1, n)
                ]
        self.points.append((x_m, y_m))
        return True

    def mask(self, info: GridInfo) -> BoolArray:
        """Cells of the grid ``info`` the trail passes through, 4-connected: where two
        consecutive points lie in diagonal neighbours, the neighbour the segment between
        them crosses (its midpoint's cell, else the one beside the first) is added too.
        Points closer than half a cell keep consecutive cells adjacent; a coarser trail
        leaves gaps (only ``max_step_m`` jumps are meant to)."""
        if self._mask is None or info != self._mask_info:
            self._mask = np.zeros((info.rows, info.cols), dtype=bool)
            self._mask_info, self._masked = info, 0
        if self._masked < len(self.points) and info.rows and info.cols:
            # From the last point already drawn, so its step to the next is closed too.
            start = max(0, self._masked - 1)
            _rasterise(self.points[start:], info, self._mask)
            self._masked = len(self.points)
        return self._mask.copy()


def _rasterise(points: list[tuple[float, float]], info: GridInfo, out: BoolArray) -> None:
    """Set the cells of ``out`` (the grid ``info``) that :meth:`Trail.mask` describes for
    the consecutive ``points``."""
    xy = np.asarray(points, dtype=np.float64)
    res = info.resolution_m
    col = np.floor((xy[:, 0] - info.origin_x_m) / res).astype(np.int64)
    row = np.floor((xy[:, 1] - info.origin_y_m) / res).astype(np.int64)
    rows, cols = [row], [col]
    diagonal = (np.abs(np.diff(row)) == 1) & (np.abs(np.diff(col)) == 1)
    if diagonal.any():
        i = np.nonzero(diagonal)[0]
        mid = 0.5 * (xy[i] + xy[i + 1])
        mid_col = np.floor((mid[:, 0] - info.origin_x_m) / res).astype(np.int64)
        mid_row = np.floor((mid[:, 1] - info.origin_y_m) / res).astype(np.int64)
        # The midpoint lies in a corner neighbour unless it is the corner itself.
        corner = (mid_row != row[i]) ^ (mid_col != col[i])
        rows.append(np.where(corner, mid_row, row[i]))
        cols.append(np.where(corner, mid_col, col[i + 1]))
    r, c = np.concatenate(rows), np.concatenate(cols)
    inside = (r >= 0) & (r < info.rows) & (c >= 0) & (c < info.cols)
    out[r[inside], c[inside]] = True

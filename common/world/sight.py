"""Whether a wall stands between two points of a house (pure).

"Near an object" (paper §III, ℓ^λ_τ: the robot within r_visit of the object) is meant
physically: a spot 0.7 m from a microwave through the kitchen wall is near it by
distance, not by any reading a user would accept. The ground-truth judge and the
benchmark's choice of reachable categories therefore count a point as near an object
only when the segment from the point to the object's centre crosses no wall cell (for
an object whose centre lies in a wall cell, a wall-mounted television, the first point
in front of it: ``House.sight_point``).
Furniture does not block: objects stand on counters and tables. Lengths in metres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True)
class Walls:
    """The wall cells of a house grid (row-major, (rows, cols)) and its geometry."""

    cells: npt.NDArray[np.bool_]
    origin_x_m: float
    origin_y_m: float
    resolution_m: float

    def clear(
        self, points_xy_m: npt.NDArray[np.float64], target_xy_m: tuple[float, float]
    ) -> npt.NDArray[np.bool_]:
        """For each point (N, 2), whether the segment to ``target_xy_m`` crosses no wall
        cell (sampled every quarter cell; the grid's outside counts as no wall)."""
        pts = np.asarray(points_xy_m, dtype=np.float64).reshape(-1, 2)
        if pts.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        res = self.resolution_m
        tx, ty = target_xy_m
        length = np.hypot(pts[:, 0] - tx, pts[:, 1] - ty)
        steps = max(2, math.ceil(float(length.max()) / (res / 4)) + 1)
        t = np.linspace(0.0, 1.0, steps)[None, :]
        xs = pts[:, :1] + (tx - pts[:, :1]) * t
        ys = pts[:, 1:] + (ty - pts[:, 1:]) * t
        rows = np.floor((ys - self.origin_y_m) / res).astype(np.intp)
        cols = np.floor((xs - self.origin_x_m) / res).astype(np.intp)
        shape = self.cells.shape
        inside = (rows >= 0) & (rows < shape[0]) & (cols >= 0) & (cols < shape[1])
        wall = np.zeros(rows.shape, dtype=bool)
        wall[inside] = self.cells[rows[inside], cols[inside]]
        return np.asarray(~wall.any(axis=1), dtype=bool)

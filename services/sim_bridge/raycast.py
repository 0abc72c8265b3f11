"""Vectorised ray casting on a boolean occupancy grid (the lidar and the camera share it).

Rays are marched at a fixed fraction of a cell; the first blocked sample gives the hit
cell, and the exact distance is the ray's entry into that cell (slab test), so ranges are
not quantised to the marching step. Cells outside the grid count as blocked. Lengths in
metres, angles in radians in the world frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.intp]
BoolArray = npt.NDArray[np.bool_]


@dataclass(frozen=True)
class RayHits:
    """Per ray: distance to the first blocked cell (``inf`` if none within range), whether
    the face hit is perpendicular to x (a "vertical" face), and the hit cell (-1 if none).
    ``free_row``/``free_col`` is the last free cell before the hit (or the end)."""

    distance_m: FloatArray
    x_face: BoolArray
    hit_row: IntArray
    hit_col: IntArray
    free_row: IntArray
    free_col: IntArray
    swept_flat: IntArray


class GridRayCaster:
    """Casts rays from one point on a fixed grid (cell (row, col) covers
    x in [origin_x_m + col*res, +res), y in [origin_y_m + row*res, +res)).

    Samples are less than a cell apart along each axis, so between two consecutive samples
    a ray crosses at most one column and one row boundary: the cells it visits are the
    previous sample's, possibly one intermediate cell, and the current sample's. Checking
    the intermediate cell makes the traversal exact (the same cells as a DDA), and the hit
    face and entry distance come from the boundary crossed last.
    """

    def __init__(
        self,
        blocked: BoolArray,
        origin_x_m: float,
        origin_y_m: float,
        resolution_m: float,
    ) -> None:
        self._rows, self._cols = (int(s) for s in blocked.shape)
        # Pad with one blocked ring so that every out-of-grid sample reads as blocked.
        padded = np.ones((self._rows + 2, self._cols + 2), dtype=bool)
        padded[1:-1, 1:-1] = blocked
        self._padded_flat = padded.ravel()
        self._pcols = self._cols + 2
        self.origin_x_m = origin_x_m
        self.origin_y_m = origin_y_m
        self.resolution_m = resolution_m
        self.step_m = 0.99 * resolution_m

    def _blocked(self, rows: IntArray, cols: IntArray) -> BoolArray:
        r = np.clip(rows, -1, self._rows)
        c = np.clip(cols, -1, self._cols)
        out: BoolArray = self._padded_flat[(r + 1) * self._pcols + (c + 1)]
        return out

    def cast(
        self,
        x_m: float,
        y_m: float,
        angles_rad: FloatArray,
        range_max_m: float,
        *,
        want_swept: bool = False,
    ) -> RayHits:
        """Cast one ray per angle from (x, y) up to ``range_max_m``."""
        res = self.resolution_m
        n_rays = int(angles_rad.shape[0])
        n_samples = max(1, int(np.ceil(range_max_m / self.step_m)))
        t = np.arange(1, n_samples + 1, dtype=np.float64) * self.step_m
        t[-1] = min(t[-1], range_max_m)
        cos = np.cos(angles_rad)
        sin = np.sin(angles_rad)
        fx = (x_m - self.origin_x_m) / res
        fy = (y_m - self.origin_y_m) / res
        r_origin = int(np.floor(fy))
        c_origin = int(np.floor(fx))
        cols = np.floor(fx + np.outer(cos, t / res)).astype(np.intp)
        rows = np.floor(fy + np.outer(sin, t / res)).astype(np.intp)
        prev_rows = np.empty_like(rows)
        prev_cols = np.empty_like(cols)
        prev_rows[:, 0] = r_origin
        prev_cols[:, 0] = c_origin
        prev_rows[:, 1:] = rows[:, :-1]
        prev_cols[:, 1:] = cols[:, :-1]
        # The intermediate cell when both a row and a column boundary are crossed: the
        # column boundary first if it is nearer along the ray.
        with np.errstate(divide="ignore", invalid="ignore"):
            inv_c = np.where(np.abs(cos) > 1e-12, 1.0 / cos, np.inf)
            inv_s = np.where(np.abs(sin) > 1e-12, 1.0 / sin, np.inf)
        col_step = cols != prev_cols
        row_step = rows != prev_rows
        x_bound = self.origin_x_m + np.maximum(cols, prev_cols) * res
        y_bound = self.origin_y_m + np.maximum(rows, prev_rows) * res
        tx = np.where(col_step, (x_bound - x_m) * inv_c[:, None], -np.inf)
        ty = np.where(row_step, (y_bound - y_m) * inv_s[:, None], -np.inf)
        both = col_step & row_step
        col_first = tx < ty
        mid_rows = np.where(col_first, prev_rows, rows)
        mid_cols = np.where(col_first, cols, prev_cols)
        mid_blocked = both & self._blocked(mid_rows, mid_cols)
        end_blocked = self._blocked(rows, cols)
        blocked = mid_blocked | end_blocked
        origin_blocked = bool(self._blocked(np.array([r_origin]), np.array([c_origin]))[0])

        hit_any = blocked.any(axis=1)
        first = np.where(hit_any, blocked.argmax(axis=1), n_samples - 1)
        idx = np.arange(n_rays)
        mid_hit = mid_blocked[idx, first]
        txf, tyf = tx[idx, first], ty[idx, first]
        hit_row = np.where(mid_hit, mid_rows[idx, first], rows[idx, first])
        hit_col = np.where(mid_hit, mid_cols[idx, first], cols[idx, first])
        # Entry: into the intermediate cell across the first boundary, else across the last.
        t_entry = np.where(mid_hit, np.minimum(txf, tyf), np.maximum(txf, tyf))
        x_face = np.where(mid_hit, txf < tyf, txf >= tyf)
        # The last free cell: before the intermediate one, or the intermediate one itself.
        via_mid = both[idx, first] & ~mid_hit
        free_row = np.where(via_mid, mid_rows[idx, first], prev_rows[idx, first])
        free_col = np.where(via_mid, mid_cols[idx, first], prev_cols[idx, first])
        if origin_blocked:
            hit_any = np.ones(n_rays, dtype=bool)
            t_entry = np.zeros(n_rays)
            hit_row = np.full(n_rays, r_origin, dtype=np.intp)
            hit_col = np.full(n_rays, c_origin, dtype=np.intp)
            free_row, free_col = hit_row.copy(), hit_col.copy()
            first = np.zeros(n_rays, dtype=np.intp)
        distance = np.where(hit_any, np.maximum(t_entry, 0.0), np.inf)
        distance = np.where(distance <= range_max_m, distance, np.inf)
        hit_row = np.where(hit_any, hit_row, -1)
        hit_col = np.where(hit_any, hit_col, -1)
        free_row = np.where(hit_any, free_row, rows[:, -1])
        free_col = np.where(hit_any, free_col, cols[:, -1])

        if want_swept:
            swept = self._swept(
                rows,
                cols,
                mid_rows,
                mid_cols,
                both,
                first,
                hit_any,
                distance,
                hit_row,
                hit_col,
                r_origin,
                c_origin,
                t,
            )
        else:
            swept = np.empty(0, dtype=np.intp)
        return RayHits(
            distance_m=distance,
            x_face=x_face,
            hit_row=hit_row,
            hit_col=hit_col,
            free_row=free_row,
            free_col=free_col,
            swept_flat=swept,
        )

    def _swept(
        self,
        rows: IntArray,
        cols: IntArray,
        mid_rows: IntArray,
        mid_cols: IntArray,
        both: BoolArray,
        first: IntArray,
        hit_any: BoolArray,
        distance: FloatArray,
        hit_row: IntArray,
        hit_col: IntArray,
        r_origin: int,
        c_origin: int,
        t: FloatArray,
    ) -> IntArray:
        """Flat indices of the in-grid cells each ray crossed before its hit, plus the
        hit cells within range."""
        n_samples = t.shape[0]
        before = np.arange(n_samples)[None, :] < first[:, None]
        before |= (~hit_any)[:, None]
        sel_end = before & (rows >= 0) & (rows < self._rows) & (cols >= 0) & (cols < self._cols)
        sel_mid = before & both
        sel_mid &= (mid_rows >= 0) & (mid_rows < self._rows) & (mid_cols >= 0)
        sel_mid &= mid_cols < self._cols
        parts = [
            rows[sel_end] * self._cols + cols[sel_end],
            mid_rows[sel_mid] * self._cols + mid_cols[sel_mid],
        ]
        if 0 <= r_origin < self._rows and 0 <= c_origin < self._cols:
            parts.append(np.array([r_origin * self._cols + c_origin], dtype=np.intp))
        hit_in = np.isfinite(distance) & (hit_row >= 0) & (hit_row < self._rows)
        hit_in &= (hit_col >= 0) & (hit_col < self._cols)
        parts.append(hit_row[hit_in] * self._cols + hit_col[hit_in])
        return np.concatenate(parts)

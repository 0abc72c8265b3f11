"""Vectorised ray casting on a boolean occupancy grid (the lidar and the camera share it).

Rays are marched in steps of just under a cell and checked exactly at every cell they
cross (see :class:`GridRayCaster`); the distance is the ray's entry into the first blocked
cell, so ranges are not quantised to the step. Cells outside the grid count as blocked.
Lengths in metres, angles in radians in the world frame (paper §V: the 2D lidar and the
RGB-D keyframes are simulated with it).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from common.jit import compiled

#: Samples in the first marching chunk (about 0.8 m at 0.05 m cells); each next chunk is
#: twice as long, so few chunks cover a long range.
_FIRST_CHUNK = 16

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
        *,
        compiled: bool = False,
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
        #: March each ray in a compiled loop (:func:`_march_rays`, compiled: the same
        #: arithmetic, the same hits) instead of in numpy chunks.
        self.compiled = compiled

    def _blocked(self, rows: IntArray, cols: IntArray) -> BoolArray:
        """Blocked lookup for indices already clipped to [-1, rows] x [-1, cols]."""
        out: BoolArray = self._padded_flat[(rows + 1) * self._pcols + (cols + 1)]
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
        """Cast one ray per angle from (x, y) up to ``range_max_m``.

        Rays are marched in chunks of samples; a ray that has hit leaves the march, so the
        cost follows the distances actually travelled rather than the maximum range.
        """
        res = self.resolution_m
        n_rays = int(angles_rad.shape[0])
        n_samples = max(1, int(np.ceil(range_max_m / self.step_m)))
        t_all = np.arange(1, n_samples + 1, dtype=np.float64) * self.step_m
        t_all[-1] = min(t_all[-1], range_max_m)
        cos = np.cos(angles_rad)
        sin = np.sin(angles_rad)
        with np.errstate(divide="ignore"):
            inv_c = np.where(np.abs(cos) > 1e-12, 1.0 / np.where(cos == 0.0, 1.0, cos), np.inf)
            inv_s = np.where(np.abs(sin) > 1e-12, 1.0 / np.where(sin == 0.0, 1.0, sin), np.inf)
        fx = (x_m - self.origin_x_m) / res
        fy = (y_m - self.origin_y_m) / res
        r_origin = int(np.floor(fy))
        c_origin = int(np.floor(fx))
        r_lim, c_lim = self._rows, self._cols

        distance = np.full(n_rays, np.inf)
        x_face = np.zeros(n_rays, dtype=bool)
        hit_row = np.full(n_rays, -1, dtype=np.intp)
        hit_col = np.full(n_rays, -1, dtype=np.intp)
        free_row = np.full(n_rays, r_origin, dtype=np.intp)
        free_col = np.full(n_rays, c_origin, dtype=np.intp)
        swept: list[IntArray] = []
        if want_swept:  # padded flat indices until the end
            swept.append(np.array([(r_origin + 1) * self._pcols + c_origin + 1], dtype=np.intp))

        origin_blocked = bool(
            self._blocked(
                np.array([min(max(r_origin, -1), r_lim)]), np.array([min(max(c_origin, -1), c_lim)])
            )[0]
        )
        if origin_blocked:
            return RayHits(
                distance_m=np.where(range_max_m >= 0.0, np.zeros(n_rays), np.inf),
                x_face=x_face,
                hit_row=np.full(n_rays, r_origin, dtype=np.intp),
                hit_col=np.full(n_rays, c_origin, dtype=np.intp),
                free_row=free_row,
                free_col=free_col,
                swept_flat=np.empty(0, dtype=np.intp),
            )

        if self.compiled:
            return self._cast_compiled(
                x_m,
                y_m,
                cos,
                sin,
                inv_c,
                inv_s,
                t_all / res,
                range_max_m,
                r_origin,
                c_origin,
                want_swept,
            )

        active = np.arange(n_rays)
        last_row = np.full(n_rays, r_origin, dtype=np.intp)
        last_col = np.full(n_rays, c_origin, dtype=np.intp)
        pc = self._pcols
        grid = self._padded_flat
        # Padded coordinates (+1) are non-negative inside the grid, where truncation is
        # floor; a chunk whose rays all end inside the grid needs no clipping.
        fxp, fyp = fx + 1.0, fy + 1.0
        start, chunk = 0, _FIRST_CHUNK
        while start < n_samples:
            t = t_all[start : start + chunk] / res
            start += chunk
            chunk *= 2
            m = t.shape[0]
            ca, sa = cos[active], sin[active]
            end_x = fx + ca * t[-1]
            end_y = fy + sa * t[-1]
            inside = bool(
                (end_x >= 0.0).all()
                and (end_x < c_lim).all()
                and (end_y >= 0.0).all()
                and (end_y < r_lim).all()
            )
            if inside:
                cols = (fxp + ca[:, None] * t[None, :]).astype(np.intp)
                rows = (fyp + sa[:, None] * t[None, :]).astype(np.intp)
            else:
                cols = np.floor(fxp + ca[:, None] * t[None, :]).astype(np.intp)
                rows = np.floor(fyp + sa[:, None] * t[None, :]).astype(np.intp)
                np.clip(cols, 0, c_lim + 1, out=cols)
                np.clip(rows, 0, r_lim + 1, out=rows)
            cols -= 1
            rows -= 1
            prev_rows = np.empty_like(rows)
            prev_cols = np.empty_like(cols)
            prev_rows[:, 0] = last_row[active]
            prev_cols[:, 0] = last_col[active]
            prev_rows[:, 1:] = rows[:, :-1]
            prev_cols[:, 1:] = cols[:, :-1]
            dr = rows - prev_rows
            dc = cols - prev_cols
            both = (dr != 0) & (dc != 0)
            # On a diagonal step, the column boundary is crossed first if it is nearer.
            tx = (self.origin_x_m + np.maximum(cols, prev_cols) * res - x_m) * inv_c[active, None]
            ty = (self.origin_y_m + np.maximum(rows, prev_rows) * res - y_m) * inv_s[active, None]
            col_first = tx < ty
            flat = (rows + 1) * pc + (cols + 1)
            # Intermediate cell: (prev_row, col) if the column boundary comes first, else
            # (row, prev_col).
            mid_flat = np.where(col_first, flat - dr * pc, flat - dc)
            end_blocked = grid[flat]
            mid_blocked = both & grid[mid_flat]
            blocked = mid_blocked | end_blocked
            hit_any = blocked.any(axis=1)
            first = np.where(hit_any, blocked.argmax(axis=1), m)

            if want_swept:
                before = np.arange(m)[None, :] < first[:, None]
                swept.append(flat[before])
                swept.append(mid_flat[before & both])

            if hit_any.any():
                h = np.nonzero(hit_any)[0]
                f = first[h]
                ids = active[h]
                mid_hit = mid_blocked[h, f]
                txf = np.where(dc[h, f] != 0, tx[h, f], -np.inf)
                tyf = np.where(dr[h, f] != 0, ty[h, f], -np.inf)
                # Entry: into the intermediate cell across the first boundary, else the last.
                t_entry = np.where(mid_hit, np.minimum(txf, tyf), np.maximum(txf, tyf))
                distance[ids] = np.maximum(t_entry, 0.0)
                x_face[ids] = np.where(mid_hit, txf < tyf, txf >= tyf)
                cf = col_first[h, f]
                mid_r = np.where(cf, prev_rows[h, f], rows[h, f])
                mid_c = np.where(cf, cols[h, f], prev_cols[h, f])
                hit_row[ids] = np.where(mid_hit, mid_r, rows[h, f])
                hit_col[ids] = np.where(mid_hit, mid_c, cols[h, f])
                via_mid = both[h, f] & ~mid_hit
                free_row[ids] = np.where(via_mid, mid_r, prev_rows[h, f])
                free_col[ids] = np.where(via_mid, mid_c, prev_cols[h, f])
            miss = ~hit_any
            last_row[active[miss]] = rows[miss, -1]
            last_col[active[miss]] = cols[miss, -1]
            active = active[miss]
            if active.size == 0:
                break

        free_row[active] = last_row[active]
        free_col[active] = last_col[active]
        beyond = distance > range_max_m
        distance[beyond] = np.inf
        swept_flat = np.empty(0, dtype=np.intp)
        if want_swept:
            hit = np.isfinite(distance)
            swept.append((hit_row[hit] + 1) * self._pcols + hit_col[hit] + 1)
            prow, pcol = np.divmod(np.concatenate(swept), self._pcols)
            keep = (prow >= 1) & (prow <= r_lim) & (pcol >= 1) & (pcol <= c_lim)
            swept_flat = (prow[keep] - 1) * c_lim + (pcol[keep] - 1)
        hit_row[beyond] = -1
        hit_col[beyond] = -1
        return RayHits(
            distance_m=distance,
            x_face=x_face,
            hit_row=hit_row,
            hit_col=hit_col,
            free_row=free_row,
            free_col=free_col,
            swept_flat=swept_flat,
        )

    def _cast_compiled(
        self,
        x_m: float,
        y_m: float,
        cos: FloatArray,
        sin: FloatArray,
        inv_c: FloatArray,
        inv_s: FloatArray,
        t_cells: FloatArray,
        range_max_m: float,
        r_origin: int,
        c_origin: int,
        want_swept: bool,
    ) -> RayHits:
        n_rays = int(cos.shape[0])
        distance = np.full(n_rays, np.inf)
        x_face = np.zeros(n_rays, dtype=bool)
        hit_row = np.full(n_rays, -1, dtype=np.intp)
        hit_col = np.full(n_rays, -1, dtype=np.intp)
        free_row = np.full(n_rays, r_origin, dtype=np.intp)
        free_col = np.full(n_rays, c_origin, dtype=np.intp)
        size = 1 + 2 * n_rays * t_cells.shape[0] + n_rays if want_swept else 1
        swept = np.empty(size, dtype=np.intp)
        n_swept = compiled(_march_rays)(
            self._padded_flat,
            self._pcols,
            self._rows,
            self._cols,
            self.origin_x_m,
            self.origin_y_m,
            self.resolution_m,
            x_m,
            y_m,
            cos,
            sin,
            inv_c,
            inv_s,
            t_cells,
            r_origin,
            c_origin,
            distance,
            x_face,
            hit_row,
            hit_col,
            free_row,
            free_col,
            swept,
            want_swept,
            range_max_m,
        )
        return RayHits(
            distance_m=distance,
            x_face=x_face,
            hit_row=hit_row,
            hit_col=hit_col,
            free_row=free_row,
            free_col=free_col,
            swept_flat=swept[:n_swept] if want_swept else np.empty(0, dtype=np.intp),
        )


def _march_rays(
    grid: BoolArray,
    pc: int,
    r_lim: int,
    c_lim: int,
    origin_x_m: float,
    origin_y_m: float,
    res: float,
    x_m: float,
    y_m: float,
    cos: FloatArray,
    sin: FloatArray,
    inv_c: FloatArray,
    inv_s: FloatArray,
    t_cells: FloatArray,
    r_origin: int,
    c_origin: int,
    distance: FloatArray,
    x_face: BoolArray,
    hit_row: IntArray,
    hit_col: IntArray,
    free_row: IntArray,
    free_col: IntArray,
    swept: IntArray,
    want_swept: bool,
    range_max_m: float,
) -> int:
    """:meth:`GridRayCaster.cast`'s march, one ray and one sample at a time, with the
    chunked version's arithmetic operation for operation (so the same cells, distances
    and faces); fills the per-ray outputs in place and, with ``want_swept``, ``swept``
    with the flat indices of the grid cells crossed up to and including the hits (the
    same cells as the chunked version, in another order). Returns their count."""
    fx = (x_m - origin_x_m) / res
    fy = (y_m - origin_y_m) / res
    fxp = fx + 1.0
    fyp = fy + 1.0
    n = 0
    if want_swept and 0 <= r_origin < r_lim and 0 <= c_origin < c_lim:
        swept[n] = r_origin * c_lim + c_origin
        n += 1
    for j in range(cos.shape[0]):
        ca = cos[j]
        sa = sin[j]
        prev_row = r_origin
        prev_col = c_origin
        for s in range(t_cells.shape[0]):
            t = t_cells[s]
            col = int(np.floor(fxp + ca * t))
            row = int(np.floor(fyp + sa * t))
            col = min(max(col, 0), c_lim + 1) - 1
            row = min(max(row, 0), r_lim + 1) - 1
            dr = row - prev_row
            dc = col - prev_col
            both = dr != 0 and dc != 0
            tx = (origin_x_m + max(col, prev_col) * res - x_m) * inv_c[j]
            ty = (origin_y_m + max(row, prev_row) * res - y_m) * inv_s[j]
            col_first = tx < ty
            flat = (row + 1) * pc + (col + 1)
            mid_flat = flat - dr * pc if col_first else flat - dc
            end_blocked = grid[flat]
            mid_blocked = both and grid[mid_flat]
            if mid_blocked or end_blocked:
                txf = tx if dc != 0 else -np.inf
                tyf = ty if dr != 0 else -np.inf
                if mid_blocked:
                    t_entry = min(txf, tyf)
                    x_face[j] = txf < tyf
                else:
                    t_entry = max(txf, tyf)
                    x_face[j] = txf >= tyf
                distance[j] = max(t_entry, 0.0)
                mid_r = prev_row if col_first else row
                mid_c = col if col_first else prev_col
                hit_row[j] = mid_r if mid_blocked else row
                hit_col[j] = mid_c if mid_blocked else col
                if both and not mid_blocked:
                    free_row[j] = mid_r
                    free_col[j] = mid_c
                else:
                    free_row[j] = prev_row
                    free_col[j] = prev_col
                if distance[j] > range_max_m:
                    distance[j] = np.inf
                    hit_row[j] = -1
                    hit_col[j] = -1
                elif want_swept and 0 <= hit_row[j] < r_lim and 0 <= hit_col[j] < c_lim:
                    swept[n] = hit_row[j] * c_lim + hit_col[j]
                    n += 1
                break
            if want_swept:
                if 0 <= row < r_lim and 0 <= col < c_lim:
                    swept[n] = row * c_lim + col
                    n += 1
                if both:
                    mid_row = mid_flat // pc - 1
                    mid_col = mid_flat % pc - 1
                    if 0 <= mid_row < r_lim and 0 <= mid_col < c_lim:
                        swept[n] = mid_row * c_lim + mid_col
                        n += 1
            prev_row = row
            prev_col = col
        else:
            free_row[j] = prev_row
            free_col[j] = prev_col
    return n

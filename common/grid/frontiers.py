"""Frontiers of the geometric layer: the waypoints W_g of geometric exploration (paper
§IV-C "Geometric exploration": free regions of M_k neighbouring unknown ones).

A frontier cell is a free cell with an unknown cell (or the edge of the grid) among its 8
neighbours. Frontier cells are grouped into 8-connected clusters; clusters smaller than
``frontier_min_cells`` are dropped as noise; clusters longer than ``frontier_split_m`` are
cut along their principal axis into pieces of about that length, with equal numbers of
cells. Each piece gets a waypoint: its cell nearest the centroid that the robot can
reach (navigable and in the robot's component), else the nearest such cell within
``frontier_snap_m`` of the centroid; a piece with none is dropped (it cannot be a
waypoint). Where the robot's component ends at a gap the map drew narrower than it is,
the cells it reaches through a squeeze (``GridParams.squeeze_m``) count as well, for the
pieces that have no reachable cell of their own.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from common.grid.occupancy import FREE, UNKNOWN
from common.grid.params import GridParams
from common.msgs import Frontier, GridInfo

BoolArray = npt.NDArray[np.bool_]
IntArray = npt.NDArray[np.intp]

_EIGHT = np.ones((3, 3), dtype=bool)


@dataclass(frozen=True)
class FrontierCluster:
    """A frontier piece: its waypoint and centroid (x, y) [m] and its cells (N, 2)
    (row, col)."""

    frontier_id: int
    waypoint_xy_m: tuple[float, float]
    centroid_xy_m: tuple[float, float]
    cells_rc: IntArray

    @property
    def size_cells(self) -> int:
        return int(self.cells_rc.shape[0])

    def to_msg(self) -> Frontier:
        return Frontier(
            frontier_id=self.frontier_id,
            x_m=self.waypoint_xy_m[0],
            y_m=self.waypoint_xy_m[1],
            centroid_x_m=self.centroid_xy_m[0],
            centroid_y_m=self.centroid_xy_m[1],
            size_cells=self.size_cells,
        )


def frontier_mask(cells: npt.NDArray[np.int8]) -> BoolArray:
    """Free cells with an unknown 8-neighbour; beyond the grid counts as unknown."""
    rows, cols = cells.shape
    unknown = np.pad(cells == UNKNOWN, 1, constant_values=True)
    near = np.zeros((rows, cols), dtype=bool)
    for dr in (0, 1, 2):
        for dc in (0, 1, 2):
            near |= unknown[dr : dr + rows, dc : dc + cols]
    return np.asarray((cells == FREE) & near, dtype=bool)


def _split(rc: IntArray, res_m: float, split_m: float) -> list[IntArray]:
    """Indices into ``rc`` of the pieces of a cluster cut along its principal axis into
    pieces of about ``split_m`` (equal numbers of cells)."""
    everything = np.arange(rc.shape[0])
    if rc.shape[0] < 3:
        return [everything]
    pts = rc.astype(np.float64) * res_m
    centred = pts - pts.mean(axis=0)
    _, vecs = np.linalg.eigh(centred.T @ centred)
    proj = centred @ vecs[:, -1]
    pieces = max(1, math.ceil(float(proj.max() - proj.min()) / split_m - 1e-9))
    if pieces == 1:
        return [everything]
    order = np.argsort(proj, kind="stable")
    return list(np.array_split(order, pieces))


def extract_frontiers(
    cells: npt.NDArray[np.int8],
    info: GridInfo,
    params: GridParams,
    reachable: BoolArray | None = None,
    squeeze: Callable[[], BoolArray] | None = None,
) -> list[FrontierCluster]:
    """Frontier pieces of a wire grid. ``reachable`` (same shape) marks the cells a
    waypoint may be snapped to (navigable cells of the robot's component); ``None``
    allows any free cell. ``squeeze()``, asked for at the first piece none of whose
    cells is reachable, marks the cells reached through a squeeze
    (``GridParams.squeeze_m``) besides: such a piece's waypoint is its cell nearest the
    centroid among those, else the nearest reachable cell within ``frontier_snap_m``,
    else the nearest cell of ``squeeze()`` as near; a piece with none is dropped."""
    res = info.resolution_m
    mask = frontier_mask(cells)
    target = (cells == FREE) if reachable is None else reachable
    labels, n = ndimage.label(mask, structure=_EIGHT)
    if n == 0:
        return []
    rr, cc = np.nonzero(mask)
    lab = labels[rr, cc]
    sizes = np.bincount(lab, minlength=n + 1)
    keep = sizes[lab] >= params.frontier_min_cells
    rr, cc, lab = rr[keep], cc[keep], lab[keep]
    if lab.size == 0:
        return []
    order = np.argsort(lab, kind="stable")
    rr, cc, lab = rr[order], cc[order], lab[order]
    starts = np.flatnonzero(np.r_[True, lab[1:] != lab[:-1]])
    ends = np.r_[starts[1:], lab.size]
    extent = (
        np.hypot(
            np.maximum.reduceat(rr, starts) - np.minimum.reduceat(rr, starts),
            np.maximum.reduceat(cc, starts) - np.minimum.reduceat(cc, starts),
        )
        * res
    )

    # Piece ids: one per cluster, more for the long ones (few, split one by one).
    piece = np.empty(lab.size, dtype=np.intp)
    next_id = 0
    for k, (a, b) in enumerate(zip(starts, ends, strict=True)):
        if extent[k] <= params.frontier_split_m:
            piece[a:b] = next_id
            next_id += 1
            continue
        rc = np.stack([rr[a:b], cc[a:b]], axis=1)
        for idx in _split(rc, res, params.frontier_split_m):
            piece[a + idx] = next_id
            next_id += 1
    order = np.argsort(piece, kind="stable")
    rr, cc, piece = rr[order], cc[order], piece[order]
    count = np.bincount(piece, minlength=next_id).astype(np.float64)
    cy = np.bincount(piece, weights=rr, minlength=next_id) / count
    cx = np.bincount(piece, weights=cc, minlength=next_id) / count
    d2_all = (rr - cy[piece]) ** 2 + (cc - cx[piece]) ** 2
    d2 = d2_all.copy()
    d2[~target[rr, cc]] = np.inf
    best_order = np.lexsort((d2, piece))
    first = best_order[np.flatnonzero(np.r_[True, piece[best_order][1:] != piece[best_order][:-1]])]
    bounds = np.r_[np.flatnonzero(np.r_[True, piece[1:] != piece[:-1]]), piece.size]

    snap = math.ceil(params.frontier_snap_m / res)
    out: list[FrontierCluster] = []
    squeezed: BoolArray | None = None
    for p in range(next_id):
        i = int(first[p])
        lo, hi = int(bounds[p]), int(bounds[p + 1])
        if np.isfinite(d2[i]):
            wr, wc = int(rr[i]), int(cc[i])
        else:
            found = None
            if squeeze is not None:
                if squeezed is None:
                    squeezed = squeeze()
                own = squeezed[rr[lo:hi], cc[lo:hi]]
                if own.any():  # its cell nearest the centroid, beyond a squeeze
                    k = int(np.argmin(np.where(own, d2_all[lo:hi], np.inf)))
                    found = (int(rr[lo + k]), int(cc[lo + k]))
            if found is None:
                found = _snap(target, float(cy[p]), float(cx[p]), snap)
            if found is None and squeezed is not None:
                found = _snap(squeezed, float(cy[p]), float(cx[p]), snap)
            if found is None:
                continue
            wr, wc = found
        out.append(
            FrontierCluster(
                frontier_id=len(out),
                waypoint_xy_m=(
                    info.origin_x_m + (wc + 0.5) * res,
                    info.origin_y_m + (wr + 0.5) * res,
                ),
                centroid_xy_m=(
                    info.origin_x_m + (float(cx[p]) + 0.5) * res,
                    info.origin_y_m + (float(cy[p]) + 0.5) * res,
                ),
                cells_rc=np.stack([rr[lo:hi], cc[lo:hi]], axis=1),
            )
        )
    return out


def _snap(target: BoolArray, cy: float, cx: float, snap: int) -> tuple[int, int] | None:
    """The ``target`` cell (row, col) nearest the centroid (``cy``, ``cx``) [cells] within
    ``snap`` cells, or None."""
    rows, cols = target.shape
    r0, r1 = max(0, int(cy) - snap), min(rows, int(cy) + snap + 1)
    c0, c1 = max(0, int(cx) - snap), min(cols, int(cx) + snap + 1)
    tr, tc = np.nonzero(target[r0:r1, c0:c1])
    if tr.size == 0:
        return None
    dd = (tr + r0 - cy) ** 2 + (tc + c0 - cx) ** 2
    j = int(np.argmin(dd))
    if dd[j] > snap * snap:
        return None
    return int(tr[j] + r0), int(tc[j] + c0)

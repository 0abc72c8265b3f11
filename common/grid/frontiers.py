"""Frontiers of the geometric layer: the waypoints W_g of geometric exploration (paper
§IV-C "Geometric exploration": free regions of M_k neighbouring unknown ones).

A frontier cell is a free cell with an unknown cell (or the edge of the grid) among its 8
neighbours. Frontier cells are grouped into 8-connected clusters; clusters smaller than
``frontier_min_cells`` are dropped as noise; clusters longer than ``frontier_split_m`` are
cut along their principal axis into pieces of about that length, with equal numbers of
cells. Each piece gets a waypoint: its cell nearest the centroid that the robot can
reach (navigable and in the robot's component), else the nearest such cell within
``frontier_snap_m`` of the centroid; a piece with none is dropped (it cannot be a
waypoint).
"""

from __future__ import annotations

import math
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
    unknown = np.pad(cells == UNKNOWN, 1, constant_values=True)
    near_unknown = ndimage.binary_dilation(unknown, structure=_EIGHT)[1:-1, 1:-1]
    return np.asarray((cells == FREE) & near_unknown, dtype=bool)


def _split(rc: IntArray, res_m: float, split_m: float) -> list[IntArray]:
    """Cut a cluster along its principal axis into pieces of about ``split_m``."""
    pts = rc.astype(np.float64) * res_m
    centred = pts - pts.mean(axis=0)
    if rc.shape[0] < 3:
        return [rc]
    cov = centred.T @ centred
    _, vecs = np.linalg.eigh(cov)
    proj = centred @ vecs[:, -1]
    length = float(proj.max() - proj.min())
    pieces = max(1, math.ceil(length / split_m - 1e-9))
    if pieces == 1:
        return [rc]
    order = np.argsort(proj, kind="stable")
    return [rc[chunk] for chunk in np.array_split(order, pieces)]


def extract_frontiers(
    cells: npt.NDArray[np.int8],
    info: GridInfo,
    params: GridParams,
    reachable: BoolArray | None = None,
) -> list[FrontierCluster]:
    """Frontier pieces of a wire grid. ``reachable`` (same shape) marks the cells a
    waypoint may be snapped to (navigable cells of the robot's component); ``None``
    allows any free cell."""
    res = info.resolution_m
    mask = frontier_mask(cells)
    target = (cells == FREE) if reachable is None else reachable
    labels, n = ndimage.label(mask, structure=_EIGHT)
    if n == 0:
        return []
    objects = ndimage.find_objects(labels)
    snap = math.ceil(params.frontier_snap_m / res)
    out: list[FrontierCluster] = []
    rows, cols = cells.shape
    for lab, sl in enumerate(objects, start=1):
        if sl is None:
            continue
        rr, cc = np.nonzero(labels[sl] == lab)
        if rr.size < params.frontier_min_cells:
            continue
        rc = np.stack([rr + sl[0].start, cc + sl[1].start], axis=1)
        for piece in _split(rc, res, params.frontier_split_m):
            cr, ccol = piece.mean(axis=0)
            on = target[piece[:, 0], piece[:, 1]]
            if np.any(on):
                cand = piece[on]
            else:
                r0, r1 = max(0, int(cr) - snap), min(rows, int(cr) + snap + 1)
                c0, c1 = max(0, int(ccol) - snap), min(cols, int(ccol) + snap + 1)
                wr, wc = np.nonzero(target[r0:r1, c0:c1])
                if wr.size == 0:
                    continue
                cand = np.stack([wr + r0, wc + c0], axis=1)
            d2 = (cand[:, 0] - cr) ** 2 + (cand[:, 1] - ccol) ** 2
            best = int(np.argmin(d2))
            if d2[best] > snap * snap:
                continue
            wr_, wc_ = cand[best]
            out.append(
                FrontierCluster(
                    frontier_id=len(out),
                    waypoint_xy_m=(
                        info.origin_x_m + (float(wc_) + 0.5) * res,
                        info.origin_y_m + (float(wr_) + 0.5) * res,
                    ),
                    centroid_xy_m=(
                        info.origin_x_m + (float(ccol) + 0.5) * res,
                        info.origin_y_m + (float(cr) + 0.5) * res,
                    ),
                    cells_rc=piece,
                )
            )
    return out

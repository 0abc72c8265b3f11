"""Which parts of a house a robot of a given radius can reach (the precondition of every
episode: all rooms reachable from the start, ARCHITECTURE.md §7)."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from common.world.house import House


def robot_free_mask(house: House, radius_m: float) -> npt.NDArray[np.bool_]:
    """Cells where the centre of a disc of ``radius_m`` can be without touching the true
    occupancy (cell-centre distances, so a little conservative)."""
    res = house.resolution_m
    dist_m = np.asarray(ndimage.distance_transform_edt(~house.occupancy), dtype=np.float64) * res
    return dist_m - res / 2.0 >= radius_m


def reachable_mask(house: House, radius_m: float, x_m: float, y_m: float) -> npt.NDArray[np.bool_]:
    """The cells a disc robot can reach from (x, y) (8-connected); empty if (x, y) itself
    is not free for it."""
    free = robot_free_mask(house, radius_m)
    labels, _ = ndimage.label(free, structure=np.ones((3, 3), dtype=bool))
    row, col = house.cell_of(x_m, y_m)
    if not house.in_grid(row, col) or labels[row, col] == 0:
        return np.zeros_like(free)
    out: npt.NDArray[np.bool_] = labels == labels[row, col]
    return out


def unreachable_rooms(house: House, radius_m: float) -> list[int]:
    """Ids of the rooms that have no cell reachable from the start pose."""
    reach = reachable_mask(house, radius_m, house.start.x_m, house.start.y_m)
    reached = set(np.unique(house.room_index[reach]).tolist())
    return [room.room_id for index, room in enumerate(house.rooms) if index not in reached]


def nearest_robot_free(
    house: House, radius_m: float, x_m: float, y_m: float
) -> tuple[float, float]:
    """(x, y) itself if a disc of ``radius_m`` fits there, else the centre of the nearest
    cell where it fits (the same point if it fits nowhere)."""
    free = robot_free_mask(house, radius_m)
    row, col = house.cell_of(x_m, y_m)
    if house.in_grid(row, col) and free[row, col]:
        return x_m, y_m
    if not free.any():
        return x_m, y_m
    _, (rows, cols) = ndimage.distance_transform_edt(~free, return_indices=True)
    r = min(max(row, 0), free.shape[0] - 1)
    c = min(max(col, 0), free.shape[1] - 1)
    return house.cell_centre(int(rows[r, c]), int(cols[r, c]))

"""The room layer H_k (paper §IV-A, §V "Semantic layers").

Each keyframe is a sample of the room type the VLM gave it, at the robot's position.
Samples of the same type within ``room_cluster_radius_m`` (3 m) form a room: a sample
joins the nearest cluster of its type whose centre is within the radius, or starts one;
two clusters of one type whose centres come within the radius merge (the older id
stays). A room's position is its cluster centre, its extent the largest distance of a
sample from it. An object belongs to the room holding the most samples within
``object_room_radius_m`` (2.5 m) of it (ties: the nearer centre, then the older room).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import numpy.typing as npt

#: Distances within this relative band of a radius are measured again with ``math.hypot``
#: (numpy's hypot may differ from it in the last bit): counts equal the scalar loop's.
_GUARD = 1e-9


@dataclass(frozen=True)
class RoomSample:
    """A keyframe's room type at the robot position (m)."""

    room_type: str
    x_m: float
    y_m: float


@dataclass(frozen=True)
class RoomCluster:
    """A room: its id, type and the samples that form it."""

    room_id: int
    room_type: str
    samples: tuple[RoomSample, ...]

    @cached_property
    def centre(self) -> tuple[float, float]:
        n = len(self.samples)
        return (sum(s.x_m for s in self.samples) / n, sum(s.y_m for s in self.samples) / n)

    @cached_property
    def extent_m(self) -> float:
        cx, cy = self.centre
        return max(math.hypot(s.x_m - cx, s.y_m - cy) for s in self.samples)

    @cached_property
    def _xy(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        xs = np.array([s.x_m for s in self.samples], dtype=np.float64)
        ys = np.array([s.y_m for s in self.samples], dtype=np.float64)
        return xs, ys


def _distance_to(cluster: RoomCluster, x_m: float, y_m: float) -> float:
    cx, cy = cluster.centre
    return math.hypot(cx - x_m, cy - y_m)


def add_sample(
    rooms: Sequence[RoomCluster], sample: RoomSample, radius_m: float, next_id: int
) -> tuple[tuple[RoomCluster, ...], int]:
    """The rooms after ``sample`` and the next free room id."""
    best: int | None = None
    best_d = math.inf
    for i, room in enumerate(rooms):
        if room.room_type != sample.room_type:
            continue
        d = _distance_to(room, sample.x_m, sample.y_m)
        if d <= radius_m and d < best_d:
            best, best_d = i, d
    out = list(rooms)
    if best is None:
        out.append(RoomCluster(next_id, sample.room_type, (sample,)))
        return tuple(out), next_id + 1
    grown = out[best]
    out[best] = RoomCluster(grown.room_id, grown.room_type, (*grown.samples, sample))
    return _merge_close(out, out[best].room_id, radius_m), next_id


def _merge_close(
    rooms: list[RoomCluster], room_id: int, radius_m: float
) -> tuple[RoomCluster, ...]:
    """Merge the cluster ``room_id`` with same-type clusters within the radius, repeatedly."""
    changed = True
    while changed:
        changed = False
        index = next(i for i, r in enumerate(rooms) if r.room_id == room_id)
        grown = rooms[index]
        cx, cy = grown.centre
        for j, other in enumerate(rooms):
            if j == index or other.room_type != grown.room_type:
                continue
            if _distance_to(other, cx, cy) <= radius_m:
                keep, drop = (grown, other) if grown.room_id < other.room_id else (other, grown)
                merged = RoomCluster(keep.room_id, keep.room_type, keep.samples + drop.samples)
                rooms = [r for r in rooms if r.room_id not in (grown.room_id, other.room_id)]
                rooms.append(merged)
                rooms.sort(key=lambda r: r.room_id)
                room_id = merged.room_id
                changed = True
                break
    return tuple(rooms)


def room_of(rooms: Sequence[RoomCluster], x_m: float, y_m: float, radius_m: float) -> int | None:
    """The id of the room holding most samples within ``radius_m`` of (x, y) (ties: the
    nearest centre, then the lower id), or ``None``."""
    return rooms_of(rooms, [(x_m, y_m)], radius_m)[0]


def sample_counts(
    rooms: Sequence[RoomCluster], points: Sequence[tuple[float, float]], radius_m: float
) -> npt.NDArray[np.intp]:
    """(points, rooms) counts: samples of each room with ``math.hypot(s.x_m - x, s.y_m -
    y) <= radius_m`` (exactly that count), from one (points x samples) hypot matrix
    (distances within the guard band of the radius are measured again by ``math.hypot``)."""
    if not rooms or not points:
        return np.zeros((len(points), len(rooms)), dtype=np.intp)
    xs = np.concatenate([r._xy[0] for r in rooms])
    ys = np.concatenate([r._xy[1] for r in rooms])
    starts = np.cumsum([0] + [len(r.samples) for r in rooms[:-1]])
    px = np.array([x for x, _ in points], dtype=np.float64)
    py = np.array([y for _, y in points], dtype=np.float64)
    dx = xs[None, :] - px[:, None]
    dy = ys[None, :] - py[:, None]
    d = np.hypot(dx, dy)
    band = _GUARD * max(1.0, radius_m)
    within = d < radius_m - band
    for i, j in zip(*np.nonzero(np.abs(d - radius_m) <= band), strict=True):
        within[i, j] = math.hypot(float(dx[i, j]), float(dy[i, j])) <= radius_m
    counts: npt.NDArray[np.intp] = np.add.reduceat(within.astype(np.intp), starts, axis=1)
    return counts


def rooms_of(
    rooms: Sequence[RoomCluster], points: Sequence[tuple[float, float]], radius_m: float
) -> list[int | None]:
    """:func:`room_of` of each point, the sample counts of all points and rooms taken at
    once (:func:`sample_counts`)."""
    if not rooms or not points:
        return [None] * len(points)
    out: list[int | None] = []
    for (x_m, y_m), row in zip(
        points, sample_counts(rooms, points, radius_m).tolist(), strict=True
    ):
        best: tuple[int, float, int] | None = None
        best_id: int | None = None
        for room, count in zip(rooms, row, strict=True):
            if count == 0:
                continue
            key = (-count, _distance_to(room, x_m, y_m), room.room_id)
            if best is None or key < best:
                best, best_id = key, room.room_id
        out.append(best_id)
    return out

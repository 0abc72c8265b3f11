"""Procedural houses, seeded (the benchmark's worlds, ARCHITECTURE.md §1, §7).

A house is a rectangle of 60-250 m² (sometimes with a corner cut off, an L) split into a
public zone (living room, kitchen, optional dining room) and a private zone (bedrooms,
bathrooms, optional office and laundry). With three or more private rooms a hallway runs
through the private zone and the private rooms open onto it; otherwise rooms connect
directly. Doors follow a spanning
tree of the room adjacency that prefers hallway and living-room connections (plus an
occasional extra door, and open passages between public rooms), so every room is
reachable.

Objects follow the object-room priors of ProcTHOR (Deitke et al., "ProcTHOR: Large-Scale
Embodied AI Using Procedural Generation", NeurIPS 2022): ``placement-annotations.json``
of the procthor package gives, per AI2-THOR object type, whether it is never (0),
sometimes (1) or commonly (2) found in kitchens, living rooms, bedrooms and bathrooms, and
whether it stands on the floor, on a wall, in a corner or in the middle. Those four room
types use the annotations as they are; the types the annotations do not cover (hallway,
laundry, office, dining room) and ProcTHOR's asset groups (a dining table with chairs, a
television on its stand, a sink in a bathroom, paintings on walls) use the priors in
``_EXTRA_PRIORS`` below. Object sizes are those of real ProcTHOR assets.

Objects stand against walls or in the middle, never overlap each other, keep the area in
front of doors clear, and stay inside their room off the walls. A category can be forced
out of (``exclude_categories``) or into (``require_categories``) a house.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from importlib import resources
from typing import Any

import numpy as np

from common.msgs import Pose2D
from common.world.house import Door, House, Room, WallSegment, WorldObject, box, category_words
from common.world.params import GeneratorParams
from common.world.procthor import asset_sizes
from common.world.reachability import robot_free_mask, unreachable_rooms

Rect = tuple[float, float, float, float]  # x0, y0, x1, y1

PUBLIC = ("living room", "kitchen", "dining room")

#: Relative floor area of each room type (a living room is about twice a bedroom).
_AREA_WEIGHT = {
    "living room": 2.2,
    "kitchen": 1.2,
    "dining room": 1.1,
    "bedroom": 1.1,
    "bathroom": 0.5,
    "office": 0.8,
    "laundry": 0.45,
    "hallway": 0.0,  # sized by its width
}
_MIN_SIDE_M = {"bathroom": 1.6, "laundry": 1.6, "hallway": 1.1}
_DEFAULT_MIN_SIDE_M = 2.2

#: ProcTHOR annotation column per room type.
_ANNOTATION_COLUMN = {
    "kitchen": "inKitchens",
    "living room": "inLivingRooms",
    "bedroom": "inBedrooms",
    "bathroom": "inBathrooms",
}

#: Priors (0/1/2, as the annotations) for what the annotations leave out: room types they
#: do not cover, and objects ProcTHOR places through asset groups rather than by prior.
_EXTRA_PRIORS: dict[str, dict[str, int]] = {
    "kitchen": {},
    "living room": {"Painting": 1},
    "bedroom": {"Painting": 1},
    "bathroom": {"Sink": 2},
    "hallway": {"ShelvingUnit": 1, "HousePlant": 1, "SideTable": 1, "Painting": 2, "Dresser": 1},
    "laundry": {
        "WashingMachine": 2,
        "ClothesDryer": 2,
        "LaundryHamper": 2,
        "ShelvingUnit": 1,
        "GarbageCan": 1,
        "Sink": 1,
    },
    "office": {
        "Desk": 2,
        "ShelvingUnit": 2,
        "FloorLamp": 1,
        "ArmChair": 1,
        "GarbageCan": 2,
        "Painting": 1,
        "HousePlant": 1,
        "Safe": 1,
        "SideTable": 1,
    },
    "dining room": {
        "DiningTable": 2,
        "SideTable": 1,
        "ShelvingUnit": 1,
        "HousePlant": 1,
        "Painting": 2,
        "FloorLamp": 1,
        "Dresser": 1,
    },
}
#: Only placed as members of a group (chairs at a table or a desk, a TV on its stand).
_GROUP_ONLY = {"Chair", "Television"}
#: Small appliances put on a receptacle's top (non-blocking).
_ON_TOP = {"CoffeeMachine", "Microwave", "Toaster", "DeskLamp", "Desktop"}
_RECEPTACLES = {"CounterTop", "DiningTable", "Desk", "Dresser", "SideTable", "ShelvingUnit"}
#: Types that stand in the middle of a room rather than against a wall.
_MIDDLE = {"DiningTable", "CoffeeTable", "Cart", "Ottoman", "DogBed"}
_INCLUDE_PROBABILITY = {1: 0.3, 2: 0.85}
#: The direction an object against wall ``side`` faces (0 bottom, 1 right, 2 top, 3 left).
_FACING = (math.pi / 2, math.pi, -math.pi / 2, 0.0)


@lru_cache(maxsize=1)
def placement_annotations() -> dict[str, dict[str, Any]]:
    """ProcTHOR's placement annotations: column -> objectType -> value."""
    text = resources.files("common.world.data").joinpath("placement-annotations.json").read_text()
    data: dict[str, dict[str, Any]] = json.loads(text)
    return data


@lru_cache(maxsize=1)
def _assets_by_type() -> dict[str, list[tuple[float, float, float]]]:
    out: dict[str, list[tuple[float, float, float]]] = {}
    for _, (object_type, size) in sorted(asset_sizes().items()):
        out.setdefault(object_type, []).append(size)
    return out


def room_prior(room_type: str) -> dict[str, int]:
    """Object type -> 0/1/2 for ``room_type`` (annotations, then the extra priors)."""
    ann = placement_annotations()
    prior: dict[str, int] = {}
    column = _ANNOTATION_COLUMN.get(room_type)
    if column is not None:
        for object_type, value in ann[column].items():
            if value is None or ann["isStructure"].get(object_type):
                continue
            if ann["isPickupable"].get(object_type):
                continue
            placeable = (
                ann["onFloor"].get(object_type)
                or object_type in _ON_TOP
                or ann["inCorner"].get(object_type)
            )
            if placeable and int(value) > 0:
                prior[object_type] = int(value)
    prior.update(_EXTRA_PRIORS.get(room_type, {}))
    return {t: v for t, v in prior.items() if v > 0 and t in _assets_by_type()}


# -- floor plan -----------------------------------------------------------------------------
@dataclass
class _PlanRoom:
    room_id: int
    room_type: str
    rect: Rect


def _program(rng: np.random.Generator, area_m2: float) -> list[str]:
    """The room types of a house of ``area_m2``."""
    n_bed = int(np.clip(round(area_m2 / 60.0 + rng.uniform(-0.4, 0.6)), 1, 4))
    n_bath = 1 + int(area_m2 > 110.0) + int(area_m2 > 190.0 and rng.random() < 0.5)
    rooms = ["living room", "kitchen"] + ["bedroom"] * n_bed + ["bathroom"] * n_bath
    if area_m2 > 100.0 and rng.random() < 0.5:
        rooms.append("dining room")
    if area_m2 > 85.0 and rng.random() < 0.45:
        rooms.append("office")
    if area_m2 > 75.0 and rng.random() < 0.45:
        rooms.append("laundry")
    return rooms


def _split(rect: Rect, weights: Sequence[float], along_x: bool) -> list[Rect]:
    """Cut ``rect`` into strips proportional to ``weights`` along x (or y)."""
    x0, y0, x1, y1 = rect
    total = float(sum(weights))
    out: list[Rect] = []
    pos = x0 if along_x else y0
    span = (x1 - x0) if along_x else (y1 - y0)
    for i, w in enumerate(weights):
        end = (x1 if along_x else y1) if i == len(weights) - 1 else round(pos + span * w / total, 2)
        out.append((pos, y0, end, y1) if along_x else (x0, pos, x1, end))
        pos = end
    return out


def _treemap(rect: Rect, items: Sequence[tuple[str, float]]) -> list[tuple[str, Rect]]:
    """Slice-and-dice along the longer side, halving the list by area."""
    if len(items) == 1:
        return [(items[0][0], rect)]
    total = sum(w for _, w in items)
    acc, cut = 0.0, 1
    for i, (_, w) in enumerate(items[:-1]):
        acc += w
        if acc >= total / 2.0:
            cut = i + 1
            break
    else:
        cut = len(items) - 1
    first, second = items[:cut], items[cut:]
    x0, y0, x1, y1 = rect
    along_x = (x1 - x0) >= (y1 - y0)
    a, b = _split(rect, [sum(w for _, w in first), sum(w for _, w in second)], along_x)
    return _treemap(a, first) + _treemap(b, second)


def _floor_plan(
    rng: np.random.Generator, area_m2: float
) -> tuple[list[_PlanRoom], tuple[float, float]]:
    """Rooms as rectangles tiling a W x D footprint."""
    types = _program(rng, area_m2)
    public = [t for t in types if t in PUBLIC]
    private = [t for t in types if t not in PUBLIC]
    rng.shuffle(private)
    weights = {t: _AREA_WEIGHT[t] * rng.uniform(0.8, 1.25) for t in sorted(set(types))}
    w_pub = [weights[t] for t in public]
    w_priv = [weights[t] * rng.uniform(0.85, 1.15) for t in private]
    aspect = rng.uniform(1.15, 1.7)
    width = math.sqrt(area_m2 * aspect)
    depth = area_m2 / width
    frac_pub = sum(w_pub) / (sum(w_pub) + sum(w_priv))
    x_split = round(width * frac_pub, 2)
    rooms: list[tuple[str, Rect]] = []
    # Public zone: the living room spans the zone's depth next to the private zone; kitchen
    # (and dining room) share the rest.
    pub_rect: Rect = (0.0, 0.0, x_split, round(depth, 2))
    others = [(t, weights[t]) for t in public if t != "living room"]
    living_w = weights["living room"]
    liv_frac = living_w / (living_w + sum(w for _, w in others))
    cut = round(x_split * (1.0 - liv_frac), 2)
    rooms.append(("living room", (cut, 0.0, x_split, pub_rect[3])))
    for t, r in zip(
        [t for t, _ in others],
        _split((0.0, 0.0, cut, pub_rect[3]), [w for _, w in others], along_x=False),
        strict=True,
    ):
        rooms.append((t, r))
    priv_rect: Rect = (x_split, 0.0, round(width, 2), round(depth, 2))
    if len(private) >= 3:
        # A hallway along x through the private zone, rooms above and below it.
        hall_w = round(rng.uniform(1.3, 1.7), 2)
        half = len(private) // 2 + (len(private) % 2 if rng.random() < 0.5 else 0)
        half = min(max(half, 1), len(private) - 1)
        below, above = private[:half], private[half:]
        wb = sum(weights[t] for t in below)
        wa = sum(weights[t] for t in above)
        room_depth = priv_rect[3] - hall_w
        y_hall = round(room_depth * wb / (wa + wb), 2)
        rooms.append(("hallway", (priv_rect[0], y_hall, priv_rect[2], y_hall + hall_w)))
        for group, y0, y1 in ((below, 0.0, y_hall), (above, y_hall + hall_w, priv_rect[3])):
            strips = _split(
                (priv_rect[0], y0, priv_rect[2], y1),
                [weights[t] * rng.uniform(0.9, 1.1) for t in group],
                along_x=True,
            )
            rooms.extend(zip(group, strips, strict=True))
    else:
        rooms.extend(_treemap(priv_rect, [(t, weights[t]) for t in private]))
    plan = [_PlanRoom(room_id=i + 2, room_type=t, rect=r) for i, (t, r) in enumerate(rooms)]
    return plan, (round(width, 2), round(depth, 2))


def _plan_ok(plan: Sequence[_PlanRoom]) -> bool:
    for room in plan:
        x0, y0, x1, y1 = room.rect
        side = min(x1 - x0, y1 - y0)
        if side < _MIN_SIDE_M.get(room.room_type, _DEFAULT_MIN_SIDE_M):
            return False
        if room.room_type != "hallway" and max(x1 - x0, y1 - y0) / side > 3.2:
            return False
    return True


def _transform(plan: list[_PlanRoom], size: tuple[float, float], rng: np.random.Generator) -> None:
    """Mirror the plan at random so that the living room is not always on the left."""
    width, depth = size
    flip_x, flip_y = rng.random() < 0.5, rng.random() < 0.5
    for room in plan:
        x0, y0, x1, y1 = room.rect
        if flip_x:
            x0, x1 = round(width - x1, 2), round(width - x0, 2)
        if flip_y:
            y0, y1 = round(depth - y1, 2), round(depth - y0, 2)
        room.rect = (x0, y0, x1, y1)


_NOTCH_PROBABILITY = 0.4


def _notch(
    plan: list[_PlanRoom], size: tuple[float, float], rng: np.random.Generator, min_area_m2: float
) -> None:
    """Make the footprint an L: shorten a corner room (not the living room or the hallway)
    from the outside, as long as it keeps a usable size and the house its minimum area."""
    width, depth = size
    corners = []
    for room in plan:
        if room.room_type in ("living room", "hallway"):
            continue
        x0, y0, x1, y1 = room.rect
        on_x = abs(x0) < 1e-6 or abs(x1 - width) < 1e-6
        on_y = abs(y0) < 1e-6 or abs(y1 - depth) < 1e-6
        if on_x and on_y:
            corners.append(room)
    if not corners:
        return
    room = corners[int(rng.integers(len(corners)))]
    x0, y0, x1, y1 = room.rect
    min_side = _MIN_SIDE_M.get(room.room_type, _DEFAULT_MIN_SIDE_M)
    along_x = rng.random() < 0.5
    span = (x1 - x0) if along_x else (y1 - y0)
    cut = round(span * float(rng.uniform(0.2, 0.4)), 2)
    other = (y1 - y0) if along_x else (x1 - x0)
    area = sum((r.rect[2] - r.rect[0]) * (r.rect[3] - r.rect[1]) for r in plan)
    if span - cut < min_side or area - cut * other < min_area_m2:
        return
    if along_x:
        x0, x1 = (x0 + cut, x1) if abs(x0) < 1e-6 else (x0, x1 - cut)
    else:
        y0, y1 = (y0 + cut, y1) if abs(y0) < 1e-6 else (y0, y1 - cut)
    room.rect = (round(x0, 2), round(y0, 2), round(x1, 2), round(y1, 2))


# -- doors --------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Shared:
    a: int
    b: int
    vertical: bool  # the shared wall is x = const
    at: float
    lo: float
    hi: float


def _adjacency(plan: Sequence[_PlanRoom], min_overlap_m: float) -> list[_Shared]:
    out = []
    for i, ra in enumerate(plan):
        for rb in plan[i + 1 :]:
            ax0, ay0, ax1, ay1 = ra.rect
            bx0, by0, bx1, by1 = rb.rect
            for xa, xb in ((ax1, bx0), (ax0, bx1)):
                if abs(xa - xb) < 1e-6:
                    lo, hi = max(ay0, by0), min(ay1, by1)
                    if hi - lo >= min_overlap_m:
                        out.append(_Shared(ra.room_id, rb.room_id, True, xa, lo, hi))
            for ya, yb in ((ay1, by0), (ay0, by1)):
                if abs(ya - yb) < 1e-6:
                    lo, hi = max(ax0, bx0), min(ax1, bx1)
                    if hi - lo >= min_overlap_m:
                        out.append(_Shared(ra.room_id, rb.room_id, False, ya, lo, hi))
    return out


def _edge_cost(ta: str, tb: str) -> float:
    pair = {ta, tb}
    if pair == {"hallway", "living room"}:
        return 0.0
    if "hallway" in pair:
        return 1.0
    if pair <= set(PUBLIC):
        return 1.5
    if "living room" in pair:
        return 2.0
    if pair == {"bedroom", "bathroom"}:
        return 3.5
    if "bathroom" in pair or "laundry" in pair:
        return 6.0
    return 5.0


def _doors(plan: Sequence[_PlanRoom], rng: np.random.Generator) -> list[Door] | None:
    """Doors along a cheapest spanning tree of the adjacency (random tie-breaking), plus
    the odd extra door; None when the adjacency does not connect every room."""
    types = {r.room_id: r.room_type for r in plan}
    shared = _adjacency(plan, min_overlap_m=1.2)
    has_hall = "hallway" in types.values()
    scored = []
    for s in shared:
        cost = _edge_cost(types[s.a], types[s.b])
        # With a hallway, private rooms open onto it rather than onto each other.
        private_pair = types[s.a] not in PUBLIC and types[s.b] not in PUBLIC
        if has_hall and private_pair and "hallway" not in {types[s.a], types[s.b]}:
            cost += 10.0
        scored.append((cost + rng.uniform(0.0, 0.5), s))
    scored.sort(key=lambda x: x[0])
    parent = {r.room_id: r.room_id for r in plan}

    def find(i: int) -> int:
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    chosen: list[_Shared] = []
    rest: list[_Shared] = []
    for _, s in scored:
        ra, rb = find(s.a), find(s.b)
        if ra != rb:
            parent[ra] = rb
            chosen.append(s)
        else:
            rest.append(s)
    if len({find(r.room_id) for r in plan}) != 1:
        return None
    for s in rest:
        pair = {types[s.a], types[s.b]}
        if pair <= set(PUBLIC) and rng.random() < 0.35:
            chosen.append(s)
    doors: list[Door] = []
    for s in chosen:
        pair = {types[s.a], types[s.b]}
        length = s.hi - s.lo
        margin = min(0.35, (length - 0.9) / 2.0)
        open_plan = pair <= set(PUBLIC) and rng.random() < 0.5
        if open_plan:
            width = min(length - 2 * margin, rng.uniform(1.6, 3.0))
            kind = "opening"
        else:
            width = 0.9 if "hallway" in pair or rng.random() < 0.7 else 1.2
            width = min(width, length - 2 * margin)
            kind = "door"
        lo, hi = s.lo + margin + width / 2, s.hi - margin - width / 2
        centre = rng.uniform(lo, max(lo, hi))
        c0, c1 = round(centre - width / 2, 3), round(centre + width / 2, 3)
        a, b = ((s.at, c0), (s.at, c1)) if s.vertical else ((c0, s.at), (c1, s.at))
        lo_id, hi_id = sorted((s.a, s.b))
        doors.append(Door(f"{kind}|{lo_id}|{hi_id}|{len(doors)}", lo_id, hi_id, a, b, kind))
    return doors


# -- objects ------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Box:
    x0: float
    y0: float
    x1: float
    y1: float

    def overlaps(self, other: _Box, gap: float = 0.0) -> bool:
        return not (
            self.x1 + gap <= other.x0
            or other.x1 + gap <= self.x0
            or self.y1 + gap <= other.y0
            or other.y1 + gap <= self.y0
        )

    @property
    def centre(self) -> tuple[float, float]:
        return ((self.x0 + self.x1) / 2.0, (self.y0 + self.y1) / 2.0)


class _RoomFurnisher:
    """Places objects in one rectangular room, keeping doors clear."""

    def __init__(
        self,
        room: _PlanRoom,
        doors: Sequence[Door],
        rng: np.random.Generator,
        half_wall_m: float,
        exclude: frozenset[str],
    ) -> None:
        self.room = room
        self.rng = rng
        self.exclude = exclude
        x0, y0, x1, y1 = room.rect
        gap = half_wall_m + 0.02
        self.inner = _Box(x0 + gap, y0 + gap, x1 - gap, y1 - gap)
        self.placed: list[tuple[_Box, WorldObject]] = []
        self.keep_out: list[_Box] = []
        for door in doors:
            if room.room_id not in (door.room_a, door.room_b):
                continue
            (ax, ay), (bx, by) = door.a, door.b
            reach = 1.0
            if abs(ax - bx) < 1e-9:  # wall x = const
                self.keep_out.append(
                    _Box(ax - reach, min(ay, by) - 0.15, ax + reach, max(ay, by) + 0.15)
                )
            else:
                self.keep_out.append(
                    _Box(min(ax, bx) - 0.15, ay - reach, max(ax, bx) + 0.15, ay + reach)
                )
        self.counter = 0

    def _size(self, object_type: str) -> tuple[float, float, float]:
        sizes = _assets_by_type()[object_type]
        w, h, d = sizes[int(self.rng.integers(len(sizes)))]
        return w, h, d

    def _free(self, b: _Box, gap: float = 0.06) -> bool:
        inner = self.inner
        if b.x0 < inner.x0 - 1e-9 or b.y0 < inner.y0 - 1e-9:
            return False
        if b.x1 > inner.x1 + 1e-9 or b.y1 > inner.y1 + 1e-9:
            return False
        if any(b.overlaps(k) for k in self.keep_out):
            return False
        return not any(b.overlaps(p, gap) for p, o in self.placed if o.blocks)

    def _make(
        self,
        object_type: str,
        b: _Box,
        height: float,
        *,
        blocks: bool = True,
        base: float = 0.0,
        group: int | None = None,
        member: int = 0,
        yaw: float = 0.0,
    ) -> WorldObject:
        if group is None:
            instance = f"{object_type}|{self.room.room_id}|{self.counter}"
            self.counter += 1
        else:
            instance = f"{object_type}|{self.room.room_id}|{group}|{member}"
        cx, cy = b.centre
        obj = WorldObject(
            instance_id=instance,
            category=category_words(object_type),
            x_m=round(cx, 4),
            y_m=round(cy, 4),
            footprint=box(b.x0, b.y0, b.x1, b.y1),
            height_m=height,
            blocks=blocks,
            room_id=self.room.room_id,
            base_m=base,
            yaw_rad=yaw,
        )
        self.placed.append((b, obj))
        return obj

    def _against_wall(self, w: float, d: float, corner: bool) -> tuple[_Box, float] | None:
        """A box of width w (along the wall) and depth d with its back to a wall, and the
        direction its front faces."""
        inner = self.inner
        for _ in range(25):
            side = int(self.rng.integers(4))
            along_x = side in (0, 2)
            length = (inner.x1 - inner.x0) if along_x else (inner.y1 - inner.y0)
            if w > length:
                continue
            if corner and self.rng.random() < 0.3:
                pos = 0.0 if self.rng.random() < 0.5 else length - w
            else:
                pos = float(self.rng.uniform(0.0, length - w))
            if side == 0:  # bottom wall, facing +y
                b = _Box(inner.x0 + pos, inner.y0, inner.x0 + pos + w, inner.y0 + d)
            elif side == 2:  # top wall
                b = _Box(inner.x0 + pos, inner.y1 - d, inner.x0 + pos + w, inner.y1)
            elif side == 1:  # right wall
                b = _Box(inner.x1 - d, inner.y0 + pos, inner.x1, inner.y0 + pos + w)
            else:  # left wall
                b = _Box(inner.x0, inner.y0 + pos, inner.x0 + d, inner.y0 + pos + w)
            if self._free(b):
                return b, _FACING[side]
        return None

    def _in_middle(self, w: float, d: float, clearance: float) -> _Box | None:
        inner = self.inner
        for _ in range(25):
            ww, dd = (w, d) if self.rng.random() < 0.5 else (d, w)
            lo_x, hi_x = inner.x0 + clearance, inner.x1 - clearance - ww
            lo_y, hi_y = inner.y0 + clearance, inner.y1 - clearance - dd
            if hi_x < lo_x or hi_y < lo_y:
                continue
            x = float(self.rng.uniform(lo_x, hi_x))
            y = float(self.rng.uniform(lo_y, hi_y))
            b = _Box(x, y, x + ww, y + dd)
            if self._free(b, gap=0.6):
                return b
        return None

    def place(self, object_type: str) -> list[WorldObject]:
        """Place one ``object_type`` (with its group); [] if it does not fit."""
        if category_words(object_type) in self.exclude:
            return []
        ann = placement_annotations()
        w, h, d = self._size(object_type)
        yaw = 0.0
        if object_type in _MIDDLE:
            b = self._in_middle(w, d, clearance=0.9 if object_type == "DiningTable" else 0.6)
        else:
            walled = self._against_wall(w, d, corner=bool(ann["inCorner"].get(object_type)))
            b, yaw = walled if walled is not None else (None, 0.0)
        if b is None:
            return []
        if object_type == "Painting":
            return self._painting(w, h)
        group = self.counter
        self.counter += 1
        if object_type in ("DiningTable", "Desk"):
            out = [self._make(object_type, b, h, group=group, member=0, yaw=yaw)]
            out += self._chairs(b, group, n_max=1 if object_type == "Desk" else 6)
            return out
        if object_type == "TVStand":
            out = [self._make(object_type, b, h, group=group, member=0, yaw=yaw)]
            if "television" not in self.exclude:
                tw, th, td = self._size("Television")
                long_side = max(b.x1 - b.x0, b.y1 - b.y0)
                short_side = min(b.x1 - b.x0, b.y1 - b.y0)
                tw, td = min(tw, long_side), min(td, short_side)
                cx, cy = b.centre
                if (b.x1 - b.x0) >= (b.y1 - b.y0):
                    tv = _Box(cx - tw / 2, cy - td / 2, cx + tw / 2, cy + td / 2)
                else:
                    tv = _Box(cx - td / 2, cy - tw / 2, cx + td / 2, cy + tw / 2)
                out.append(
                    self._make(
                        "Television", tv, th, blocks=False, base=h, group=group, member=1, yaw=yaw
                    )
                )
            return out
        obj = self._make(object_type, b, h, group=group, member=0, yaw=yaw)
        return [obj]

    def _chairs(self, table: _Box, group: int, n_max: int) -> list[WorldObject]:
        if "chair" in self.exclude:
            return []
        out: list[WorldObject] = []
        cw, ch, cd = self._size("Chair")
        size = max(cw, cd)
        cx, cy = table.centre
        sides = [
            _Box(cx - size / 2, table.y0 - size - 0.02, cx + size / 2, table.y0 - 0.02),
            _Box(cx - size / 2, table.y1 + 0.02, cx + size / 2, table.y1 + size + 0.02),
            _Box(table.x0 - size - 0.02, cy - size / 2, table.x0 - 0.02, cy + size / 2),
            _Box(table.x1 + 0.02, cy - size / 2, table.x1 + size + 0.02, cy + size / 2),
        ]
        # Each chair faces the table: from below +y, from above -y, from the left +x.
        facing = (math.pi / 2, -math.pi / 2, 0.0, math.pi)
        order = self.rng.permutation(len(sides))
        for k in order[: min(n_max, 4)]:
            b = sides[int(k)]
            if self._free(b, gap=0.0):
                out.append(
                    self._make("Chair", b, ch, group=group, member=len(out) + 1, yaw=facing[int(k)])
                )
        return out

    def _painting(self, w: float, h: float) -> list[WorldObject]:
        inner = self.inner
        depth = 0.03
        for _ in range(10):
            side = int(self.rng.integers(4))
            along_x = side in (0, 2)
            length = (inner.x1 - inner.x0) if along_x else (inner.y1 - inner.y0)
            if w > length - 0.2:
                continue
            pos = float(self.rng.uniform(0.1, length - w - 0.1))
            if side == 0:
                b = _Box(inner.x0 + pos, inner.y0, inner.x0 + pos + w, inner.y0 + depth)
            elif side == 2:
                b = _Box(inner.x0 + pos, inner.y1 - depth, inner.x0 + pos + w, inner.y1)
            elif side == 1:
                b = _Box(inner.x1 - depth, inner.y0 + pos, inner.x1, inner.y0 + pos + w)
            else:
                b = _Box(inner.x0, inner.y0 + pos, inner.x0 + depth, inner.y0 + pos + w)
            if any(b.overlaps(k) for k in self.keep_out):
                continue
            if any(b.overlaps(p) for p, o in self.placed if o.category == "painting"):
                continue
            base = round(float(self.rng.uniform(1.2, 1.6)), 3)
            return [self._make("Painting", b, h, blocks=False, base=base, yaw=_FACING[side])]
        return []

    def put_on_top(self, object_type: str) -> list[WorldObject]:
        """A small appliance on a receptacle of this room (non-blocking)."""
        if category_words(object_type) in self.exclude:
            return []
        hosts = [
            (b, o)
            for b, o in self.placed
            if o.blocks and o.instance_id.split("|")[0] in _RECEPTACLES and o.height_m < 1.3
        ]
        if not hosts:
            return []
        b, host = hosts[int(self.rng.integers(len(hosts)))]
        w, h, d = self._size(object_type)
        if w > (b.x1 - b.x0) or d > (b.y1 - b.y0):
            w, d = d, w
        if w > (b.x1 - b.x0) or d > (b.y1 - b.y0):
            return []
        x = float(self.rng.uniform(b.x0, b.x1 - w))
        y = float(self.rng.uniform(b.y0, b.y1 - d))
        return [self._make(object_type, _Box(x, y, x + w, y + d), h, blocks=False, base=host.top_m)]


def _furnish(
    plan: Sequence[_PlanRoom],
    doors: Sequence[Door],
    rng: np.random.Generator,
    params: GeneratorParams,
) -> list[WorldObject]:
    exclude = frozenset(params.exclude_categories)
    half = params.wall_thickness_m / 2.0
    ann = placement_annotations()
    objects: list[WorldObject] = []
    furnishers = {r.room_id: _RoomFurnisher(r, doors, rng, half, exclude) for r in plan}
    for room in plan:
        f = furnishers[room.room_id]
        prior = room_prior(room.room_type)
        # Common things first, big before small, so that they find a wall.
        types = sorted(prior)
        floor_types = [t for t in types if t not in _ON_TOP and t not in _GROUP_ONLY]
        sizes = {t: max(w * d for w, _, d in _assets_by_type()[t]) for t in floor_types}
        floor_types.sort(key=lambda t: (-prior[t], -sizes[t]))
        budget = 0.35 * (room.rect[2] - room.rect[0]) * (room.rect[3] - room.rect[1])
        used = 0.0
        for object_type in floor_types:
            if rng.random() >= _INCLUDE_PROBABILITY[prior[object_type]]:
                continue
            count = 1
            if ann["multiplePerRoom"].get(object_type) and rng.random() < 0.3:
                count = 2
            for _ in range(count):
                if used > budget:
                    break
                placed = f.place(object_type)
                used += sum(
                    (max(x for x, _ in o.footprint) - min(x for x, _ in o.footprint))
                    * (max(y for _, y in o.footprint) - min(y for _, y in o.footprint))
                    for o in placed
                    if o.blocks
                )
                objects.extend(placed)
        for object_type in types:
            if object_type in _ON_TOP and rng.random() < _INCLUDE_PROBABILITY[prior[object_type]]:
                objects.extend(f.put_on_top(object_type))
    present = {o.category for o in objects}
    for category in params.require_categories:
        if category in present or category in exclude:
            continue
        objects.extend(_place_required(category, plan, furnishers))
    return objects


def _place_required(
    category: str, plan: Sequence[_PlanRoom], furnishers: dict[int, _RoomFurnisher]
) -> list[WorldObject]:
    """One instance of ``category`` in the room where its prior is highest."""
    object_type = next((t for t in _assets_by_type() if category_words(t) == category), None)
    if object_type is None:
        raise ValueError(f"no ProcTHOR asset of category {category!r}")
    ranked = sorted(plan, key=lambda r: -room_prior(r.room_type).get(object_type, 0))
    for room in ranked:
        f = furnishers[room.room_id]
        placed = f.put_on_top(object_type) if object_type in _ON_TOP else f.place(object_type)
        if placed:
            return placed
    return []


def _start_pose(house: House, rng: np.random.Generator, room_types: Sequence[str]) -> Pose2D:
    free = robot_free_mask(house, 0.45)
    for room_type in room_types:
        indices = [i for i, r in enumerate(house.rooms) if r.room_type == room_type]
        for index in indices:
            rows, cols = np.nonzero(free & (house.room_index == index))
            if rows.size:
                k = int(rng.integers(rows.size))
                x, y = house.cell_centre(int(rows[k]), int(cols[k]))
                return Pose2D(x_m=x, y_m=y, yaw_rad=float(rng.uniform(-math.pi, math.pi)))
    x, y = house.rooms[0].centroid
    return Pose2D(x_m=x, y_m=y, yaw_rad=0.0)


def generate_house(seed: int, params: GeneratorParams | None = None) -> House:
    """A procedural house; the same seed and params give the same house."""
    p = params or GeneratorParams()
    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x40C5E]))
    for _attempt in range(200):
        area = float(rng.uniform(p.area_min_m2, p.area_max_m2))
        plan, size = _floor_plan(rng, area)
        if not _plan_ok(plan):
            continue
        _transform(plan, size, rng)
        if rng.random() < _NOTCH_PROBABILITY:
            _notch(plan, size, rng, p.area_min_m2)
        doors = _doors(plan, rng)
        if doors is None:
            continue
        objects = _furnish(plan, doors, rng, p)
        rooms = tuple(Room(r.room_id, r.room_type, box(*r.rect)) for r in plan)
        walls = tuple(WallSegment(a, b) for r in plan for a, b in _rect_sides(r.rect))
        house = _assemble(seed, rooms, walls, doors, objects, rng, p)
        missing = unreachable_rooms(house, p.reach_radius_m)
        if missing:
            # Furniture cut a room off: drop the blocking objects of those rooms.
            cut = set(missing)
            objects = [o for o in objects if o.room_id not in cut or o.category == "painting"]
            house = _assemble(seed, rooms, walls, doors, objects, rng, p)
            if unreachable_rooms(house, p.reach_radius_m):
                continue
        return house
    raise RuntimeError(f"no valid house for seed {seed}")


def _assemble(
    seed: int,
    rooms: tuple[Room, ...],
    walls: tuple[WallSegment, ...],
    doors: Sequence[Door],
    objects: Sequence[WorldObject],
    rng: np.random.Generator,
    p: GeneratorParams,
) -> House:
    draft = House.build(
        name=f"generated_{seed}",
        rooms=rooms,
        wall_segments=walls,
        doors=doors,
        objects=objects,
        start=Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0),
        wall_thickness_m=p.wall_thickness_m,
        wall_height_m=p.wall_height_m,
    )
    start = _start_pose(draft, rng, ("living room", "hallway", "kitchen"))
    return dataclasses.replace(draft, start=start)


def _rect_sides(rect: Rect) -> list[tuple[tuple[float, float], tuple[float, float]]]:
    x0, y0, x1, y1 = rect
    return [((x0, y0), (x1, y0)), ((x1, y0), (x1, y1)), ((x1, y1), (x0, y1)), ((x0, y1), (x0, y0))]

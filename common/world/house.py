"""Ground-truth house: the world the robot explores (ARCHITECTURE.md §1, paper §VI).

A :class:`House` holds the rooms (type and floor polygon), the doors, the objects with
their footprints and heights, the start pose, and rasters at the grid resolution:

- ``walls``: structural walls only (True = wall);
- ``occupancy``: walls, blocking objects and everything outside the rooms (True = blocked);
- ``room_index``: the index into ``rooms`` of the room each cell belongs to (-1 outside).

Cell (row, col) covers x in [origin_x_m + col*res, +res), y in [origin_y_m + row*res, +res),
the convention of :class:`common.msgs.GridInfo`. All lengths are metres, angles radians.
"""

from __future__ import annotations

import math
import re
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
from matplotlib.path import Path

from common.msgs import GridInfo, Pose2D
from common.world.sight import Walls

BoolGrid = npt.NDArray[np.bool_]
Point = tuple[float, float]
Polygon = tuple[Point, ...]


@dataclass(frozen=True)
class Room:
    """A room: id, lower-case type (e.g. ``"living room"``) and floor polygon (m)."""

    room_id: int
    room_type: str
    polygon: Polygon

    @property
    def area_m2(self) -> float:
        return polygon_area(self.polygon)

    @property
    def centroid(self) -> Point:
        return polygon_centroid(self.polygon)


@dataclass(frozen=True)
class Door:
    """A passage in a wall between two rooms (``room_b`` is -1 for the outside): the
    segment ``a``-``b`` along the wall, ``width_m`` long. ``kind`` is ``"door"`` (a
    doorway) or ``"opening"`` (no wall at all between the rooms). Doors to the outside
    stay closed."""

    door_id: str
    room_a: int
    room_b: int
    a: Point
    b: Point
    kind: str = "door"

    @property
    def width_m(self) -> float:
        return math.dist(self.a, self.b)

    @property
    def centre(self) -> Point:
        return ((self.a[0] + self.b[0]) / 2.0, (self.a[1] + self.b[1]) / 2.0)


@dataclass(frozen=True)
class WorldObject:
    """An object instance: lower-case category words (``"dining table"``), centre and
    footprint polygon in the plane (m), height of its top ``height_m`` above its base at
    ``base_m`` above the floor, whether it blocks the lidar and the robot, its room and
    the direction its front faces."""

    instance_id: str
    category: str
    x_m: float
    y_m: float
    footprint: Polygon
    height_m: float
    blocks: bool
    room_id: int | None
    base_m: float = 0.0
    #: the direction its front faces (rad, map frame): a sofa's seat, a bed's foot
    yaw_rad: float = 0.0

    @property
    def top_m(self) -> float:
        return self.base_m + self.height_m

    def distance_to(self, x_m: float, y_m: float) -> float:
        """Planar distance (m) from (x, y) to the footprint (0 inside). A large object (a
        bed) is visited from beside it: its centre may be out of reach."""
        pts = self.footprint
        if point_in_polygon(x_m, y_m, pts):
            return 0.0
        best = math.inf
        n = len(pts)
        for i in range(n):
            ax, ay = pts[i]
            bx, by = pts[(i + 1) % n]
            dx, dy = bx - ax, by - ay
            seg2 = dx * dx + dy * dy
            t = 0.0 if seg2 < 1e-18 else ((x_m - ax) * dx + (y_m - ay) * dy) / seg2
            t = min(1.0, max(0.0, t))
            best = min(best, math.hypot(ax + t * dx - x_m, ay + t * dy - y_m))
        return best


@dataclass(frozen=True)
class WallSegment:
    """A straight wall centre line from ``a`` to ``b`` (m)."""

    a: Point
    b: Point


@dataclass(frozen=True, eq=False)
class House:
    """A ground-truth house with its rasters (see the module docstring)."""

    name: str
    rooms: tuple[Room, ...]
    doors: tuple[Door, ...]
    objects: tuple[WorldObject, ...]
    start: Pose2D
    resolution_m: float
    origin_x_m: float
    origin_y_m: float
    walls: BoolGrid
    occupancy: BoolGrid
    room_index: npt.NDArray[np.int16]
    wall_height_m: float = 2.6
    wall_segments: tuple[WallSegment, ...] = field(default=())

    # -- geometry of the grid -------------------------------------------------------------
    @property
    def shape(self) -> tuple[int, int]:
        rows, cols = self.occupancy.shape
        return int(rows), int(cols)

    @property
    def grid_info(self) -> GridInfo:
        rows, cols = self.shape
        return GridInfo(
            resolution_m=self.resolution_m,
            origin_x_m=self.origin_x_m,
            origin_y_m=self.origin_y_m,
            rows=rows,
            cols=cols,
        )

    @property
    def free_mask(self) -> BoolGrid:
        """True where a cell is inside a room and not blocked."""
        return ~self.occupancy

    @property
    def extent_m(self) -> tuple[float, float, float, float]:
        """(x_min, x_max, y_min, y_max) of the grid."""
        rows, cols = self.shape
        return (
            self.origin_x_m,
            self.origin_x_m + cols * self.resolution_m,
            self.origin_y_m,
            self.origin_y_m + rows * self.resolution_m,
        )

    @property
    def floor_area_m2(self) -> float:
        return float(sum(room.area_m2 for room in self.rooms))

    def wall_cells(self) -> Walls:
        """The wall cells with the grid's geometry (:mod:`common.world.sight`)."""
        return Walls(self.walls, self.origin_x_m, self.origin_y_m, self.resolution_m)

    def sight_point(self, obj: WorldObject, max_m: float = 0.3) -> Point:
        """The end of a line of sight to ``obj`` (:mod:`common.world.sight`): its centre,
        or, when the centre lies in a wall cell (a wall-mounted television or painting,
        its back on the wall line, drawn into the wall's thickness), the first point out
        of the wall cells along the direction its front faces, at most ``max_m`` [m] away.
        Without it no line of sight reached such an object: the judge could never credit
        a robot standing in front of a wall-mounted television."""
        row, col = self.cell_of(obj.x_m, obj.y_m)
        if not self.in_grid(row, col) or not self.walls[row, col]:
            return (obj.x_m, obj.y_m)
        step = self.resolution_m / 4.0
        dx, dy = math.cos(obj.yaw_rad), math.sin(obj.yaw_rad)
        for i in range(1, math.ceil(max_m / step) + 1):
            x, y = obj.x_m + i * step * dx, obj.y_m + i * step * dy
            r, c = self.cell_of(x, y)
            if self.in_grid(r, c) and not self.walls[r, c]:
                return (x, y)
        return (obj.x_m, obj.y_m)

    def cell_of(self, x_m: float, y_m: float) -> tuple[int, int]:
        """(row, col) of the cell containing (x, y); may lie outside the grid."""
        col = math.floor((x_m - self.origin_x_m) / self.resolution_m)
        row = math.floor((y_m - self.origin_y_m) / self.resolution_m)
        return row, col

    def cell_centre(self, row: int, col: int) -> Point:
        """World centre (x, y) of cell (row, col)."""
        return (
            self.origin_x_m + (col + 0.5) * self.resolution_m,
            self.origin_y_m + (row + 0.5) * self.resolution_m,
        )

    def in_grid(self, row: int, col: int) -> bool:
        rows, cols = self.shape
        return 0 <= row < rows and 0 <= col < cols

    # -- queries --------------------------------------------------------------------------
    def is_free(self, x_m: float, y_m: float) -> bool:
        """True when (x, y) is inside a room and not on a wall or a blocking object."""
        row, col = self.cell_of(x_m, y_m)
        return self.in_grid(row, col) and not bool(self.occupancy[row, col])

    def room_at(self, x_m: float, y_m: float) -> Room | None:
        """The room containing (x, y), or None outside the house."""
        row, col = self.cell_of(x_m, y_m)
        if not self.in_grid(row, col):
            return None
        index = int(self.room_index[row, col])
        return self.rooms[index] if index >= 0 else None

    def room(self, room_id: int) -> Room:
        for room in self.rooms:
            if room.room_id == room_id:
                return room
        raise KeyError(room_id)

    def objects_of(self, category: str) -> tuple[WorldObject, ...]:
        return tuple(o for o in self.objects if o.category == category)

    @property
    def categories(self) -> frozenset[str]:
        return frozenset(o.category for o in self.objects)

    def door_graph(self) -> dict[int, set[int]]:
        """Room adjacency through doors (outside excluded)."""
        graph: dict[int, set[int]] = {room.room_id: set() for room in self.rooms}
        for door in self.doors:
            if door.room_a in graph and door.room_b in graph:
                graph[door.room_a].add(door.room_b)
                graph[door.room_b].add(door.room_a)
        return graph

    # -- construction ---------------------------------------------------------------------
    @classmethod
    def build(
        cls,
        *,
        name: str,
        rooms: Sequence[Room],
        wall_segments: Sequence[WallSegment],
        doors: Sequence[Door],
        objects: Sequence[WorldObject],
        start: Pose2D,
        resolution_m: float = 0.05,
        wall_thickness_m: float = 0.1,
        wall_height_m: float = 2.6,
        margin_m: float = 0.5,
    ) -> House:
        """Rasterise rooms, walls (``wall_thickness_m`` thick, door openings cut out) and
        blocking objects into a house whose grid covers the rooms plus ``margin_m``."""
        if not rooms:
            raise ValueError("a house needs at least one room")
        xs = [p[0] for room in rooms for p in room.polygon]
        ys = [p[1] for room in rooms for p in room.polygon]
        origin_x = math.floor((min(xs) - margin_m) / resolution_m) * resolution_m
        origin_y = math.floor((min(ys) - margin_m) / resolution_m) * resolution_m
        cols = math.ceil((max(xs) + margin_m - origin_x) / resolution_m)
        rows = math.ceil((max(ys) + margin_m - origin_y) / resolution_m)
        raster = _Raster(origin_x, origin_y, resolution_m, rows, cols)

        room_index = np.full((rows, cols), -1, dtype=np.int16)
        for index, room in enumerate(rooms):
            room_index[raster.polygon_mask(room.polygon)] = index

        walls = np.zeros((rows, cols), dtype=bool)
        half = wall_thickness_m / 2.0
        for seg in wall_segments:
            raster.mark_segment(walls, seg.a, seg.b, half, value=True)
        openings = np.zeros((rows, cols), dtype=bool)
        for door in doors:
            if door.room_a < 0 or door.room_b < 0:
                continue
            # Cut the opening through the full wall thickness (plus a cell of slack so
            # that no sliver of wall survives rounding).
            raster.mark_segment(
                openings, door.a, door.b, half + resolution_m, value=True, caps=False
            )
        walls &= ~openings

        # Outside every room is solid, except in a door's opening: a cell whose centre lies
        # on the boundary two rooms share is inside neither polygon, and would otherwise
        # leave a one-cell sliver across a door on a cell-aligned wall.
        occupancy = walls | ((room_index < 0) & ~openings)
        for obj in objects:
            if obj.blocks:
                mask = raster.polygon_mask(obj.footprint)
                row, col = raster.cell_of(obj.x_m, obj.y_m)
                if 0 <= row < rows and 0 <= col < cols:
                    mask[row, col] = True
                occupancy |= mask

        walls.setflags(write=False)
        occupancy.setflags(write=False)
        room_index.setflags(write=False)
        return cls(
            name=name,
            rooms=tuple(rooms),
            doors=tuple(doors),
            objects=tuple(objects),
            start=start,
            resolution_m=resolution_m,
            origin_x_m=origin_x,
            origin_y_m=origin_y,
            walls=walls,
            occupancy=occupancy,
            room_index=room_index,
            wall_height_m=wall_height_m,
            wall_segments=tuple(wall_segments),
        )


@dataclass(frozen=True)
class _Raster:
    origin_x_m: float
    origin_y_m: float
    resolution_m: float
    rows: int
    cols: int

    def cell_of(self, x_m: float, y_m: float) -> tuple[int, int]:
        return (
            math.floor((y_m - self.origin_y_m) / self.resolution_m),
            math.floor((x_m - self.origin_x_m) / self.resolution_m),
        )

    def _window(
        self, x0: float, x1: float, y0: float, y1: float
    ) -> tuple[slice, slice, npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """Slices of the cells whose centres may lie in the box, and their centres."""
        res = self.resolution_m
        c0 = max(0, math.floor((x0 - self.origin_x_m) / res) - 1)
        c1 = min(self.cols, math.ceil((x1 - self.origin_x_m) / res) + 1)
        r0 = max(0, math.floor((y0 - self.origin_y_m) / res) - 1)
        r1 = min(self.rows, math.ceil((y1 - self.origin_y_m) / res) + 1)
        cx = self.origin_x_m + (np.arange(c0, max(c0, c1), dtype=np.float64) + 0.5) * res
        cy = self.origin_y_m + (np.arange(r0, max(r0, r1), dtype=np.float64) + 0.5) * res
        return slice(r0, max(r0, r1)), slice(c0, max(c0, c1)), cx, cy

    def polygon_mask(self, polygon: Polygon) -> BoolGrid:
        """Cells whose centre lies inside ``polygon``."""
        mask = np.zeros((self.rows, self.cols), dtype=bool)
        px = [p[0] for p in polygon]
        py = [p[1] for p in polygon]
        rs, cs, cx, cy = self._window(min(px), max(px), min(py), max(py))
        if cx.size == 0 or cy.size == 0:
            return mask
        gx, gy = np.meshgrid(cx, cy)
        points = np.column_stack([gx.ravel(), gy.ravel()])
        inside = Path(np.asarray(polygon, dtype=float), closed=False).contains_points(points)
        mask[rs, cs] = inside.reshape(gx.shape)
        return mask

    def mark_segment(
        self,
        grid: BoolGrid,
        a: Point,
        b: Point,
        half_width_m: float,
        *,
        value: bool,
        caps: bool = True,
    ) -> None:
        """Set the cells whose centre is within ``half_width_m`` of segment a-b (with
        ``caps=False``, only those whose projection falls on the segment)."""
        rs, cs, cx, cy = self._window(
            min(a[0], b[0]) - half_width_m,
            max(a[0], b[0]) + half_width_m,
            min(a[1], b[1]) - half_width_m,
            max(a[1], b[1]) + half_width_m,
        )
        if cx.size == 0 or cy.size == 0:
            return
        gx, gy = np.meshgrid(cx, cy)
        dx, dy = b[0] - a[0], b[1] - a[1]
        length = math.hypot(dx, dy)
        if length < 1e-12:
            dist = np.hypot(gx - a[0], gy - a[1])
            sel = dist <= half_width_m
        else:
            ux, uy = dx / length, dy / length
            along = (gx - a[0]) * ux + (gy - a[1]) * uy
            perp = np.abs(-(gx - a[0]) * uy + (gy - a[1]) * ux)
            if caps:
                clamped = np.clip(along, 0.0, length)
                dist = np.hypot(gx - (a[0] + clamped * ux), gy - (a[1] + clamped * uy))
                sel = dist <= half_width_m + 1e-9
            else:
                sel = (along >= 0.0) & (along <= length) & (perp <= half_width_m + 1e-9)
        view = grid[rs, cs]
        view[sel] = value


# -- polygon helpers ----------------------------------------------------------------------
def polygon_area(polygon: Sequence[Point]) -> float:
    """Unsigned shoelace area (m²)."""
    n = len(polygon)
    s = 0.0
    for i in range(n):
        x0, y0 = polygon[i]
        x1, y1 = polygon[(i + 1) % n]
        s += x0 * y1 - x1 * y0
    return abs(s) / 2.0


def polygon_centroid(polygon: Sequence[Point]) -> Point:
    """Area centroid of a simple polygon."""
    n = len(polygon)
    a = cx = cy = 0.0
    for i in range(n):
        x0, y0 = polygon[i]
        x1, y1 = polygon[(i + 1) % n]
        cross = x0 * y1 - x1 * y0
        a += cross
        cx += (x0 + x1) * cross
        cy += (y0 + y1) * cross
    if abs(a) < 1e-12:
        return (sum(p[0] for p in polygon) / n, sum(p[1] for p in polygon) / n)
    return (cx / (3.0 * a), cy / (3.0 * a))


def point_in_polygon(x_m: float, y_m: float, polygon: Sequence[Point]) -> bool:
    """Even-odd rule."""
    inside = False
    n = len(polygon)
    for i in range(n):
        x0, y0 = polygon[i]
        x1, y1 = polygon[(i + 1) % n]
        if (y0 > y_m) != (y1 > y_m):
            t = (y_m - y0) / (y1 - y0)
            if x_m < x0 + t * (x1 - x0):
                inside = not inside
    return inside


def rectangle(
    cx_m: float, cy_m: float, width_m: float, depth_m: float, yaw_rad: float = 0.0
) -> Polygon:
    """Corners of a ``width_m`` (local x) by ``depth_m`` (local y) rectangle centred at
    (cx, cy) and rotated by ``yaw_rad`` counter-clockwise."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    hw, hd = width_m / 2.0, depth_m / 2.0
    corners = ((-hw, -hd), (hw, -hd), (hw, hd), (-hw, hd))
    return tuple((cx_m + x * c - y * s, cy_m + x * s + y * c) for x, y in corners)


def box(x0: float, y0: float, x1: float, y1: float) -> Polygon:
    """Axis-aligned rectangle with corners (x0, y0) and (x1, y1)."""
    return ((x0, y0), (x1, y0), (x1, y1), (x0, y1))


_CAMEL = re.compile(r"[A-Z]+(?=[A-Z][a-z])|[A-Z]?[a-z]+|[A-Z]+|\d+")


def category_words(object_type: str) -> str:
    """ProcTHOR objectType to lower-case words: ``"DiningTable" -> "dining table"``,
    ``"TVStand" -> "tv stand"``, ``"GarbageCan" -> "garbage can"``."""
    return " ".join(part.lower() for part in _CAMEL.findall(object_type))


def polygons_overlap_area(a: Iterable[Point], b: Iterable[Point]) -> float:
    """Area (m²) of the intersection of polygon ``a`` with the convex polygon ``b``
    (Sutherland-Hodgman clipping)."""
    clip = list(b)
    if polygon_signed_area(clip) < 0:
        clip.reverse()
    output = list(a)
    for i in range(len(clip)):
        if not output:
            break
        e0, e1 = clip[i], clip[(i + 1) % len(clip)]
        points, output = output, []
        for j in range(len(points)):
            p, q = points[j], points[(j + 1) % len(points)]
            p_in, q_in = _left_of(e0, e1, p), _left_of(e0, e1, q)
            if q_in:
                if not p_in:
                    output.append(_cut(p, q, e0, e1))
                output.append(q)
            elif p_in:
                output.append(_cut(p, q, e0, e1))
    return polygon_area(output) if len(output) >= 3 else 0.0


def _left_of(e0: Point, e1: Point, p: Point) -> bool:
    return (e1[0] - e0[0]) * (p[1] - e0[1]) - (e1[1] - e0[1]) * (p[0] - e0[0]) >= 0.0


def _cut(p: Point, q: Point, e0: Point, e1: Point) -> Point:
    """Intersection of segment p-q with the line e0-e1."""
    dx1, dy1 = q[0] - p[0], q[1] - p[1]
    dx2, dy2 = e1[0] - e0[0], e1[1] - e0[1]
    den = dx1 * dy2 - dy1 * dx2
    if abs(den) < 1e-15:
        return q
    t = ((e0[0] - p[0]) * dy2 - (e0[1] - p[1]) * dx2) / den
    return (p[0] + t * dx1, p[1] + t * dy1)


def polygon_signed_area(polygon: Sequence[Point]) -> float:
    n = len(polygon)
    return (
        sum(
            polygon[i][0] * polygon[(i + 1) % n][1] - polygon[(i + 1) % n][0] * polygon[i][1]
            for i in range(n)
        )
        / 2.0
    )

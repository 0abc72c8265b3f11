"""ProcTHOR house JSON loader (Deitke et al., "ProcTHOR", NeurIPS 2022; the format of the
ProcTHOR-10k houses, schema 1.0.0).

Conventions of the file (Unity, y up): the top-down plane is (x, z); we map it to our
(x, y) = (x, z), which is the ordinary view from above. A yaw ``rotation.y = θ`` (degrees)
turns the local front (+z) to world (sin θ, cos θ), i.e. our heading is ``π/2 - θ``.

- Rooms: ``floorPolygon`` → polygon; ``roomType`` ``LivingRoom`` → ``"living room"``.
- Walls: every non-empty wall is rasterised ``wall_thickness_m`` thick on its centre line;
  walls marked ``empty`` are open connections (modelled as doors of kind ``"opening"``).
- Doors: the hole ``[h0.x, h1.x]`` along ``wall0`` from its first bottom vertex; doors to
  the outside stay closed (the robot stays in the house).
- Objects: category from the id prefix (the AI2-THOR objectType, CamelCase split into
  lower-case words); footprint = bounding box width x depth of the asset rotated by θ
  (sizes from ``data/procthor_asset_sizes.json``); ``position`` is the bounding box centre,
  so its base is ``position.y - height/2``. Children (things resting on a parent) are
  included and never block; top-level objects standing on the floor block.
"""

from __future__ import annotations

import dataclasses
import json
import math
from functools import lru_cache
from importlib import resources
from pathlib import Path
from typing import Any

from common.msgs import Pose2D
from common.world.house import (
    Door,
    House,
    Point,
    Room,
    WallSegment,
    WorldObject,
    category_words,
    point_in_polygon,
)
from common.world.reachability import nearest_robot_free

#: A top-level object blocks the robot and the lidar when its base is this low (m) ...
BLOCKING_BASE_MAX_M = 0.25
#: ... and it is at least this tall (m) (a dog bed or a rug does not block).
BLOCKING_HEIGHT_MIN_M = 0.15
#: The start pose is moved to the nearest spot with this much clearance (m) if needed.
START_CLEARANCE_M = 0.25


@lru_cache(maxsize=1)
def asset_sizes() -> dict[str, tuple[str, tuple[float, float, float]]]:
    """assetId -> (objectType, (width x, height y, depth z) m) of the ProcTHOR assets."""
    text = resources.files("common.world.data").joinpath("procthor_asset_sizes.json").read_text()
    raw = json.loads(text)["assets"]
    return {
        asset_id: (str(entry["objectType"]), tuple(float(v) for v in entry["size_m"]))  # type: ignore[misc]
        for asset_id, entry in raw.items()
    }


@lru_cache(maxsize=1)
def _type_median_sizes() -> dict[str, tuple[float, float, float]]:
    by_type: dict[str, list[tuple[float, float, float]]] = {}
    for object_type, size in asset_sizes().values():
        by_type.setdefault(object_type, []).append(size)
    out = {}
    for object_type, sizes in by_type.items():
        sizes.sort(key=lambda s: s[0] * s[2])
        out[object_type] = sizes[len(sizes) // 2]
    return out


def _size_of(asset_id: str, object_type: str) -> tuple[float, float, float]:
    known = asset_sizes().get(asset_id)
    if known is not None:
        return known[1]
    # An asset not in the database: the median asset of its type, else a 0.5 m cube.
    return _type_median_sizes().get(object_type, (0.5, 0.5, 0.5))


def room_number(room_ref: str) -> int:
    """``"room|7"`` -> 7."""
    return int(room_ref.split("|")[1])


def _xz(v: dict[str, Any]) -> Point:
    return (float(v["x"]), float(v["z"]))


def _wall_bottom(wall: dict[str, Any]) -> tuple[Point, Point]:
    """The bottom edge of a wall polygon, in the order of the polygon's vertices."""
    poly = wall["polygon"]
    y_min = min(float(v["y"]) for v in poly)
    bottom = [v for v in poly if abs(float(v["y"]) - y_min) < 1e-6]
    return _xz(bottom[0]), _xz(bottom[1])


def _position_key(wall_id: str) -> str:
    """``wall|3|x0|z0|x1|z1`` -> ``x0|z0|x1|z1`` (the same for a wall's twins)."""
    return "|".join(wall_id.split("|")[2:])


def footprint_of(
    x_m: float, z_m: float, width_m: float, depth_m: float, rotation_deg: float
) -> tuple[Point, ...]:
    """Corners of the rotated bounding box in the plane (FORMAT.md's rule)."""
    t = math.radians(rotation_deg)
    c, s = math.cos(t), math.sin(t)
    corners = [
        (sx * width_m / 2.0, sz * depth_m / 2.0) for sx, sz in ((-1, -1), (1, -1), (1, 1), (-1, 1))
    ]
    return tuple((x_m + x * c + z * s, z_m - x * s + z * c) for x, z in corners)


def _object_room(object_id: str) -> int | None:
    parts = object_id.split("|")
    try:
        return int(parts[2]) if len(parts) > 2 and parts[1] == "surface" else int(parts[1])
    except (IndexError, ValueError):
        return None


def parse_procthor(
    data: dict[str, Any],
    *,
    name: str = "procthor",
    resolution_m: float = 0.05,
    wall_thickness_m: float = 0.1,
) -> House:
    """A :class:`House` from a parsed ProcTHOR house JSON object."""
    rooms = tuple(
        Room(
            room_id=room_number(r["id"]),
            room_type=category_words(str(r["roomType"])),
            polygon=tuple(_xz(v) for v in r["floorPolygon"]),
        )
        for r in data["rooms"]
    )
    room_ids = {room.room_id for room in rooms}
    walls_by_id = {str(w["id"]): w for w in data["walls"]}
    empty_keys = {_position_key(w["id"]) for w in data["walls"] if w.get("empty")}

    segments: list[WallSegment] = []
    seen: set[str] = set()
    wall_height = 0.0
    for wall in data["walls"]:
        key = _position_key(str(wall["id"]))
        wall_height = max(wall_height, max(float(v["y"]) for v in wall["polygon"]))
        if key in empty_keys or key in seen:
            continue
        seen.add(key)
        a, b = _wall_bottom(wall)
        segments.append(WallSegment(a, b))

    doors: list[Door] = []
    half = wall_thickness_m / 2.0
    for wall in data["walls"]:
        key = _position_key(str(wall["id"]))
        if not wall.get("empty") or key in {d.door_id.split("#")[-1] for d in doors}:
            continue
        # An open connection: the wall's length, less half a wall at each end (corners).
        a, b = _wall_bottom(wall)
        length = math.dist(a, b)
        if length <= 2 * half:
            continue
        ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
        twins = [w for w in data["walls"] if _position_key(str(w["id"])) == key and w.get("empty")]
        pair = sorted(
            {room_number(str(w["roomId"])) for w in twins if str(w["roomId"]).startswith("room|")}
        )
        room_a = pair[0]
        room_b = pair[1] if len(pair) > 1 else _neighbour_room(rooms, a, b, room_a)
        doors.append(
            Door(
                door_id=f"opening|{room_a}|{room_b}#{key}",
                room_a=room_a,
                room_b=room_b,
                a=(a[0] + ux * half, a[1] + uy * half),
                b=(b[0] - ux * half, b[1] - uy * half),
                kind="opening",
            )
        )

    for door in data.get("doors", []):
        wall0 = walls_by_id.get(str(door["wall0"]))
        if wall0 is None:
            continue
        p0, p1 = _wall_bottom(wall0)
        length = math.dist(p0, p1)
        if length < 1e-9:
            continue
        ux, uy = (p1[0] - p0[0]) / length, (p1[1] - p0[1]) / length
        h0, h1 = float(door["holePolygon"][0]["x"]), float(door["holePolygon"][1]["x"])
        r0, r1 = room_number(str(door["room0"])), room_number(str(door["room1"]))
        outside = r0 == r1 or r0 not in room_ids or r1 not in room_ids
        doors.append(
            Door(
                door_id=str(door["id"]),
                room_a=min(r0, r1) if not outside else (r0 if r0 in room_ids else r1),
                room_b=max(r0, r1) if not outside else -1,
                a=(p0[0] + ux * h0, p0[1] + uy * h0),
                b=(p0[0] + ux * h1, p0[1] + uy * h1),
                kind="door",
            )
        )

    objects: list[WorldObject] = []
    for obj in data.get("objects", []):
        objects.append(_object(obj, rooms, top_level=True))
        for child in obj.get("children", []) or []:
            objects.append(_object(child, rooms, top_level=False))

    agent = data.get("metadata", {}).get("agent", {})
    if "position" in agent:
        sx, sy = _xz(agent["position"])
        yaw = math.pi / 2.0 - math.radians(float(agent.get("rotation", {}).get("y", 90.0)))
    else:
        sx, sy = rooms[0].centroid
        yaw = 0.0
    yaw = (yaw + math.pi) % (2 * math.pi) - math.pi
    house = House.build(
        name=name,
        rooms=rooms,
        wall_segments=segments,
        doors=doors,
        objects=objects,
        start=Pose2D(x_m=sx, y_m=sy, yaw_rad=yaw),
        resolution_m=resolution_m,
        wall_thickness_m=wall_thickness_m,
        wall_height_m=wall_height or 2.6,
    )
    # The agent pose of the file is for AI2-THOR's agents; make sure our disc robot fits.
    fx, fy = nearest_robot_free(house, START_CLEARANCE_M, sx, sy)
    if (fx, fy) != (sx, sy):
        house = dataclasses.replace(house, start=Pose2D(x_m=fx, y_m=fy, yaw_rad=yaw))
    return house


def _neighbour_room(rooms: tuple[Room, ...], a: Point, b: Point, room_a: int) -> int:
    """The room on the other side of segment a-b from ``room_a`` (-1 if none)."""
    mx, my = (a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0
    length = math.dist(a, b)
    nx, ny = -(b[1] - a[1]) / length, (b[0] - a[0]) / length
    for sign in (1.0, -1.0):
        px, py = mx + sign * 0.1 * nx, my + sign * 0.1 * ny
        for room in rooms:
            if room.room_id != room_a and point_in_polygon(px, py, room.polygon):
                return room.room_id
    return -1


def _object(obj: dict[str, Any], rooms: tuple[Room, ...], *, top_level: bool) -> WorldObject:
    object_id = str(obj["id"])
    object_type = object_id.split("|")[0]
    asset_id = str(obj.get("assetId", ""))
    width, height, depth = _size_of(asset_id, object_type)
    pos = obj["position"]
    x, z, y = float(pos["x"]), float(pos["z"]), float(pos["y"])
    rotation = float(obj.get("rotation", {}).get("y", 0.0))
    base = max(0.0, y - height / 2.0)
    room_id = _object_room(object_id)
    if room_id is None or room_id not in {r.room_id for r in rooms}:
        room_id = next((r.room_id for r in rooms if point_in_polygon(x, z, r.polygon)), None)
    blocks = top_level and base <= BLOCKING_BASE_MAX_M and height >= BLOCKING_HEIGHT_MIN_M
    return WorldObject(
        instance_id=object_id,
        category=category_words(object_type),
        x_m=x,
        y_m=z,
        footprint=footprint_of(x, z, width, depth, rotation),
        height_m=height,
        blocks=blocks,
        room_id=room_id,
        base_m=base,
        # Local +z (the front) points to world (sin θ, cos θ) in (x, z).
        yaw_rad=math.atan2(math.cos(math.radians(rotation)), math.sin(math.radians(rotation))),
    )


def load_procthor(path: str | Path, resolution_m: float = 0.05) -> House:
    """Load a ProcTHOR house JSON file."""
    p = Path(path)
    data = json.loads(p.read_text(encoding="utf-8"))
    return parse_procthor(data, name=p.stem, resolution_m=resolution_m)

"""Small fixed houses for tests and first runs.

:func:`two_room_house`: an 8 m x 5 m house, a living room (x in [0, 5]) and a kitchen
(x in [5, 8]) joined by a 0.9 m door at the top of the shared wall. The robot starts in
the living room facing +x; the fridge stands in the bottom-right corner of the kitchen, out
of sight from the start (the line of sight through the door only reaches the upper part
of the kitchen).
"""

from __future__ import annotations

import math

from common.msgs import Pose2D
from common.world.house import Door, House, Room, WallSegment, WorldObject, box, rectangle

#: Where the fridge of :func:`two_room_house` stands (m).
TWO_ROOM_FRIDGE_XY_M = (7.55, 0.45)


def _obj(
    instance_id: str,
    category: str,
    cx: float,
    cy: float,
    width: float,
    depth: float,
    height: float,
    room_id: int,
    yaw: float = 0.0,
    blocks: bool = True,
    base: float = 0.0,
    front: float = 0.0,
) -> WorldObject:
    return WorldObject(
        instance_id=instance_id,
        category=category,
        x_m=cx,
        y_m=cy,
        footprint=rectangle(cx, cy, width, depth, yaw),
        height_m=height,
        blocks=blocks,
        room_id=room_id,
        base_m=base,
        yaw_rad=front,
    )


def two_room_house(resolution_m: float = 0.05) -> House:
    """The two-room house of the first end-to-end mission ``F fridge``."""
    living = Room(room_id=1, room_type="living room", polygon=box(0.0, 0.0, 5.0, 5.0))
    kitchen = Room(room_id=2, room_type="kitchen", polygon=box(5.0, 0.0, 8.0, 5.0))
    walls = (
        WallSegment((0.0, 0.0), (8.0, 0.0)),
        WallSegment((8.0, 0.0), (8.0, 5.0)),
        WallSegment((8.0, 5.0), (0.0, 5.0)),
        WallSegment((0.0, 5.0), (0.0, 0.0)),
        WallSegment((5.0, 0.0), (5.0, 5.0)),
    )
    door = Door(door_id="door|1|2", room_a=1, room_b=2, a=(5.0, 3.7), b=(5.0, 4.6))
    fx, fy = TWO_ROOM_FRIDGE_XY_M
    objects = (
        _obj("Sofa|1|0", "sofa", 2.0, 4.45, 2.0, 0.9, 0.85, 1, front=-math.pi / 2),
        _obj("CoffeeTable|1|1", "coffee table", 2.0, 3.2, 1.1, 0.6, 0.45, 1),
        _obj("DiningTable|1|2", "dining table", 3.6, 1.0, 1.2, 0.9, 0.75, 1),
        _obj("TVStand|1|3", "tv stand", 0.3, 2.0, 0.4, 1.4, 0.55, 1),
        _obj("Television|1|4", "television", 0.3, 2.0, 0.15, 1.1, 0.65, 1, blocks=False, base=0.55),
        _obj("Fridge|2|0", "fridge", fx, fy, 0.7, 0.7, 1.8, 2, front=math.pi),
        _obj("CounterTop|2|1", "counter top", 7.65, 2.6, 0.6, 1.8, 0.9, 2, front=math.pi),
        _obj("GarbageCan|2|2", "garbage can", 5.35, 0.35, 0.4, 0.4, 0.6, 2),
    )
    return House.build(
        name="two_room",
        rooms=(living, kitchen),
        wall_segments=walls,
        doors=(door,),
        objects=objects,
        start=Pose2D(x_m=1.5, y_m=1.8, yaw_rad=0.0),
        resolution_m=resolution_m,
    )


def one_room_house(
    width_m: float = 4.0,
    depth_m: float = 4.0,
    objects: tuple[WorldObject, ...] = (),
    start: Pose2D | None = None,
    room_type: str = "living room",
    resolution_m: float = 0.05,
) -> House:
    """A rectangular room [0, width] x [0, depth] with 0.1 m walls centred on its sides
    (their inner faces at 0.05 m and width - 0.05 m); the robot starts at the centre
    facing +x unless ``start`` says otherwise."""
    room = Room(room_id=1, room_type=room_type, polygon=box(0.0, 0.0, width_m, depth_m))
    corners = ((0.0, 0.0), (width_m, 0.0), (width_m, depth_m), (0.0, depth_m))
    walls = tuple(WallSegment(corners[i], corners[(i + 1) % 4]) for i in range(4))
    return House.build(
        name="one_room",
        rooms=(room,),
        wall_segments=walls,
        doors=(),
        objects=objects,
        start=start or Pose2D(x_m=width_m / 2.0, y_m=depth_m / 2.0, yaw_rad=0.0),
        resolution_m=resolution_m,
    )


def box_object(
    instance_id: str,
    category: str,
    x0_m: float,
    y0_m: float,
    x1_m: float,
    y1_m: float,
    height_m: float,
    room_id: int | None = 1,
    blocks: bool = True,
    base_m: float = 0.0,
) -> WorldObject:
    """An axis-aligned box object with footprint [x0, x1] x [y0, y1]."""
    return WorldObject(
        instance_id=instance_id,
        category=category,
        x_m=(x0_m + x1_m) / 2.0,
        y_m=(y0_m + y1_m) / 2.0,
        footprint=box(x0_m, y0_m, x1_m, y1_m),
        height_m=height_m,
        blocks=blocks,
        room_id=room_id,
        base_m=base_m,
    )

"""The scene graph S_k (paper §IV-A) in Foxglove: object prototypes o = (λ, x, c, n, h)
(eq. 4) as cubes coloured by category, opaque as their confidence; rooms of H_k as
labelled discs; and, in simulation, the true objects, so that a user sees what was missed
or misplaced."""

from __future__ import annotations

from collections.abc import Iterable

from foxglove.messages import (
    CubePrimitive,
    LinePrimitive,
    LinePrimitiveLineType,
    SceneEntity,
    SceneUpdate,
    Vector3,
)

from common.msgs import ObjectNode, RoomNode
from common.world.house import WorldObject
from services.viewer.map_view import replace_all
from services.viewer.primitives import (
    confidence_alpha,
    disc,
    label,
    name_colour,
    point,
    pose,
    rgba,
    timestamp,
)
from services.viewer.topics import FRAME_ID

#: Side of an object prototype's cube [m] (a prototype is a point, eq. 4).
OBJECT_SIZE_M = 0.35
#: Radius [m] of a room drawn without a measured extent.
MIN_ROOM_RADIUS_M = 0.5


def object_update(stamp_s: float, objects: Iterable[ObjectNode]) -> SceneUpdate:
    """Each prototype: a cube at (x, y) in its category's colour, alpha from c, labelled
    ``category #id c=… n=…``, and the outline of its estimated footprint when known."""
    entities = []
    for o in objects:
        colour = name_colour(o.category, confidence_alpha(o.confidence))
        footprint = o.footprint_xy_m
        outline = (
            [
                LinePrimitive(
                    type=LinePrimitiveLineType.LineLoop,
                    thickness=2.0,
                    scale_invariant=True,
                    points=[point(float(x), float(y), 0.03) for x, y in footprint],
                    color=name_colour(o.category),
                )
            ]
            if len(footprint) >= 2
            else []
        )
        entities.append(
            SceneEntity(
                timestamp=timestamp(stamp_s),
                frame_id=FRAME_ID,
                id=f"object/{o.object_id}",
                cubes=[
                    CubePrimitive(
                        pose=pose(o.x_m, o.y_m, 0.0, OBJECT_SIZE_M / 2.0),
                        size=Vector3(x=OBJECT_SIZE_M, y=OBJECT_SIZE_M, z=OBJECT_SIZE_M),
                        color=colour,
                    )
                ],
                lines=outline,
                texts=[
                    label(
                        o.x_m,
                        o.y_m,
                        OBJECT_SIZE_M + 0.25,
                        f"{o.category} #{o.object_id} c={o.confidence:.2f} n={o.times_seen}",
                    )
                ],
            )
        )
    return replace_all(stamp_s, entities)


def room_update(stamp_s: float, rooms: Iterable[RoomNode]) -> SceneUpdate:
    """Each room: a translucent disc of its extent in its type's colour, labelled."""
    entities = [
        SceneEntity(
            timestamp=timestamp(stamp_s),
            frame_id=FRAME_ID,
            id=f"room/{r.room_id}",
            cylinders=[
                disc(
                    r.x_m, r.y_m, max(r.extent_m, MIN_ROOM_RADIUS_M), name_colour(r.room_type, 0.12)
                )
            ],
            texts=[
                label(
                    r.x_m,
                    r.y_m,
                    0.1,
                    f"{r.room_type} (room {r.room_id}, {r.n_keyframes} keyframes)",
                    name_colour(r.room_type),
                )
            ],
        )
        for r in rooms
    ]
    return replace_all(stamp_s, entities)


def truth_update(stamp_s: float, objects: Iterable[WorldObject]) -> SceneUpdate:
    """Each true object: its footprint outline in green and its category (ground truth of
    the simulated house)."""
    green = rgba(0.2, 0.9, 0.3, 0.9)
    entities = []
    for o in objects:
        ring = [point(float(x), float(y), 0.02) for x, y in o.footprint]
        entities.append(
            SceneEntity(
                timestamp=timestamp(stamp_s),
                frame_id=FRAME_ID,
                id=f"truth/{o.instance_id}",
                lines=[
                    LinePrimitive(
                        type=LinePrimitiveLineType.LineLoop,
                        thickness=2.0,
                        scale_invariant=True,
                        points=ring,
                        color=green,
                    )
                ],
                texts=[label(o.x_m, o.y_m, 0.15, f"true {o.category}", green)],
            )
        )
    return replace_all(stamp_s, entities)

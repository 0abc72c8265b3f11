"""The plan π_k (paper eq. 10) in Foxglove: every waypoint of W_g, W_s and W_m (paper
§IV-C) as a sphere coloured by kind, labelled with its value v(w) (eqs. 5-8) and greedy
cost; the next one (executed now) larger and ringed; a line through them in the greedy
order. The semantic waypoints (clusters of objects and rooms) also as discs of the
clustering radius."""

from __future__ import annotations

from collections.abc import Sequence

from foxglove.messages import (
    LinePrimitive,
    LinePrimitiveLineType,
    SceneEntity,
    SceneUpdate,
    SpherePrimitive,
    Vector3,
)

from common.msgs import PlanWaypoint, Pose2D
from services.viewer.map_view import replace_all
from services.viewer.primitives import disc, label, point, pose, rgba, timestamp
from services.viewer.topics import FRAME_ID

#: Colour of each kind of waypoint (r, g, b).
KIND_COLOURS: dict[str, tuple[float, float, float]] = {
    "frontier": (0.1, 0.85, 0.95),
    "semantic_object": (0.95, 0.6, 0.1),
    "semantic_room": (0.7, 0.4, 0.95),
    "mission": (0.2, 0.95, 0.3),
    "look": (0.95, 0.95, 0.3),
}
SEMANTIC_KINDS = ("semantic_object", "semantic_room")


def _colour(kind: str, alpha: float = 0.9) -> tuple[float, float, float, float]:
    r, g, b = KIND_COLOURS.get(kind, (0.8, 0.8, 0.8))
    return (r, g, b, alpha)


def waypoint_text(rank: int, w: PlanWaypoint) -> str:
    """``rank. kind label v=value c=cost`` (the label only when there is one)."""
    name = f"{w.kind} {w.label}" if w.label else w.kind
    return f"{rank}. {name} v={w.value:.2f} c={w.cost:.1f}"


def plan_update(
    stamp_s: float, waypoints: Sequence[PlanWaypoint], robot: Pose2D | None
) -> SceneUpdate:
    """The ordered waypoints; the first is the chosen one."""
    entities = []
    for i, w in enumerate(waypoints):
        chosen = i == 0
        size = 0.45 if chosen else 0.22
        r, g, b, a = _colour(w.kind, 1.0 if chosen else 0.75)
        spheres = [
            SpherePrimitive(
                pose=pose(w.x_m, w.y_m, 0.0, size / 2.0),
                size=Vector3(x=size, y=size, z=size),
                color=rgba(r, g, b, a),
            )
        ]
        cylinders = [disc(w.x_m, w.y_m, 0.4, rgba(1.0, 1.0, 0.2, 0.6))] if chosen else []
        text = waypoint_text(i + 1, w) + ("  <- next" if chosen else "")
        entities.append(
            SceneEntity(
                timestamp=timestamp(stamp_s),
                frame_id=FRAME_ID,
                id=f"waypoint/{i}",
                spheres=spheres,
                cylinders=cylinders,
                texts=[label(w.x_m, w.y_m, size + 0.3, text, rgba(r, g, b, 1.0))],
            )
        )
    if waypoints:
        start = [point(robot.x_m, robot.y_m, 0.05)] if robot is not None else []
        entities.append(
            SceneEntity(
                timestamp=timestamp(stamp_s),
                frame_id=FRAME_ID,
                id="order",
                lines=[
                    LinePrimitive(
                        type=LinePrimitiveLineType.LineStrip,
                        thickness=1.5,
                        scale_invariant=True,
                        points=start + [point(w.x_m, w.y_m, 0.05) for w in waypoints],
                        color=rgba(1.0, 1.0, 0.4, 0.5),
                    )
                ],
            )
        )
    return replace_all(stamp_s, entities)


def cluster_update(
    stamp_s: float, waypoints: Sequence[PlanWaypoint], radius_m: float
) -> SceneUpdate:
    """The semantic waypoints W_s of the plan (cluster centroids, eq. 5, and rooms) as
    discs of the clustering radius, labelled with their value."""
    entities = []
    for i, w in enumerate(x for x in waypoints if x.kind in SEMANTIC_KINDS):
        r, g, b, _ = _colour(w.kind)
        entities.append(
            SceneEntity(
                timestamp=timestamp(stamp_s),
                frame_id=FRAME_ID,
                id=f"cluster/{i}",
                cylinders=[disc(w.x_m, w.y_m, radius_m, rgba(r, g, b, 0.15))],
                texts=[
                    label(w.x_m, w.y_m, 0.05, f"{w.label or w.kind} v={w.value:.2f}", rgba(r, g, b))
                ],
            )
        )
    return replace_all(stamp_s, entities)

"""The Foxglove channels of the view (one place for their topics and schemas).

Every channel is in the ``map`` frame (the robot's map frame, ARCHITECTURE.md §1), z up,
metres. Topics start with ``/`` so that they never collide with a bus key, which is how
the raw bus messages of a recording are named (:mod:`services.sim_bridge.recording`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Literal

FRAME_ID = "map"

SchemaName = Literal[
    "foxglove.Grid",
    "foxglove.SceneUpdate",
    "foxglove.PoseInFrame",
    "foxglove.PosesInFrame",
    "foxglove.LaserScan",
    "foxglove.CompressedImage",
    "foxglove.ImageAnnotations",
    "foxglove.Log",
    "json",
]


@dataclass(frozen=True)
class Topic:
    """A channel: its topic, its Foxglove schema (or ``json`` with :data:`MISSION_SCHEMA`),
    and what it shows."""

    name: str
    schema: SchemaName
    shows: str


GRID = Topic("/map/grid", "foxglove.Grid", "occupancy grid M_k: -1 unknown, 0 free, 100 occupied")
INFLATED = Topic("/map/inflated", "foxglove.Grid", "cells within the robot radius of a wall (1)")
FRONTIERS = Topic("/map/frontiers", "foxglove.SceneUpdate", "frontier clusters and waypoints")
FORBIDDEN = Topic("/map/forbidden", "foxglove.SceneUpdate", "discs around objects to avoid")
POSE = Topic("/robot/pose", "foxglove.PoseInFrame", "the robot's pose")
TRAJECTORY = Topic("/robot/trajectory", "foxglove.PosesInFrame", "every pose since the start")
PATH = Topic("/robot/path", "foxglove.PosesInFrame", "the path of the current navigation goal")
SCAN = Topic("/robot/scan", "foxglove.LaserScan", "the lidar scan, from the robot's pose")
IMAGE = Topic("/camera/image", "foxglove.CompressedImage", "the camera frame")
DETECTIONS = Topic("/camera/detections", "foxglove.ImageAnnotations", "the VLM's boxes")
OBJECTS = Topic("/scene/objects", "foxglove.SceneUpdate", "object prototypes (paper eq. 4)")
ROOMS = Topic("/scene/rooms", "foxglove.SceneUpdate", "the room layer H_k")
CLUSTERS = Topic("/scene/clusters", "foxglove.SceneUpdate", "semantic waypoints W_s of the plan")
PLAN = Topic("/planner/waypoints", "foxglove.SceneUpdate", "the plan π_k, next waypoint bold")
MISSION = Topic("/mission/state", "json", "formula, DFA state, atoms, dwell, verdict")
MISSION_LOG = Topic("/mission/log", "foxglove.Log", "one line per DFA transition or verdict")
TRUTH = Topic("/truth/objects", "foxglove.SceneUpdate", "the true objects (simulation only)")

TOPICS: tuple[Topic, ...] = (
    GRID,
    INFLATED,
    FRONTIERS,
    FORBIDDEN,
    POSE,
    TRAJECTORY,
    PATH,
    SCAN,
    IMAGE,
    DETECTIONS,
    OBJECTS,
    ROOMS,
    CLUSTERS,
    PLAN,
    MISSION,
    MISSION_LOG,
    TRUTH,
)

#: JSON Schema of the ``/mission/state`` messages.
MISSION_SCHEMA: dict[str, Any] = {
    "title": "coexplore.MissionView",
    "type": "object",
    "properties": {
        "stamp_s": {"type": "number", "description": "time of the mission state [s]"},
        "mission_name": {"type": "string"},
        "formula": {"type": "string", "description": "the LTLf formula (empty if unknown)"},
        "atoms": {
            "type": "object",
            "description": "atom -> {object, dwell_s}: the proposition's category and τ [s]",
            "additionalProperties": {
                "type": "object",
                "properties": {
                    "object": {"type": "string"},
                    "dwell_s": {"type": "number"},
                },
                "required": ["object", "dwell_s"],
            },
        },
        "dfa_state": {"type": "integer"},
        "n_states": {"type": "integer"},
        "accepting": {"type": "array", "items": {"type": "integer"}},
        "status": {"enum": ["running", "accepted", "violated", "infeasible"]},
        "reason": {"type": "string", "description": "why the status is final"},
        "true_atoms": {"type": "array", "items": {"type": "string"}},
        "dwell_progress_s": {"type": "object", "additionalProperties": {"type": "number"}},
        "credits": {
            "type": "array",
            "description": "per atom in range: the object, its existence belief, credited",
            "items": {
                "type": "object",
                "properties": {
                    "atom": {"type": "string"},
                    "object_id": {"type": "integer"},
                    "belief": {"type": "number"},
                    "credited": {"type": "boolean"},
                },
                "required": ["atom", "object_id", "belief", "credited"],
            },
        },
        "transitions": {"type": "integer", "description": "DFA transitions so far"},
    },
    "required": [
        "stamp_s",
        "mission_name",
        "formula",
        "atoms",
        "dfa_state",
        "n_states",
        "accepting",
        "status",
        "reason",
        "true_atoms",
        "dwell_progress_s",
        "credits",
        "transitions",
    ],
    "additionalProperties": False,
}

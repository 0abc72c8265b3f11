"""Every key expression on the bus, as functions of the robot id (ARCHITECTURE.md §3).

Keys are ``coexplore/<robot>/<topic>``. No other module spells a key.
"""

from __future__ import annotations

ROOT = "coexplore"


def _key(robot_id: str, topic: str) -> str:
    if not robot_id or "/" in robot_id or any(c in robot_id for c in "*$?#"):
        raise ValueError(f"invalid robot id {robot_id!r}")
    return f"{ROOT}/{robot_id}/{topic}"


def pose(robot_id: str) -> str:
    return _key(robot_id, "sensors/pose")


def scan(robot_id: str) -> str:
    return _key(robot_id, "sensors/scan")


def camera(robot_id: str) -> str:
    return _key(robot_id, "sensors/camera")


def grid(robot_id: str) -> str:
    return _key(robot_id, "map/grid")


def frontiers(robot_id: str) -> str:
    return _key(robot_id, "map/frontiers")


def map_snapshot(robot_id: str) -> str:
    return _key(robot_id, "map/snapshot")


def scene_graph(robot_id: str) -> str:
    return _key(robot_id, "scene/graph")


def scene_snapshot(robot_id: str) -> str:
    return _key(robot_id, "scene/snapshot")


def detections(robot_id: str) -> str:
    return _key(robot_id, "perception/detections")


def mission_dfa(robot_id: str) -> str:
    return _key(robot_id, "mission/dfa")


def mission_state(robot_id: str) -> str:
    return _key(robot_id, "mission/state")


def mission_set(robot_id: str) -> str:
    return _key(robot_id, "mission/set")


def plan(robot_id: str) -> str:
    return _key(robot_id, "planner/plan")


def nav_goal(robot_id: str) -> str:
    return _key(robot_id, "nav/goal")


def clock(robot_id: str) -> str:
    return _key(robot_id, "sim/clock")


def episode(robot_id: str) -> str:
    return _key(robot_id, "sim/episode")


def watermark(robot_id: str, service: str) -> str:
    return _key(robot_id, f"{service}/watermark")


def all_watermarks(robot_id: str) -> str:
    return _key(robot_id, "*/watermark")


def health(robot_id: str, service: str) -> str:
    return _key(robot_id, f"{service}/health")


def liveliness(robot_id: str, service: str) -> str:
    return _key(robot_id, f"alive/{service}")


def all_liveliness(robot_id: str) -> str:
    return _key(robot_id, "alive/*")


def everything(robot_id: str) -> str:
    return _key(robot_id, "**")


def bench_ping() -> str:
    """The ping-pong benchmark's keys (``coexplore bench bus``), outside any robot."""
    return f"{ROOT}/bench/ping"


def bench_pong() -> str:
    return f"{ROOT}/bench/pong"

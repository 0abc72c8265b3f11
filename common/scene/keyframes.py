"""Keyframe selection (paper §IV-A, §V "Semantic layers").

A camera frame becomes a keyframe when the robot has moved ``keyframe_translation_m``
(0.15 m) or turned ``keyframe_rotation_deg`` (10°) since the last keyframe, and at least
``keyframe_min_period_s`` (0.3 s) has passed; frames from (nearly) the same viewpoint are
redundant and dropped, which bounds the VLM load to what adds information.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from common.scene.params import PerceptionParams


@dataclass(frozen=True)
class Viewpoint:
    """Where and when a frame was taken: map-frame pose of the robot (m, rad), stamp (s)."""

    x_m: float
    y_m: float
    yaw_rad: float
    stamp_s: float


def angle_diff_rad(a_rad: float, b_rad: float) -> float:
    """``a - b`` wrapped to [-pi, pi)."""
    return (a_rad - b_rad + math.pi) % (2.0 * math.pi) - math.pi


def is_keyframe(last: Viewpoint | None, current: Viewpoint, params: PerceptionParams) -> bool:
    """Whether ``current`` is a keyframe given the ``last`` keyframe (``None``: none yet)."""
    if last is None:
        return True
    if current.stamp_s - last.stamp_s < params.keyframe_min_period_s - 1e-9:
        return False
    moved_m = math.hypot(current.x_m - last.x_m, current.y_m - last.y_m)
    turned_deg = abs(math.degrees(angle_diff_rad(current.yaw_rad, last.yaw_rad)))
    return (
        moved_m >= params.keyframe_translation_m - 1e-9
        or turned_deg >= params.keyframe_rotation_deg - 1e-9
    )

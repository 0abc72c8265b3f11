"""Keyframes every 0.15 m or 10°, at most every 0.3 s."""

from __future__ import annotations

import math

import pytest

from common.scene.keyframes import Viewpoint, angle_diff_rad, is_keyframe
from common.scene.params import PerceptionParams

P = PerceptionParams()


def test_first_frame_is_a_keyframe() -> None:
    assert is_keyframe(None, Viewpoint(0, 0, 0, 0), P)


def test_translation_rotation_and_period() -> None:
    last = Viewpoint(0.0, 0.0, 0.0, 10.0)
    assert not is_keyframe(last, Viewpoint(0.1, 0.0, 0.0, 11.0), P)  # moved too little
    assert is_keyframe(last, Viewpoint(0.15, 0.0, 0.0, 11.0), P)
    assert is_keyframe(last, Viewpoint(0.0, 0.0, math.radians(10), 11.0), P)
    assert not is_keyframe(last, Viewpoint(0.0, 0.0, math.radians(9), 11.0), P)
    # enough motion, too soon
    assert not is_keyframe(last, Viewpoint(1.0, 0.0, 0.0, 10.2), P)
    assert is_keyframe(last, Viewpoint(1.0, 0.0, 0.0, 10.3), P)


def test_rotation_wraps() -> None:
    last = Viewpoint(0.0, 0.0, math.radians(179), 0.0)
    assert not is_keyframe(last, Viewpoint(0.0, 0.0, math.radians(-176), 1.0), P)
    assert angle_diff_rad(math.radians(-176), math.radians(179)) == pytest.approx(math.radians(5))

"""The scene-graph builder: threshold, projection, fusion, rooms, labels, message."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.msgs import CameraIntrinsics, Header, Pose2D
from common.scene.detections import FrameAnalysis, ImageDetection
from common.scene.params import PerceptionParams
from common.scene.scene_graph import SceneGraphBuilder

FX = 160.0 / math.tan(math.radians(79.0) / 2.0)
K = CameraIntrinsics(width_px=320, height_px=240, fx_px=FX, fy_px=FX, cx_px=160.0, cy_px=120.0)
HEADER = Header(robot_id="r", stamp_s=0.0, seq=0)
VOCAB = ["sofa", "fridge", "television", "chair"]


def _depth(z: float) -> np.ndarray:
    return np.full((240, 320), z, dtype=np.float32)


def _centre_box() -> tuple[float, float, float, float]:
    return (140.0, 80.0, 180.0, 200.0)


def test_threshold_projection_and_fusion() -> None:
    builder = SceneGraphBuilder(PerceptionParams(), VOCAB)
    pose = Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    analysis = FrameAnalysis(
        "living room",
        (
            ImageDetection("couch", _centre_box(), 0.9),
            ImageDetection("TV", _centre_box(), 0.6),  # below 0.65: dropped
        ),
    )
    outcome = builder.add_keyframe(pose, analysis, _depth(2.0), K)
    assert (outcome.fused, outcome.low_confidence) == (1, 1)
    (sofa,) = builder.prototypes
    assert sofa.category == "sofa"
    assert (sofa.x_m, sofa.y_m) == pytest.approx((2.0, 0.0))
    # seen again from 0.5 m further on: one prototype, averaged, seen twice
    pose2 = Pose2D(x_m=0.5, y_m=0.0, yaw_rad=0.0)
    builder.add_keyframe(
        pose2,
        FrameAnalysis("living room", (ImageDetection("sofa", _centre_box(), 0.7),)),
        _depth(1.7),
        K,
    )
    (sofa,) = builder.prototypes
    assert sofa.times_seen == 2
    assert sofa.x_m == pytest.approx((2.0 + 2.2) / 2)
    assert sofa.confidence == 0.9


def test_no_depth_no_prototype() -> None:
    builder = SceneGraphBuilder(PerceptionParams(), VOCAB)
    analysis = FrameAnalysis("kitchen", (ImageDetection("fridge", _centre_box(), 0.9),))
    outcome = builder.add_keyframe(
        Pose2D(x_m=0, y_m=0, yaw_rad=0), analysis, np.full((240, 320), np.inf, dtype=np.float32), K
    )
    assert outcome.no_depth == 1 and builder.prototypes == ()


def test_rooms_and_object_membership() -> None:
    builder = SceneGraphBuilder(PerceptionParams(), VOCAB)
    for i in range(4):
        pose = Pose2D(x_m=0.2 * i, y_m=0.0, yaw_rad=0.0)
        dets = (ImageDetection("fridge", _centre_box(), 0.9),) if i == 0 else ()
        builder.add_keyframe(pose, FrameAnalysis("Kitchen", dets), _depth(1.0), K)
    # one confused keyframe: not a room of its own
    builder.add_keyframe(
        Pose2D(x_m=0.8, y_m=0.0, yaw_rad=0.0), FrameAnalysis("bathroom", ()), _depth(1.0), K
    )
    graph = builder.to_message(HEADER)
    assert [r.room_type for r in graph.rooms] == ["kitchen"]
    assert graph.rooms[0].n_keyframes == 4
    (fridge,) = graph.objects
    assert fridge.room_id == graph.rooms[0].room_id


def test_related_categories_are_canonical() -> None:
    builder = SceneGraphBuilder(PerceptionParams(), ["fridge", "microwave", "counter top"])
    rev = builder.revision
    builder.set_related(
        "fridge", ["Kitchen", "microwave oven", "kitchen counter", "kitchen", "stove"]
    )
    assert builder.related["fridge"] == ("kitchen", "microwave", "counter top", "stove")
    assert builder.revision == rev + 1
    builder.set_related("fridge", ["kitchen", "microwave", "counter top", "stove"])
    assert builder.revision == rev + 1  # unchanged
    graph = builder.to_message(HEADER)
    assert graph.related == {"fridge": ("kitchen", "microwave", "counter top", "stove")}


def test_paper_room_rule_keeps_single_keyframe_rooms() -> None:
    builder = SceneGraphBuilder(PerceptionParams(min_room_keyframes=1, min_room_share=0.0))
    builder.add_keyframe(
        Pose2D(x_m=0, y_m=0, yaw_rad=0), FrameAnalysis("bathroom", ()), _depth(1.0), K
    )
    assert len(builder.to_message(HEADER).rooms) == 1
    builder.add_keyframe(
        Pose2D(x_m=0, y_m=0, yaw_rad=0), FrameAnalysis("unknown", ()), _depth(1.0), K
    )
    assert len(builder.rooms) == 1

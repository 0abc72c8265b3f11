"""The scene-graph builder: threshold, projection, fusion, rooms, labels, message."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.msgs import CameraIntrinsics, Header, ObjectNode, Pose2D
from common.scene.detections import FrameAnalysis, ImageDetection
from common.scene.fusion import Prototype, with_size_disc
from common.scene.params import PerceptionParams
from common.scene.scene_graph import SceneGraphBuilder
from common.scene.sizes import typical_sizes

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


def _sofa_behind_an_undetected_chair(params: PerceptionParams) -> SceneGraphBuilder:
    """A chair 2.0 m ahead on the right (columns 200..260) detected in two keyframes, then
    a sofa 2.3 m ahead whose box (columns 100..260) also holds the chair, which the
    detector missed in that frame (its columns are within the depth tolerance)."""
    builder = SceneGraphBuilder(params, VOCAB)
    pose = Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    chair_box = (200.0, 120.0, 260.0, 220.0)
    depth = np.full((240, 320), 6.0, dtype=np.float32)
    depth[120:220, 200:260] = 2.0
    for _ in range(2):
        builder.add_keyframe(
            pose, FrameAnalysis("living room", (ImageDetection("chair", chair_box, 0.9),)), depth, K
        )
    depth[80:220, 100:200] = 2.3
    sofa_box = (100.0, 80.0, 260.0, 220.0)
    builder.add_keyframe(
        pose, FrameAnalysis("living room", (ImageDetection("sofa", sofa_box, 0.9),)), depth, K
    )
    return builder


def test_a_mapped_object_missed_in_a_frame_does_not_widen_another_footprint() -> None:
    chair_side_y = -2.0 * (200.0 - K.cx_px) / K.fx_px  # the chair's nearest column [m]
    on = _sofa_behind_an_undetected_chair(PerceptionParams())
    off = _sofa_behind_an_undetected_chair(PerceptionParams(footprint_mapped_occluders=False))
    for builder in (on, off):
        assert [p.category for p in builder.prototypes] == ["chair", "sofa"]
    (sofa_off,) = [p for p in off.prototypes if p.category == "sofa"]
    (sofa_on,) = [p for p in on.prototypes if p.category == "sofa"]
    assert min(y for _, y in sofa_off.footprint) < chair_side_y - 0.1  # over the chair
    assert min(y for _, y in sofa_on.footprint) > chair_side_y - 0.1  # the sofa's face
    assert all(x == pytest.approx(2.3, abs=0.05) for x, _ in sofa_on.footprint)


def _two_fridges_2m_apart(params: PerceptionParams) -> SceneGraphBuilder:
    """A fridge 2 m ahead seen twice, then, from 2 m to its left, another fridge 2 m
    ahead of that pose: eq. 4 (2.5 m) makes them one prototype."""
    builder = SceneGraphBuilder(params, VOCAB)
    for y in (0.0, 0.0, 2.0):
        builder.add_keyframe(
            Pose2D(x_m=0.0, y_m=y, yaw_rad=0.0),
            FrameAnalysis("kitchen", (ImageDetection("fridge", _centre_box(), 0.9),)),
            _depth(2.0),
            K,
        )
    return builder


def test_the_other_instance_in_a_prototype_travels_on_the_wire() -> None:
    (fridge,) = _two_fridges_2m_apart(PerceptionParams()).to_message(HEADER).objects
    assert fridge.times_seen == 3
    assert all(abs(y) < 0.3 for _, y in fridge.footprint_xy_m)  # the first fridge's face
    (other,) = fridge.other_footprints_xy_m
    assert all(abs(y - 2.0) < 0.3 and x == pytest.approx(2.0, abs=0.05) for x, y in other)
    off = _two_fridges_2m_apart(PerceptionParams(footprint_other_groups=False))
    (fridge_off,) = off.to_message(HEADER).objects
    assert fridge_off.other_footprints_xy_m == ()
    assert fridge_off.footprint_xy_m == fridge.footprint_xy_m


def test_the_size_disc_option_grows_the_forbidden_shape_and_the_message_carries_it() -> None:
    def sofa(params: PerceptionParams) -> tuple[Prototype, ObjectNode]:
        builder = SceneGraphBuilder(params, VOCAB)
        pose = Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0)
        analysis = FrameAnalysis("living room", (ImageDetection("sofa", _centre_box(), 0.9),))
        builder.add_keyframe(pose, analysis, _depth(2.0), K)
        (node,) = builder.to_message(HEADER).objects
        return builder.prototypes[0], node

    proto, node = sofa(PerceptionParams())
    _, sized = sofa(PerceptionParams(footprint_size_disc=True))
    assert sized.footprint_xy_m == node.footprint_xy_m  # what the monitor measures
    size = typical_sizes()["sofa"]
    want = with_size_disc(proto.behind or proto.footprint, proto.x_m, proto.y_m, size)
    assert sized.behind_xy_m == want != node.behind_xy_m
    assert node.seen_from_xy_m == ((0.0, 0.0),)  # where the camera stood

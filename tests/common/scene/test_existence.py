"""The existence belief: hits, misses seen through the depth image, retirement."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.msgs import CameraIntrinsics, Header, Pose2D
from common.scene import existence
from common.scene.detections import FrameAnalysis, ImageDetection
from common.scene.params import PerceptionParams, VerificationParams
from common.scene.scene_graph import SceneGraphBuilder

FX = 160.0 / math.tan(math.radians(79.0) / 2.0)
K = CameraIntrinsics(width_px=320, height_px=240, fx_px=FX, fy_px=FX, cx_px=160.0, cy_px=120.0)
V = VerificationParams()
VOCAB = ["fridge", "sofa", "chair"]
BOX = (140.0, 60.0, 180.0, 200.0)
NOTHING = FrameAnalysis("kitchen", ())


def _depth(z: float) -> np.ndarray:
    return np.full((240, 320), z, dtype=np.float32)


def _fridge_seen(builder: SceneGraphBuilder, z: float, conf: float = 0.9) -> None:
    """A fridge detected straight ahead of a robot at the origin, at z-depth ``z``."""
    analysis = FrameAnalysis("kitchen", (ImageDetection("fridge", BOX, conf),))
    builder.add_keyframe(Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0), analysis, _depth(z), K)


def test_seen_depth_in_view_behind_occluded_and_far() -> None:
    ahead = Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    clear = _depth(5.0)
    assert existence.seen_depth_m(2.0, 0.0, ahead, clear, K, 0.9, V) == pytest.approx(2.0)
    # the depth image ends at the wall 2 m away: a point 2.2 m away is on that wall
    assert existence.seen_depth_m(2.2, 0.0, ahead, _depth(2.0), K, 0.9, V) == pytest.approx(2.2)
    # behind the robot, beside the field of view, beyond the range: not seen
    assert existence.seen_depth_m(-2.0, 0.0, ahead, clear, K, 0.9, V) is None
    assert existence.seen_depth_m(0.5, 2.0, ahead, clear, K, 0.9, V) is None
    assert existence.seen_depth_m(4.5, 0.0, ahead, clear, K, 0.9, V) is None
    # something 1 m in front of it hides it
    assert existence.seen_depth_m(2.0, 0.0, ahead, _depth(1.0), K, 0.9, V) is None
    # no depth at all (inf: nothing within range) is a clear view
    far = np.full((240, 320), np.inf, dtype=np.float32)
    assert existence.seen_depth_m(3.0, 0.0, ahead, far, K, 0.9, V) == pytest.approx(3.0)


def test_a_miss_counts_most_where_the_object_is_whole_in_view() -> None:
    at = existence.miss_log_odds
    assert at(1.5, V) < at(3.5, V) < 0.0
    assert at(1.5, V) == pytest.approx(math.log(1 - V.p_detect_near))
    # nearer, only part of it is in the image: a weaker miss, none below view_min_m
    assert at(1.5, V) < at(1.25, V) < 0.0
    assert at(0.8, V) == 0.0


def test_a_hallucination_seen_once_is_retired_after_looking_at_its_spot() -> None:
    builder = SceneGraphBuilder(PerceptionParams(), VOCAB, V)
    _fridge_seen(builder, 2.0)
    (fridge,) = builder.prototypes
    assert builder.belief(fridge) == pytest.approx(V.first_belief)
    # looks from 1.5 m, each a full-strength miss, until below the floor
    expected = (
        math.floor(
            (existence.logit(V.first_belief) - existence.logit(V.retire_below))
            / -existence.miss_log_odds(1.5, V)
        )
        + 1
    )
    looks = 0
    while not builder.prototypes[0].retired:
        looks += 1
        assert looks <= 10, "never retired"
        outcome = builder.add_keyframe(
            Pose2D(x_m=0.5, y_m=0.0, yaw_rad=0.0), NOTHING, _depth(4.0), K
        )
        assert outcome.missed == 1
    assert looks == expected == 4
    (fridge,) = builder.prototypes
    assert fridge.misses == 4
    msg = builder.to_message(Header(robot_id="r", stamp_s=0.0, seq=0))
    assert msg.objects[0].retired and msg.objects[0].existence < V.retire_below
    # a retired prototype takes no more detections: a new one starts there
    _fridge_seen(builder, 2.0)
    assert len(builder.prototypes) == 2 and not builder.prototypes[1].retired


def test_a_real_fridge_seen_once_is_confirmed_on_arrival() -> None:
    builder = SceneGraphBuilder(PerceptionParams(), VOCAB, V)
    _fridge_seen(builder, 3.0)
    assert builder.belief(builder.prototypes[0]) < V.confirm_at
    _fridge_seen(builder, 3.0, conf=0.8)  # seen again from close by
    (fridge,) = builder.prototypes
    assert builder.belief(fridge) >= V.confirm_at


def test_no_evidence_when_occluded_out_of_view_or_named_below_threshold() -> None:
    builder = SceneGraphBuilder(PerceptionParams(), VOCAB, V)
    _fridge_seen(builder, 2.0)
    start = builder.prototypes[0].log_odds
    pose = Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    builder.add_keyframe(pose, NOTHING, _depth(1.0), K)  # a nearer surface hides it
    builder.add_keyframe(Pose2D(x_m=0.0, y_m=0.0, yaw_rad=math.pi), NOTHING, _depth(4.0), K)
    low = FrameAnalysis("kitchen", (ImageDetection("fridge", BOX, 0.3),))
    builder.add_keyframe(pose, low, _depth(2.0), K)  # named, below the threshold
    (fridge,) = builder.prototypes
    assert fridge.log_odds == start and fridge.misses == 0


def test_without_verification_the_graph_is_the_papers() -> None:
    builder = SceneGraphBuilder(PerceptionParams(), VOCAB)
    _fridge_seen(builder, 2.0)
    for _ in range(5):
        builder.add_keyframe(Pose2D(x_m=0.5, y_m=0.0, yaw_rad=0.0), NOTHING, _depth(4.0), K)
    (fridge,) = builder.prototypes
    assert not fridge.retired and builder.belief(fridge) == 1.0
    msg = builder.to_message(Header(robot_id="r", stamp_s=0.0, seq=0))
    assert msg.objects[0].existence == 1.0


def test_retirement_can_be_switched_off() -> None:
    builder = SceneGraphBuilder(PerceptionParams(), VOCAB, V.model_copy(update={"retire": False}))
    _fridge_seen(builder, 2.0)
    for _ in range(6):
        builder.add_keyframe(Pose2D(x_m=0.5, y_m=0.0, yaw_rad=0.0), NOTHING, _depth(4.0), K)
    (fridge,) = builder.prototypes
    assert not fridge.retired and builder.belief(fridge) < V.retire_below


def _lamp_seen(builder: SceneGraphBuilder, label: str, z: float) -> None:
    """A lamp straight ahead of a robot at the origin at z-depth ``z``, named ``label``."""
    analysis = FrameAnalysis("bedroom", (ImageDetection(label, BOX, 0.9),))
    builder.add_keyframe(Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0), analysis, _depth(z), K)


def test_a_lookalike_name_at_the_spot_counts_against_the_other_category() -> None:
    """A desk lamp seen many times is named "floor lamp" twice (a look-alike the detector
    confuses): the floor lamp is confirmed by the second name, and then doubted as the
    robot dwells 0.6 m from the spot and the detector calls it a desk lamp again, nearer
    than an ordinary miss counts. Without the rule it stays confirmed."""
    vocab = ["desk lamp", "floor lamp"]
    for radius, doubted in ((0.5, True), (0.0, False)):
        builder = SceneGraphBuilder(
            PerceptionParams(), vocab, V.model_copy(update={"lookalike_radius_m": radius})
        )
        for _ in range(6):
            _lamp_seen(builder, "desk lamp", 2.0)
        _lamp_seen(builder, "floor lamp", 2.0)
        _lamp_seen(builder, "floor lamp", 2.0)
        (floor,) = [p for p in builder.prototypes if p.category == "floor lamp"]
        assert builder.belief(floor) >= V.confirm_at
        for _ in range(2):
            _lamp_seen(builder, "desk lamp", 0.6)
        (floor,) = [p for p in builder.prototypes if p.category == "floor lamp"]
        (desk,) = [p for p in builder.prototypes if p.category == "desk lamp"]
        assert (builder.belief(floor) < V.confirm_at) is doubted
        assert builder.belief(desk) >= V.confirm_at


def test_a_lookalike_elsewhere_or_another_category_is_no_evidence() -> None:
    """A desk lamp 1 m away from the floor lamp, or a chair at its spot, says nothing."""
    assert existence.named_as_lookalike("floor lamp", 2.0, 0.0, [("desk lamp", 2.3, 0.2)], 0.5)
    assert not existence.named_as_lookalike("floor lamp", 2.0, 0.0, [("desk lamp", 3.0, 0.0)], 0.5)
    assert not existence.named_as_lookalike("floor lamp", 2.0, 0.0, [("chair", 2.0, 0.0)], 0.5)


def test_a_second_detection_far_from_the_footprint_does_not_confirm() -> None:
    """Two "sofa" detections 2 m apart in one room merge by eq. 4 (2.5 m) but are not the
    same object seen again (a room-typical hallucination twice): no confirmation. Seen
    again where its footprint is (the first view's: the two views are no group), it is
    confirmed."""
    pose = Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    left, right = (60.0, 60.0, 90.0, 200.0), (230.0, 60.0, 260.0, 200.0)
    builder = SceneGraphBuilder(PerceptionParams(), VOCAB, V)
    for box in (left, right):
        analysis = FrameAnalysis("living room", (ImageDetection("sofa", box, 0.9),))
        builder.add_keyframe(pose, analysis, _depth(2.5), K)
    (sofa,) = builder.prototypes
    assert sofa.times_seen == 2 and builder.belief(sofa) < V.confirm_at
    analysis = FrameAnalysis("living room", (ImageDetection("sofa", left, 0.9),))
    builder.add_keyframe(pose, analysis, _depth(2.5), K)
    (sofa,) = builder.prototypes
    assert builder.belief(sofa) >= V.confirm_at

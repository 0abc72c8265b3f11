"""The stub's error model: its statistics match its settings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.scene.cooccurrence import find_annotations, load_room_prior, room_false_positive_weights
from common.scene.labels import SYNONYMS
from common.scene.params import VlmStubParams
from common.world.frame_truth import FrameTruth, VisibleInstance
from services.vlm_stub.error_model import (
    answer_frame,
    detection_probability,
    false_positive_table,
    latency_s,
    request_rng,
)

N = 2000
PRIOR = load_room_prior(find_annotations())
TABLE = false_positive_table(PRIOR)


def _sofa(distance_m: float, visible: float = 1.0) -> VisibleInstance:
    return VisibleInstance("Sofa|2|0", "sofa", (100, 100, 200, 200), visible, distance_m)


def _answers(truth: FrameTruth, params: VlmStubParams, n: int = N) -> list:  # type: ignore[type-arg]
    return [
        answer_frame(
            truth, 320, 240, params, TABLE, request_rng(params.seed, i.to_bytes(4, "little"))
        )
        for i in range(n)
    ]


def _rate(hits: int, n: int, p: float) -> None:
    sigma = math.sqrt(p * (1 - p) / n)
    assert abs(hits / n - p) < 4 * sigma + 1e-9, (hits / n, p)


def test_same_request_same_answer() -> None:
    truth = FrameTruth("living room", (_sofa(2.0),))
    params = VlmStubParams()
    a = answer_frame(truth, 320, 240, params, TABLE, request_rng(0, b"x"))
    b = answer_frame(truth, 320, 240, params, TABLE, request_rng(0, b"x"))
    c = answer_frame(truth, 320, 240, params, TABLE, request_rng(1, b"x"))
    assert a == b
    assert a != c or a.detections == ()


@pytest.mark.parametrize(("distance_m", "visible"), [(1.0, 1.0), (4.0, 1.0), (6.0, 0.5)])
def test_detection_rate_follows_distance_and_occlusion(distance_m: float, visible: float) -> None:
    params = VlmStubParams(false_positive_rate=0.0)
    inst = _sofa(distance_m, visible)
    expected = 0.95 * math.exp(-max(0.0, distance_m - 1.5) / 4.0) * visible
    assert detection_probability(inst, params) == pytest.approx(expected)
    answers = _answers(FrameTruth("living room", (inst,)), params)
    hits = sum(1 for a in answers if any(d.instance_id == inst.instance_id for d in a.detections))
    _rate(hits, N, expected)


def test_barely_visible_or_tiny_instances_are_never_reported() -> None:
    params = VlmStubParams()
    assert detection_probability(_sofa(1.0, 0.05), params) == 0.0
    tiny = VisibleInstance("Cup|1", "cup", (100, 100, 102, 104), 1.0, 1.0)
    assert detection_probability(tiny, params) == 0.0


def test_confidence_of_true_detections_is_higher_than_of_false_ones() -> None:
    params = VlmStubParams(profile="harsh", false_positive_rate=2.0)
    answers = _answers(FrameTruth("kitchen", (_sofa(1.0),)), params, 1500)
    true_c = [d.confidence for a in answers for d in a.detections if d.instance_id is not None]
    false_c = [d.confidence for a in answers for d in a.detections if d.instance_id is None]
    # Beta(8, 2) mean 0.8; Beta(3, 3) mean 0.5
    assert np.mean(true_c) == pytest.approx(0.8, abs=0.02)
    assert np.mean(false_c) == pytest.approx(0.5, abs=0.02)
    above = np.mean(np.array(false_c) >= 0.65)
    assert 0.15 < above < 0.32
    assert np.mean(np.array(true_c) >= 0.65) > 0.75


def test_false_positives_per_frame_and_typical_of_the_room() -> None:
    params = VlmStubParams(false_positive_rate=0.4)
    answers = _answers(FrameTruth("kitchen", ()), params)
    labels = [d.label for a in answers for d in a.detections]
    assert len(labels) / N == pytest.approx(0.4, abs=4 * math.sqrt(0.4 / N))
    kitchen = set(room_false_positive_weights(PRIOR, "kitchen"))
    canonical = {SYNONYMS.get(label, label) for label in labels}
    assert canonical <= kitchen
    assert "bed" not in canonical and "toilet" not in canonical


def test_synonym_and_near_category_rates() -> None:
    params = VlmStubParams(profile="harsh", false_positive_rate=0.0, p_detect_near=1.0)
    answers = _answers(FrameTruth("living room", (_sofa(1.0),)), params)
    labels = [d.label for a in answers for d in a.detections]
    assert len(labels) == N
    near = sum(1 for a in answers for d in a.detections if d.mislabelled)
    synonyms = sum(1 for label in labels if label != "sofa" and SYNONYMS.get(label) == "sofa")
    _rate(near, N, 0.04)
    _rate(synonyms, N, 0.25)
    assert {"couch"} <= set(labels)


def test_room_confusion_rate() -> None:
    params = VlmStubParams(profile="harsh", synonym_rate=0.0)
    answers = _answers(FrameTruth("bedroom", ()), params)
    wrong = sum(1 for a in answers if a.room_type != "bedroom")
    _rate(wrong, N, 0.1)


def test_box_jitter_scale() -> None:
    params = VlmStubParams(false_positive_rate=0.0, p_detect_near=1.0, box_jitter_frac=0.05)
    answers = _answers(FrameTruth("living room", (_sofa(1.0),)), params, 1000)
    x0 = np.array([a.detections[0].box_px[0] for a in answers])
    # box 100 px wide: each edge ~ N(100, 5 px)
    assert np.mean(x0) == pytest.approx(100.0, abs=0.6)
    assert np.std(x0) == pytest.approx(5.0, rel=0.1)


def test_latency_default_zero_and_drawn_when_set() -> None:
    assert latency_s(VlmStubParams(), request_rng(0, b"")) == 0.0
    params = VlmStubParams(latency_mean_s=0.5, latency_std_s=0.1)
    draws = [latency_s(params, request_rng(0, bytes([i]))) for i in range(200)]
    assert np.mean(draws) == pytest.approx(0.5, abs=0.03)
    assert min(draws) >= 0.0


def test_the_harsh_profile_hallucinates_more_and_fields_still_override_it() -> None:
    from common.scene.params import VlmStubParams

    calibrated, harsh = VlmStubParams(), VlmStubParams(profile="harsh")
    assert harsh.false_positive_rate > 2 * calibrated.false_positive_rate
    assert harsh.near_category_rate > calibrated.near_category_rate
    assert VlmStubParams(profile="harsh", false_positive_rate=0.0).false_positive_rate == 0.0

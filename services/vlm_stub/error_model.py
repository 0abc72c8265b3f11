"""The VLM stub's error model: what a VLM reports for a frame whose truth is known.

Input: the instances the simulator saw in the frame (box, visible fraction, distance,
category; :mod:`common.world.frame_truth`) and the true room type. Output: the room type
and detections a mid-size open VLM would plausibly return. Every random choice comes from
the generator passed in, which the server seeds with ``seed`` and a hash of the request,
so a repeated request (a lockstep replay) gets the same answer.

The model and its defaults (:class:`common.scene.params.VlmStubParams`), the
``calibrated`` profile. Its hallucination and confusion rates are of the order published
for 7B-class open VLMs (Qwen-VL, LLaVA-1.5, InstructBLIP): on POPE (Li et al., EMNLP
2023) they answer "yes" to absent objects some 5-15 % of the time (precision about 0.9,
recall 0.8-0.9), and in free description CHAIR_i (Rohrbach et al., EMNLP 2018) puts the
share of named objects that are not in the image at about 5-10 %. Here that is 0.15
hallucinations per keyframe against some 2-4 true detections, of which about 15 % pass
the 0.65 threshold (confidence ~ Beta(2.5, 3.5)), and 2 % of true detections named as a
look-alike. These are literature orders of magnitude, not measurements of one model; the
``harsh`` profile (``COEXPLORE_VLM_STUB__PROFILE=harsh``: 0.4 hallucinations per frame,
Beta(3, 3) confidences, 4 % look-alikes, 10 % room confusions) is kept to test robustness.

- **Misses** grow with distance and occlusion: an instance is reported with probability
  ``p_detect_near * exp(-max(0, d - detect_near_m) / detect_scale_m) * v**occlusion_exponent``
  (``v`` visible fraction). Defaults 0.95, 1.5 m, 4 m, 1: a clear object at arm's length is
  found almost always, at 5.5 m about a third of the time (~8 px of a 320 px frame for a
  0.5 m object), a half-hidden one half as often. Instances below ``min_visible_fraction``
  (0.1) or narrower than ``min_box_px`` (4 px) are never reported.
- **Confidence** differs for true and false detections, so the 0.65 threshold of the paper
  matters: true ones ~ Beta(8, 2) (mean 0.8, 20 % below 0.65), lowered by
  ``conf_distance_drop_per_m`` (0.03) per metre beyond ``detect_near_m``; hallucinations
  ~ Beta(2.5, 3.5) (mean 0.42, about 15 % above 0.65).
- **False positives** typical of the room: Poisson(``false_positive_rate`` = 0.15) draws per
  frame (a draw naming a category truly in view is dropped), categories drawn from
  ProcTHOR's object-room prior of the true room (common objects twice as often as
  occasional ones, small objects at half weight), boxes at random.
- **Names**: a true detection is called by a synonym with ``synonym_rate`` (0.25; "couch",
  "tv", "refrigerator", "washer"), as a look-alike category with ``near_category_rate``
  (0.02; an arm chair for a sofa, confidently, as real confusions are).
- **Boxes** jitter: each edge moves by N(0, ``box_jitter_frac`` (0.05) x box size).
- **Room type** wrong with ``room_confusion_rate`` (0.08), uniformly among the others.
- **Latency** ~ N(``latency_mean_s``, ``latency_std_s``) clipped at 0, default 0.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from common.scene.cooccurrence import RoomPrior, room_false_positive_weights
from common.scene.labels import NEAR_CATEGORIES, ROOM_SYNONYMS, ROOM_TYPES, SYNONYMS
from common.scene.params import VlmStubParams
from common.world.frame_truth import FrameTruth, VisibleInstance


@dataclass(frozen=True)
class StubDetection:
    """One reported object: label as written, box in original image pixels, confidence,
    and (for tests and statistics only) the true instance it came from, ``None`` for a
    hallucination, and whether the label names another category."""

    label: str
    box_px: tuple[float, float, float, float]
    confidence: float
    instance_id: str | None
    mislabelled: bool = False


@dataclass(frozen=True)
class StubAnswer:
    """The stub's answer to a keyframe question."""

    room_type: str
    detections: tuple[StubDetection, ...]


def _inverse(table: Mapping[str, str]) -> dict[str, tuple[str, ...]]:
    out: dict[str, list[str]] = {}
    for name, target in table.items():
        out.setdefault(target, []).append(name)
    return {k: tuple(sorted(v)) for k, v in out.items()}


#: Synonyms per canonical category, e.g. ``"sofa" -> ("couch", "love seat", ...)``.
SYNONYMS_OF: Mapping[str, tuple[str, ...]] = _inverse(SYNONYMS)
ROOM_SYNONYMS_OF: Mapping[str, tuple[str, ...]] = _inverse(ROOM_SYNONYMS)


def request_rng(seed: int, content: bytes) -> np.random.Generator:
    """A generator determined by ``seed`` and the request content."""
    digest = hashlib.sha256(seed.to_bytes(8, "little", signed=True) + content).digest()
    return np.random.default_rng(int.from_bytes(digest[:16], "little"))


def detection_probability(instance: VisibleInstance, params: VlmStubParams) -> float:
    """Probability that the stub reports ``instance`` at all (see the module docstring)."""
    x0, _, x1, _ = instance.box_px
    if instance.visible_fraction < params.min_visible_fraction or x1 - x0 < params.min_box_px:
        return 0.0
    beyond_m = max(0.0, instance.distance_m - params.detect_near_m)
    visibility = float(min(1.0, max(0.0, instance.visible_fraction)) ** params.occlusion_exponent)
    return params.p_detect_near * math.exp(-beyond_m / params.detect_scale_m) * visibility


def _clip_box(
    box: tuple[float, float, float, float], width_px: int, height_px: int
) -> tuple[float, float, float, float]:
    x0, y0, x1, y1 = box
    x0, x1 = sorted((min(max(x0, 0.0), float(width_px)), min(max(x1, 0.0), float(width_px))))
    y0, y1 = sorted((min(max(y0, 0.0), float(height_px)), min(max(y1, 0.0), float(height_px))))
    return (x0, y0, x1, y1)


def _jitter(
    box: tuple[int, int, int, int],
    params: VlmStubParams,
    rng: np.random.Generator,
    width_px: int,
    height_px: int,
) -> tuple[float, float, float, float]:
    x0, y0, x1, y1 = (float(v) for v in box)
    w, h = max(1.0, x1 - x0), max(1.0, y1 - y0)
    s = params.box_jitter_frac
    noise = rng.normal(0.0, 1.0, size=4) if s > 0 else np.zeros(4)
    return _clip_box(
        (
            x0 + s * w * noise[0],
            y0 + s * h * noise[1],
            x1 + s * w * noise[2],
            y1 + s * h * noise[3],
        ),
        width_px,
        height_px,
    )


def _name(
    category: str, params: VlmStubParams, rng: np.random.Generator, allow_near: bool = True
) -> tuple[str, bool]:
    u = rng.random()
    near = NEAR_CATEGORIES.get(category, ()) if allow_near else ()
    if near and u < params.near_category_rate:
        return near[int(rng.integers(len(near)))], True
    synonyms = SYNONYMS_OF.get(category, ())
    if synonyms and u < params.near_category_rate + params.synonym_rate:
        return synonyms[int(rng.integers(len(synonyms)))], False
    return category, False


def _room(true_room: str, params: VlmStubParams, rng: np.random.Generator) -> str:
    room = true_room
    others = [r for r in ROOM_TYPES if r != true_room]
    if others and rng.random() < params.room_confusion_rate:
        room = others[int(rng.integers(len(others)))]
    synonyms = ROOM_SYNONYMS_OF.get(room, ())
    if synonyms and rng.random() < params.synonym_rate:
        room = synonyms[int(rng.integers(len(synonyms)))]
    return room


def _confidence(alpha: float, beta: float, drop: float, rng: np.random.Generator) -> float:
    value = float(rng.beta(alpha, beta)) - drop
    return round(min(0.99, max(0.01, value)), 2)


FalsePositiveTable = Mapping[str, tuple[tuple[str, ...], npt.NDArray[np.float64]]]


def false_positive_table(prior: RoomPrior | None) -> FalsePositiveTable:
    """Per room type: the categories a detector hallucinates there and their probabilities
    (:func:`common.scene.cooccurrence.room_false_positive_weights`, normalised)."""
    if prior is None:
        return {}
    table: dict[str, tuple[tuple[str, ...], npt.NDArray[np.float64]]] = {}
    for room in prior.room_types:
        weights = room_false_positive_weights(prior, room)
        names = tuple(sorted(weights))
        p = np.array([weights[c] for c in names], dtype=np.float64)
        table[room] = (names, p / p.sum())
    return table


def answer_frame(
    truth: FrameTruth,
    width_px: int,
    height_px: int,
    params: VlmStubParams,
    false_positives: FalsePositiveTable,
    rng: np.random.Generator,
) -> StubAnswer:
    """Room type and detections for one frame (see the module docstring).

    Each instance consumes the same number of draws whether or not it is seen, so the
    answer for one instance does not depend on another's outcome."""
    detections: list[StubDetection] = []
    for instance in truth.instances:
        u = rng.random()
        label, mislabelled = _name(instance.category, params, rng)
        beyond_m = max(0.0, instance.distance_m - params.detect_near_m)
        confidence = _confidence(
            params.true_conf_alpha,
            params.true_conf_beta,
            params.conf_distance_drop_per_m * beyond_m,
            rng,
        )
        box = _jitter(instance.box_px, params, rng, width_px, height_px)
        if u >= detection_probability(instance, params):
            continue
        if box[2] - box[0] < 1.0 or box[3] - box[1] < 1.0:
            continue
        detections.append(StubDetection(label, box, confidence, instance.instance_id, mislabelled))

    names, probabilities = false_positives.get(truth.room_type, ((), np.zeros(0)))
    present = {i.category for i in truth.instances}
    n_false = int(rng.poisson(params.false_positive_rate)) if names else 0
    for _ in range(n_false):
        category = names[int(rng.choice(len(names), p=probabilities))]
        w = rng.uniform(0.1, 0.4) * width_px
        h = rng.uniform(0.1, 0.5) * height_px
        x0 = rng.uniform(0.0, width_px - w)
        y0 = rng.uniform(0.0, height_px - h)
        label, _ = _name(category, params, rng, allow_near=False)
        confidence = _confidence(params.false_conf_alpha, params.false_conf_beta, 0.0, rng)
        if category not in present:
            detections.append(StubDetection(label, (x0, y0, x0 + w, y0 + h), confidence, None))

    room = _room(truth.room_type, params, rng)
    detections.sort(key=lambda d: (d.box_px[0], d.box_px[1], d.label))
    return StubAnswer(room_type=room, detections=tuple(detections))


def latency_s(params: VlmStubParams, rng: np.random.Generator) -> float:
    """Simulated answer latency [s]."""
    if params.latency_mean_s <= 0 and params.latency_std_s <= 0:
        return 0.0
    return max(0.0, float(rng.normal(params.latency_mean_s, params.latency_std_s)))

"""Fusion rules of paper eq. 4: same category within 2.5 m -> running mean, max c, n + 1."""

from __future__ import annotations

import pytest

from common.scene.fusion import Observation, Prototype, fuse


def test_first_detection_starts_a_prototype() -> None:
    protos, used = fuse((), Observation("sofa", 1.0, 2.0, 0.8), 2.5, 0)
    assert used == 0
    assert protos == (Prototype(0, "sofa", 1.0, 2.0, 0.8, 1),)


def test_same_category_within_radius_merges_with_running_mean() -> None:
    protos, _ = fuse((), Observation("sofa", 0.0, 0.0, 0.7), 2.5, 0)
    protos, used = fuse(protos, Observation("sofa", 2.0, 0.0, 0.9), 2.5, 1)
    protos, used2 = fuse(protos, Observation("sofa", 1.0, 2.0, 0.75), 2.5, 1)
    assert used == used2 == 0
    (sofa,) = protos
    assert (sofa.x_m, sofa.y_m) == pytest.approx((1.0, 2.0 / 3.0))
    assert sofa.confidence == 0.9
    assert sofa.times_seen == 3


def test_other_category_or_far_away_starts_another() -> None:
    protos, _ = fuse((), Observation("sofa", 0.0, 0.0, 0.7), 2.5, 0)
    protos, used = fuse(protos, Observation("bed", 0.5, 0.0, 0.7), 2.5, 1)
    assert used == 1
    protos, used = fuse(protos, Observation("sofa", 2.6, 0.0, 0.7), 2.5, 2)
    assert used == 2
    assert [p.category for p in protos] == ["sofa", "bed", "sofa"]


def test_merges_into_the_nearest() -> None:
    start = (Prototype(0, "chair", 0.0, 0.0, 0.8), Prototype(1, "chair", 3.0, 0.0, 0.8))
    protos, used = fuse(start, Observation("chair", 2.0, 0.0, 0.7), 2.5, 2)
    assert used == 1
    assert protos[1].x_m == pytest.approx(2.5) and protos[0].times_seen == 1

"""Fusion rules of paper eq. 4: same category within 2.5 m -> running mean, max c, n + 1."""

from __future__ import annotations

import numpy as np
import pytest

from common.msgs import ObjectNode
from common.polygon import polygon_distances
from common.scene.fusion import MAX_SEEN_FROM, Observation, Prototype, fuse, with_size_disc
from common.scene.sizes import typical_sizes
from services.planner.strategies.base import forbidden_discs, inside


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


def test_a_forbidden_table_seen_in_part_is_kept_away_from_at_its_typical_size() -> None:
    """Dev house_11: a dining table's estimate covers three quarters of it; the robot
    passed 0.73 m from the true table, 1.3 m from the estimate. With the size disc the
    forbidden shape holds a disc of half the typical long side around the position."""
    size = typical_sizes()["dining table"]
    corner = ((3.3, 15.3), (4.8, 15.3), (4.8, 16.5), (4.3, 16.5))  # the seen part
    obs = Observation("dining table", 4.05, 15.99, 0.9, corner, (6.0, 14.0))
    plain, _ = fuse((), obs, 2.5, 0)
    sized, _ = fuse((), obs, 2.5, 0, disc_size=size)
    assert plain[0].behind == () and plain[0].footprint == sized[0].footprint  # credit as seen
    grown = sized[0].behind
    assert grown == with_size_disc(sized[0].footprint, 4.05, 15.99, size)
    ring = np.array(
        [
            [4.05 + 0.5 * size[0] * np.cos(a), 15.99 + 0.5 * size[0] * np.sin(a)]
            for a in np.linspace(0, 2 * np.pi, 24, endpoint=False)
        ]
    )
    assert (polygon_distances(ring, grown) <= 1e-3).all()  # rounded to the millimetre
    robot = (2.58, 16.49)  # where the robot passed
    node = ObjectNode(
        object_id=0,
        category="dining table",
        x_m=4.05,
        y_m=15.99,
        confidence=0.9,
        times_seen=12,
        footprint_xy_m=sized[0].footprint,
    )
    assert not inside(robot, forbidden_discs(node, 0.75 + 0.25))
    with_disc = node.model_copy(update={"behind_xy_m": grown})
    assert inside(robot, forbidden_discs(with_disc, 0.75 + 0.25))
    # Merged later, the disc follows the running mean of the position.
    again, _ = fuse(
        sized,
        Observation("dining table", 4.25, 15.99, 0.9, corner, (6.0, 14.0)),
        2.5,
        1,
        disc_size=size,
    )
    assert again[0].behind == with_size_disc(again[0].footprint, 4.15, 15.99, size)


def test_a_prototype_keeps_the_places_it_was_seen_from() -> None:
    protos: tuple[Prototype, ...] = ()
    next_id = 0
    for k in range(10):
        camera = (0.2 * k, 4.0)  # 0.2 m apart: every third kept
        obs = Observation("fridge", 1.0, 1.0, 0.9, ((0.8, 1.2), (1.2, 1.2)), camera)
        protos, _ = fuse(protos, obs, 2.5, next_id)
        next_id = 1
    (fridge,) = protos
    assert fridge.seen_from[0] == (1.8, 4.0)  # the newest first
    assert 1 < len(fridge.seen_from) <= MAX_SEEN_FROM
    assert all(
        abs(a[0] - b[0]) >= 0.5
        for i, a in enumerate(fridge.seen_from)
        for b in fridge.seen_from[:i]
    )

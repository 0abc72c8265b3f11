"""The scene-graph quality figures of ``coexplore bench perception``: footprint errors."""

from __future__ import annotations

import math

import pytest

from bench.perception import footprint_errors
from common.msgs import ObjectNode
from common.world.house import WorldObject, rectangle


def _desk() -> WorldObject:
    """A 1.6 m x 0.6 m desk from x = 7.3 to 8.9, y = 2.0 to 2.6."""
    return WorldObject("Desk|1", "desk", 8.1, 2.3, rectangle(8.1, 2.3, 1.6, 0.6), 0.75, True, 0)


def _estimate(footprint: tuple[tuple[float, float], ...]) -> ObjectNode:
    return ObjectNode(
        object_id=1,
        category="desk",
        x_m=8.1,
        y_m=2.3,
        confidence=0.9,
        times_seen=3,
        footprint_xy_m=footprint,
    )


def test_a_footprint_stretched_over_the_chair_in_front_reaches_beyond_the_desk() -> None:
    # The desk's front face and a chair 0.4 m in front of it, in one hull.
    stretched = _estimate(((7.4, 2.0), (8.8, 2.0), (8.2, 1.6), (7.8, 1.6)))
    over, missed = footprint_errors(stretched, _desk())
    assert over == pytest.approx(0.4)
    assert missed == pytest.approx(0.6, abs=0.01)  # the back edge was never seen


def test_a_footprint_inside_the_desk_reaches_nowhere_beyond_it() -> None:
    inside = _estimate(((7.4, 2.05), (8.8, 2.05), (8.8, 2.55), (7.4, 2.55)))
    over, missed = footprint_errors(inside, _desk())
    assert over == 0.0
    assert missed == pytest.approx(math.hypot(0.1, 0.05))  # a corner, 0.1 m and 0.05 m off
    point = _estimate(())  # no footprint: the prototype's point, the desk's centre
    assert footprint_errors(point, _desk())[0] == 0.0

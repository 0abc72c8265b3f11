"""The polygon helpers: distances to a footprint and the nearest points of its outline."""

from __future__ import annotations

import numpy as np
import pytest

from common.polygon import nearest_outline_points, polygon_distances

SQUARE = ((0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0))


def test_the_nearest_outline_points_are_the_feet_of_the_distances() -> None:
    pts = np.array([[1.0, -0.5], [3.0, 2.0], [-1.0, 0.5], [1.0, 0.4]])
    feet = nearest_outline_points(pts, SQUARE)
    assert np.allclose(feet, [[1.0, 0.0], [2.0, 1.0], [0.0, 0.5], [1.0, 0.0]])
    outside = np.hypot(*(pts - feet).T)[:3]
    assert outside == pytest.approx(polygon_distances(pts[:3], SQUARE))
    # A segment and a point.
    assert nearest_outline_points(pts[:1], SQUARE[:2]).tolist() == [[1.0, 0.0]]
    assert nearest_outline_points(pts[:1], SQUARE[:1]).tolist() == [[0.0, 0.0]]

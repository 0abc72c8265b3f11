"""Footprint estimates: surface points from the depth across a box, fused into a hull."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.msgs import CameraIntrinsics, Pose2D
from common.polygon import polygon_distances
from common.scene.fusion import Observation, fuse
from common.scene.projection import surface_points

K = CameraIntrinsics(width_px=160, height_px=120, fx_px=80.0, fy_px=80.0, cx_px=80.0, cy_px=60.0)


def test_surface_points_lie_on_the_visible_face_and_skip_the_wall_behind() -> None:
    # A flat face 2 m ahead spanning columns 40..120; the wall behind at 4 m elsewhere.
    depth = np.full((120, 160), 4.0)
    depth[:, 40:120] = 2.0
    pose = Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    pts = surface_points(depth, (30.0, 20.0, 130.0, 100.0), K, pose, 2.0, 7, 0.8, 0.5)
    assert 4 <= len(pts) <= 7
    assert all(p[0] == pytest.approx(2.0) for p in pts)  # all on the face, none at 4 m
    ys = [p[1] for p in pts]
    assert max(ys) - min(ys) > 1.0  # they span the face's width (2 m wide at 2 m)


def test_the_footprint_grows_with_views_and_ignores_outliers() -> None:
    a = Observation("bed", 1.0, 0.0, 0.9, ((1.0, -0.8), (1.0, 0.8)))
    protos, _ = fuse((), a, 2.5, 0)
    b = Observation("bed", 1.8, -0.9, 0.9, ((1.0, -0.8), (2.6, -0.8)))
    protos, _ = fuse(protos, b, 2.5, 1)
    assert len(protos) == 1
    hull = protos[0].footprint
    assert len(hull) == 3  # a triangle through the three corners seen
    inside = polygon_distances(np.array([[1.5, -0.5]]), hull)[0]
    assert inside == 0.0
    # A same-category detection 2.4 m away merges but does not stretch the footprint.
    c = Observation("bed", 3.6, 1.5, 0.9, ((3.6, 1.5),))
    protos, _ = fuse(protos, c, 2.5, 2)
    far = max(math.hypot(x - protos[0].x_m, y - protos[0].y_m) for x, y in protos[0].footprint)
    assert far <= 1.5
    assert (3.6, 1.5) not in protos[0].footprint

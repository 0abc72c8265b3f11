"""Footprint estimates: surface points from the depth across a box, fused into a hull."""

from __future__ import annotations

import math

import numpy as np
import pytest

from common.msgs import CameraIntrinsics, Pose2D
from common.polygon import polygon_distances
from common.scene.fusion import Observation, fuse
from common.scene.projection import box_depth_beside_m, box_depth_m, occluders_of, surface_points
from common.scene.sizes import grown_behind, typical_sizes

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


def test_columns_showing_a_detected_object_in_front_give_no_surface_point() -> None:
    """A desk's face 2.4 m ahead across columns 30..130; a chair detected in front of it,
    at 2.0 m over columns 40..90 and the lower two thirds of the desk's box. Within the
    0.5 m tolerance the chair's columns would pull the desk's footprint 0.4 m towards the
    robot; as the chair's they give nothing, and the desk keeps its face."""
    depth = np.full((120, 160), 5.0)
    depth[20:100, 30:130] = 2.4
    depth[45:100, 40:90] = 2.0  # the chair
    pose = Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    desk, chair = (30.0, 20.0, 130.0, 100.0), (40.0, 45.0, 90.0, 100.0)
    naive = surface_points(depth, desk, K, pose, 2.4, 7, 0.8, 0.5)
    assert min(p[0] for p in naive) == pytest.approx(2.0)  # the chair, without the rule
    occluders = occluders_of(0, [desk, chair], [2.4, 2.0], gap_m=0.15, overlap=0.25)
    assert occluders == ((chair, 2.0),)
    pts = surface_points(depth, desk, K, pose, 2.4, 7, 0.8, 0.5, occluders=occluders)
    assert pts and all(p[0] == pytest.approx(2.4) for p in pts)
    assert len(pts) < len(naive)
    # The chair is not occluded by the desk behind it, nor is a lamp on the desk's top
    # (its box covers a tenth of the desk's height) in front of the desk.
    assert occluders_of(1, [desk, chair], [2.4, 2.0], 0.15, 0.25) == ()
    lamp = (100.0, 12.0, 110.0, 28.0)
    assert occluders_of(0, [desk, lamp], [2.4, 2.2], 0.15, 0.25) == ()


def test_a_desk_mostly_behind_a_chair_takes_its_depth_from_its_uncovered_sides() -> None:
    """The chair covers 70 % of the desk's box: the box's median is the chair's 1.0 m, so
    the chair would not count as in front; from the desk's pixels beside the chair's box
    the desk is at 1.6 m, the chair an occluder, and its columns give no desk point."""
    depth = np.full((120, 160), 5.0)
    depth[40:110, 20:140] = 1.6  # the desk
    depth[30:110, 40:125] = 1.0  # the chair in front
    desk, chair = (20.0, 40.0, 140.0, 110.0), (40.0, 30.0, 125.0, 110.0)
    assert box_depth_m(depth, desk, K) == pytest.approx(1.0)
    z_desk = box_depth_beside_m(depth, desk, [chair], K)
    assert z_desk == pytest.approx(1.6)
    z_chair = box_depth_beside_m(depth, chair, [desk], K)
    assert z_chair == pytest.approx(1.0)  # the chair's own pixels above the desk's box
    pose = Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0)
    assert z_desk is not None and z_chair is not None
    occluders = occluders_of(0, [desk, chair], [z_desk, z_chair], 0.15, 0.25)
    pts = surface_points(depth, desk, K, pose, z_desk, 7, 0.8, 0.5, occluders=occluders)
    assert pts and all(p[0] == pytest.approx(1.6) for p in pts)
    # A box with nothing beside the others (a pillow inside the bed's box) keeps its own.
    pillow = (60.0, 50.0, 80.0, 60.0)
    assert box_depth_beside_m(depth, pillow, [chair], K) == box_depth_m(depth, pillow, K)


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


def test_a_view_whose_depth_came_from_an_occluder_does_not_stretch_the_footprint() -> None:
    """A fridge's front face seen three times at y = 9.2; a fourth detection took its depth
    from a chair 1.2 m in front of it: it counts (n + 1, the mean moves), but the
    footprint stays on the fridge, so the robot's stay is not timed 1.2 m early."""
    face = ((6.4, 9.2), (6.8, 9.2), (7.1, 9.2))
    protos: tuple = ()  # type: ignore[type-arg]
    for i, x in enumerate((6.75, 6.8, 6.85)):
        protos, _ = fuse(protos, Observation("fridge", x, 9.3, 0.9, face), 2.5, i)
    occluded = Observation("fridge", 7.3, 8.1, 0.9, ((7.5, 7.9), (7.5, 8.3)))
    protos, _ = fuse(protos, occluded, 2.5, 9)
    (fridge,) = protos
    assert fridge.times_seen == 4 and fridge.y_m < 9.1  # eq. 4 as the paper has it
    assert max(y for _, y in fridge.footprint) == pytest.approx(9.2)
    assert polygon_distances(np.array([[7.5, 8.0]]), fridge.footprint)[0] > 1.0


def test_with_two_views_there_is_no_majority_and_both_count() -> None:
    a = Observation("desk", 1.0, 0.0, 0.9, ((1.0, 0.0),))
    b = Observation("desk", 2.2, 0.0, 0.9, ((2.2, 0.0),))
    protos, _ = fuse((), a, 2.5, 0)
    protos, _ = fuse(protos, b, 2.5, 1)
    assert set(protos[0].footprint) == {(1.0, 0.0), (2.2, 0.0)}


def test_one_column_seen_once_in_front_of_the_object_does_not_stretch_the_footprint() -> None:
    """A floor lamp seen from the same side 21 times; in one view one column's depth came
    from something 0.8 m in front: that point is supported by no other view, dropped."""
    protos: tuple = ()  # type: ignore[type-arg]
    for i in range(6):
        face = ((7.9, 12.7 + 0.01 * i), (8.2, 12.74), (8.45, 12.7))
        if i == 3:
            face = (*face, (7.9, 13.52))
        protos, _ = fuse(protos, Observation("floor lamp", 8.1, 12.4, 0.9, face), 2.5, i)
    (lamp,) = protos
    assert max(y for _, y in lamp.footprint) < 12.8
    assert polygon_distances(np.array([[7.53, 13.62]]), lamp.footprint)[0] > 0.75


def _desk_views_with_a_tucked_chair(
    occluding: tuple[tuple[tuple[float, float], ...], ...],
) -> tuple[tuple[float, float], ...]:
    """The desk of dev house_01 (x 13.75..14.19, y 11.92..13.18) seen four times from the
    north; in each view the box also held the chair beside it (x 14.09..14.60, not
    detected in those frames): a point at x 14.5-14.54, within the depth tolerance."""
    protos: tuple = ()  # type: ignore[type-arg]
    for i in range(4):
        face = (
            (13.81, 13.1 - 0.01 * i),
            (14.16, 13.13),
            (14.13, 12.77),
            (13.84, 12.72),
            (14.52 + 0.01 * i, 12.76),
        )
        obs = Observation("desk", 14.1, 12.8, 0.9, face)
        protos, _ = fuse(protos, obs, 2.5, i, occluding=occluding, occluding_tolerance_m=0.1)
    (desk,) = protos
    return desk.footprint


def test_points_on_a_mapped_object_of_another_category_leave_the_footprint() -> None:
    """The chair is in the graph (its hull from its own views); the desk's points on it
    are the chair's, and the desk's footprint stays on the desk (0.35 m over it before)."""
    chair = ((14.1, 12.33), (14.6, 12.33), (14.6, 12.75), (14.1, 12.75))
    blind = _desk_views_with_a_tucked_chair(())
    assert max(x for x, _ in blind) > 14.5  # the chair's point stretches the desk
    seen = _desk_views_with_a_tucked_chair((chair,))
    assert max(x for x, _ in seen) < 14.2
    assert (13.81, 13.1) in seen and (14.16, 13.13) in seen  # the desk's own face stays


def test_an_object_standing_in_another_keeps_its_points() -> None:
    """A laptop on the desk lies inside the desk's footprint: its points are its own, not
    the desk's, so the desk's footprint does not take them away."""
    desk = ((13.75, 11.92), (14.19, 11.92), (14.19, 13.18), (13.75, 13.18))
    face = ((13.9, 12.4), (14.1, 12.4), (14.1, 12.6))
    protos: tuple = ()  # type: ignore[type-arg]
    for i in range(3):
        obs = Observation("laptop", 14.0, 12.5, 0.9, face)
        protos, _ = fuse(protos, obs, 2.5, i, occluding=(desk,), occluding_tolerance_m=0.1)
    assert set(protos[0].footprint) == set(face)


def test_two_instances_merged_by_eq4_do_not_share_one_footprint() -> None:
    """Two arm chairs 2.3 m apart (dev house_03), each seen twice, are one prototype by
    eq. 4's 2.5 m radius; its footprint is the first chair's, not a hull across the gap
    in which a robot 1.1 m from both would be within r_visit."""
    east = ((4.8, 2.3), (4.8, 2.8), (5.2, 2.88))
    west = ((2.43, 2.85), (2.69, 2.15), (2.5, 2.5))
    protos: tuple = ()  # type: ignore[type-arg]
    for i, (x, face) in enumerate(((4.88, east), (4.9, east), (2.6, west), (2.55, west))):
        protos, _ = fuse(protos, Observation("arm chair", x, 2.6, 0.9, face), 2.5, i)
    (chair,) = protos
    assert chair.times_seen == 4 and 3.5 < chair.x_m < 4.0  # eq. 4 as the paper has it
    assert min(x for x, _ in chair.footprint) >= 4.8
    assert polygon_distances(np.array([[3.68, 3.5]]), chair.footprint)[0] > 0.75


def test_the_other_instance_merged_by_eq4_keeps_a_footprint_of_its_own() -> None:
    """dev house_16: a wall shelf at x 2.1-2.3 m, 1.7 m from a shelving unit seen four
    times before it, went into that unit's prototype (eq. 4, 2.5 m); the main footprint
    is the unit's, and the shelf beside the robot's start was nowhere in the graph."""
    unit = ((3.7, 12.7), (3.7, 13.6), (3.75, 13.2))
    shelf = ((2.26, 12.0), (2.26, 12.5), (2.26, 12.25))
    protos: tuple = ()  # type: ignore[type-arg]
    views = ((3.8, 13.1, unit),) * 4 + ((2.3, 12.2, shelf),)
    for i, (x, y, face) in enumerate(views):
        protos, _ = fuse(
            protos, Observation("shelving unit", x, y, 0.9, face), 2.5, i, other_groups=True
        )
    (proto,) = protos
    assert proto.times_seen == 5  # eq. 4 as the paper has it
    assert min(x for x, _ in proto.footprint) >= 3.7
    (other,) = proto.other_footprints
    assert polygon_distances(np.array([[2.26, 12.25]]), other)[0] < 0.05
    # Off (the default of the function, and the setting's switch): the main one only.
    off: tuple = ()  # type: ignore[type-arg]
    for i, (x, y, face) in enumerate(views):
        off, _ = fuse(off, Observation("shelving unit", x, y, 0.9, face), 2.5, i)
    assert off[0].other_footprints == () and off[0].footprint == proto.footprint


def test_a_fridge_seen_from_its_front_is_avoided_to_its_back() -> None:
    """dev house_06: a fridge (x 5.01-5.73, y 18.1-19.1) seen from the south is a 0.7 m
    segment; the robot passed its west side 1.06 m from that segment and 0.74 m from the
    fridge. Grown behind its face by the size prior (a face narrower than the prior's
    mean side: the long side, 1 m, is the depth), it reaches the fridge's back."""
    front = tuple((x, 18.1) for x in (5.05, 5.2, 5.35, 5.5, 5.65))
    protos: tuple = ()  # type: ignore[type-arg]
    size = typical_sizes()["fridge"]
    for i in range(3):
        obs = Observation("fridge", 5.35, 18.1, 0.9, front, seen_from=(5.3, 16.0))
        protos, _ = fuse(protos, obs, 2.5, i, behind_size=size)
    (fridge,) = protos
    assert max(y for _, y in fridge.footprint) < 18.15  # what was seen
    assert max(y for _, y in fridge.behind) == pytest.approx(18.1 + size[0], abs=0.02)
    # The robot's spot of the episode: outside the forbidden discs (r_visit + 0.25 m)
    # of the face, inside those of the grown footprint.
    spot = np.array([[4.26, 18.84]])
    assert polygon_distances(spot, fridge.footprint)[0] > 1.0
    assert polygon_distances(spot, fridge.behind)[0] < 1.0
    # Seen from its side too: the side's face is not pushed past what the front spans.
    side = tuple((5.0, y) for y in (18.2, 18.5, 18.8, 19.05))
    for i in range(3, 6):
        obs = Observation("fridge", 5.0, 18.6, 0.9, side, seen_from=(3.0, 18.6))
        protos, _ = fuse(protos, obs, 2.5, i, behind_size=size)
    (fridge,) = protos
    assert max(x for x, _ in fridge.behind) < 5.7 + 0.05
    # No size prior (an unknown category), no growth.
    plain, _ = fuse((), Observation("gizmo", 5.35, 18.1, 0.9, front, seen_from=(5.3, 16.0)), 2.5, 0)
    assert plain[0].behind == ()


def test_a_sofa_seen_along_its_long_side_grows_by_its_short_side() -> None:
    long_m, short_m = typical_sizes()["sofa"]
    face = tuple((x, 0.0) for x in np.linspace(0.0, long_m, 7))
    grown = grown_behind(face, [((0.0, 1.0), face)], (long_m, short_m))
    assert max(y for _, y in grown) == pytest.approx(short_m)
    assert grown_behind(face, [((0.0, 1.0), face)], None) == face


def test_a_narrow_face_grows_by_the_long_side_less_what_the_footprint_spans() -> None:
    """A face narrower than the mean of the prior's sides may be the object's end (or
    partly hidden): the cautious depth is the long side, less the footprint's own depth."""
    long_m, short_m = typical_sizes()["desk"]
    face = tuple((x, 0.0) for x in np.linspace(0.0, short_m, 5))
    grown = grown_behind(face, [((0.0, 1.0), face)], (long_m, short_m))
    assert max(y for _, y in grown) == pytest.approx(long_m)
    deep = (*face, (0.0, 0.5), (short_m, 0.5))  # already 0.5 m deep along the view
    grown = grown_behind(deep, [((0.0, 1.0), face)], (long_m, short_m))
    assert max(y for _, y in grown) == pytest.approx(long_m - 0.5)

"""Projecting a detection into the map frame with the depth measurement (paper §IV-A).

The camera is a pinhole at the robot pose looking along the heading (``CameraFrame``).
A box's centre column u gives the bearing of the object, ``atan((cx - u) / fx)`` (left
positive); the depth at the box (the median of its valid depth values; depth is the z
coordinate along the optical axis) gives the distance, so the object lies at z ahead and
``z (u - cx) / fx`` to the right of the camera. The point is on the visible surface of
the object, not at its centre: for a 0.5 m deep sofa seen head-on, 0.25 m short.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from common.msgs import CameraIntrinsics, Pose2D
from common.scene.boxes import Box


def column_bearing_rad(u_px: float, intrinsics: CameraIntrinsics) -> float:
    """Bearing of image column ``u_px`` from the optical axis, counter-clockwise (rad)."""
    return math.atan2(intrinsics.cx_px - u_px, intrinsics.fx_px)


def _window(
    shape: tuple[int, ...], box_px: Box, intrinsics: CameraIntrinsics, inner_fraction: float
) -> tuple[int, int, int, int]:
    """(r0, r1, c0, c1): the depth cells under the central ``inner_fraction`` of the box
    (pixels of the transmitted image scaled to the depth's resolution; rows are 0, 1 for
    a (W,) row), never empty."""
    x0, y0, x1, y1 = box_px
    cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
    hw, hh = (x1 - x0) * inner_fraction / 2.0, (y1 - y0) * inner_fraction / 2.0
    sx = shape[-1] / intrinsics.width_px
    c0 = max(0, math.floor((cx - hw) * sx))
    c1 = min(shape[-1], max(c0 + 1, math.ceil((cx + hw) * sx)))
    if len(shape) == 1:
        return 0, 1, c0, c1
    sy = shape[0] / intrinsics.height_px
    r0 = max(0, math.floor((cy - hh) * sy))
    r1 = min(shape[0], max(r0 + 1, math.ceil((cy + hh) * sy)))
    return r0, r1, c0, c1


def box_depth_m(
    depth_m: npt.NDArray[np.floating],
    box_px: Box,
    intrinsics: CameraIntrinsics,
    min_m: float = 0.1,
    max_m: float = 10.0,
    inner_fraction: float = 1.0,
) -> float | None:
    """Median z-depth inside ``box_px`` (pixels of the transmitted image), over the values
    in [min_m, max_m]; ``None`` when there is none. ``depth_m`` is (H, W) or a (W,) row;
    it may have another resolution than the image (the box is scaled to it).
    ``inner_fraction`` keeps only the central part of the box on each axis."""
    if depth_m.ndim not in (1, 2):
        raise ValueError(f"depth must be (H, W) or (W,), got shape {depth_m.shape}")
    r0, r1, c0, c1 = _window(depth_m.shape, box_px, intrinsics, inner_fraction)
    values = depth_m[c0:c1] if depth_m.ndim == 1 else depth_m[r0:r1, c0:c1]
    flat = np.asarray(values, dtype=np.float64).ravel()
    valid = flat[np.isfinite(flat) & (flat >= min_m) & (flat <= max_m)]
    if valid.size == 0:
        return None
    return _median(valid)


def _median(values: npt.NDArray[np.float64]) -> float:
    """``np.median`` of a non-empty array without NaN: the middle order statistic, or the
    mean (a + b) / 2 of the two middle ones, as ``np.median`` computes it."""
    n = values.size
    k = n // 2
    if n % 2:
        return float(np.partition(values, k)[k])
    part = np.partition(values, (k - 1, k))
    return float((part[k - 1] + part[k]) / 2.0)


def project_box(
    box_px: Box, depth_m: float, intrinsics: CameraIntrinsics, pose: Pose2D
) -> tuple[float, float]:
    """Map-frame (x, y) of the box centre column at z-depth ``depth_m`` (m)."""
    u = (box_px[0] + box_px[2]) / 2.0
    right_m = depth_m * (u - intrinsics.cx_px) / intrinsics.fx_px
    c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    return (pose.x_m + depth_m * c + right_m * s, pose.y_m + depth_m * s - right_m * c)


def surface_points(
    depth_m: npt.NDArray[np.floating],
    box_px: Box,
    intrinsics: CameraIntrinsics,
    pose: Pose2D,
    box_depth: float,
    columns: int,
    inner_fraction: float,
    tolerance_m: float,
    min_m: float = 0.1,
    max_m: float = 10.0,
    occluders: Sequence[tuple[Box, float]] = (),
) -> tuple[tuple[float, float], ...]:
    """Map-frame points [m] of the object's visible surface: at ``columns`` columns across
    the inner part of the box, the median depth of the column within the box, kept when
    it is within ``tolerance_m`` of the box's depth (not the wall behind, not an
    occluder in front). The hull of such points over the views is the footprint estimate.

    ``occluders`` are the boxes (and depths [m]) of other detections of the frame that
    stand in front of this one: a column inside such a box whose depth is nearer that
    detection's depth than this one's shows the other object (a chair before a desk, a
    dining table's chairs), and gives no point; otherwise a chair 0.4 m in front of a
    desk, within the tolerance, stretches the desk's footprint 0.4 m towards the robot."""
    x0, _, x1, _ = box_px
    cx, hw = (x0 + x1) / 2.0, (x1 - x0) * inner_fraction / 2.0
    us = [cx] if columns == 1 else list(np.linspace(cx - hw, cx + hw, columns))
    step = (2.0 * hw / (columns - 1)) if columns > 1 else (x1 - x0)
    out: list[tuple[float, float]] = []
    for u in us:
        strip: Box = (u - step / 2.0, box_px[1], u + step / 2.0, box_px[3])
        z = box_depth_m(depth_m, strip, intrinsics, min_m, max_m)
        if z is None or abs(z - box_depth) > tolerance_m:
            continue
        if any(
            b[0] <= u <= b[2] and abs(z - z_other) < abs(z - box_depth) for b, z_other in occluders
        ):
            continue
        col: Box = (u, box_px[1], u, box_px[3])
        out.append(project_box(col, z, intrinsics, pose))
    return tuple(out)


def occluders_of(
    index: int, boxes: Sequence[Box], depths: Sequence[float | None], gap_m: float, overlap: float
) -> tuple[tuple[Box, float], ...]:
    """The detections of a frame in front of detection ``index`` (:func:`surface_points`):
    those at least ``gap_m`` nearer whose box overlaps its box horizontally and covers at
    least ``overlap`` of its height (a lamp on the desk's top is not in front of it)."""
    z = depths[index]
    if z is None:
        return ()
    x0, y0, x1, y1 = boxes[index]
    height = max(y1 - y0, 1e-9)
    out: list[tuple[Box, float]] = []
    for j, (box, z_other) in enumerate(zip(boxes, depths, strict=True)):
        if j == index or z_other is None or z_other > z - gap_m:
            continue
        if box[2] < x0 or box[0] > x1:
            continue
        if (min(y1, box[3]) - max(y0, box[1])) / height < overlap:
            continue
        out.append((box, z_other))
    return tuple(out)


def box_depth_beside_m(
    depth_m: npt.NDArray[np.floating],
    box_px: Box,
    others: Sequence[Box],
    intrinsics: CameraIntrinsics,
    min_m: float = 0.1,
    max_m: float = 10.0,
    inner_fraction: float = 1.0,
    min_share: float = 0.2,
) -> float | None:
    """The box's depth [m] from its pixels outside the ``others`` boxes (the other
    detections of the frame), when at least ``min_share`` of its valid depth values lie
    there; else :func:`box_depth_m` over the whole box. A desk whose box is mostly
    covered by the chair in front of it gets the desk's depth from its uncovered sides,
    not the chair's (then the chair is an occluder for :func:`surface_points`); a bed's
    pillows only remove pillow pixels. (H, W) depth only; a (W,) row uses the whole box."""
    if depth_m.ndim != 2 or not others:
        return box_depth_m(depth_m, box_px, intrinsics, min_m, max_m, inner_fraction)
    r0, r1, c0, c1 = _window(depth_m.shape, box_px, intrinsics, inner_fraction)
    sx = depth_m.shape[1] / intrinsics.width_px
    sy = depth_m.shape[0] / intrinsics.height_px
    values = np.asarray(depth_m[r0:r1, c0:c1], dtype=np.float64)
    valid = np.isfinite(values) & (values >= min_m) & (values <= max_m)
    beside = valid.copy()
    for b in others:
        oc0 = max(c0, math.floor(b[0] * sx)) - c0
        oc1 = min(c1, math.ceil(b[2] * sx)) - c0
        or0 = max(r0, math.floor(b[1] * sy)) - r0
        or1 = min(r1, math.ceil(b[3] * sy)) - r0
        if oc1 > oc0 and or1 > or0:
            beside[or0:or1, oc0:oc1] = False
    n_valid = int(valid.sum())
    if n_valid == 0:
        return None
    if int(beside.sum()) < min_share * n_valid:
        return _median(values[valid])  # box_depth_m's value, from the window read once
    return _median(values[beside])

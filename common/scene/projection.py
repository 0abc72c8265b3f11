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

import numpy as np
import numpy.typing as npt

from common.msgs import CameraIntrinsics, Pose2D
from common.scene.boxes import Box


def column_bearing_rad(u_px: float, intrinsics: CameraIntrinsics) -> float:
    """Bearing of image column ``u_px`` from the optical axis, counter-clockwise (rad)."""
    return math.atan2(intrinsics.cx_px - u_px, intrinsics.fx_px)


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
    x0, y0, x1, y1 = box_px
    cx, cy = (x0 + x1) / 2.0, (y0 + y1) / 2.0
    hw, hh = (x1 - x0) * inner_fraction / 2.0, (y1 - y0) * inner_fraction / 2.0
    sx = depth_m.shape[-1] / intrinsics.width_px
    c0 = max(0, math.floor((cx - hw) * sx))
    c1 = min(depth_m.shape[-1], max(c0 + 1, math.ceil((cx + hw) * sx)))
    if depth_m.ndim == 1:
        values = depth_m[c0:c1]
    elif depth_m.ndim == 2:
        sy = depth_m.shape[0] / intrinsics.height_px
        r0 = max(0, math.floor((cy - hh) * sy))
        r1 = min(depth_m.shape[0], max(r0 + 1, math.ceil((cy + hh) * sy)))
        values = depth_m[r0:r1, c0:c1]
    else:
        raise ValueError(f"depth must be (H, W) or (W,), got shape {depth_m.shape}")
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
) -> tuple[tuple[float, float], ...]:
    """Map-frame points [m] of the object's visible surface: at ``columns`` columns across
    the inner part of the box, the median depth of the column within the box, kept when
    it is within ``tolerance_m`` of the box's depth (not the wall behind, not an
    occluder in front). The hull of such points over the views is the footprint estimate."""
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
        col: Box = (u, box_px[1], u, box_px[3])
        out.append(project_box(col, z, intrinsics, pose))
    return tuple(out)

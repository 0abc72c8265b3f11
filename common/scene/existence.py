"""The existence belief of an object prototype: is it really there? (beyond the paper)

The paper keeps every detection above the confidence threshold (eq. 4) and trusts a
prototype seen once. A VLM also names objects that are not in the image (hallucinations:
POPE, CHAIR), and each such answer becomes a prototype. Here every prototype carries the
log-odds ℓ = log(P(real) / P(not real)) of a binary Bayes filter, as an occupancy grid
cell does (Moravec & Elfes 1985), updated once per analysed keyframe:

- **hit**: a detection of its category above the threshold fused into it:
  ℓ += ``hit_log_odds`` (a new prototype starts at logit(``first_belief``)) when the
  detection lies within ``hit_radius_m`` of the prototype's footprint, else
  ``far_hit_log_odds``: eq. 4 merges detections up to 2.5 m apart, and two
  hallucinations of one category anywhere in a room (a VLM's room-typical "arm chair"
  in a bedroom, twice in a few seconds) are not rare; the same place again is;
- **miss**: the camera saw the prototype's position and reported no detection of its
  category at any confidence: ℓ += log(1 - p_d(z)), p_d(z) = ``p_detect_near``
  exp(-max(0, z - ``detect_near_m``) / ``detect_scale_m``), z the z-depth [m] of the
  position, times a ramp from 0 at ``view_min_m`` to 1 at ``full_view_m`` (a camera
  0.9 m up with a 63° vertical field of view sees an object on the floor whole only from
  about 1.5 m; at a dwell's 0.6 m a VLM sees a part of a fridge door and is rarely sure).
  "Saw" means: z in [``view_min_m``, ``view_range_m``], the bearing inside the
  horizontal field of view less ``fov_margin_deg``, and the depth image clear in front
  of the position: along its column, between the horizon and the row where the floor at
  z-depth z meets the image, the median depth is at least z - ``occlusion_tolerance_m``
  (no nearer surface hides it). The likelihood of a miss when the object is absent is
  taken as 1 (hallucinations are rare per frame and per category), so a miss divides
  the odds by 1 / (1 - p_d);
- **named as a look-alike**: a detection of a look-alike category (``NEAR_CATEGORIES``,
  the confusions a detector is known to make: a desk lamp for a floor lamp) fused into
  a prototype within ``lookalike_radius_m`` of this one, and none of this category:
  the detector looked at the spot and called it the other thing. ℓ += log(1 -
  ``p_detect_near``) at any distance (the spot was in view, whole enough to be named).
  Without it, a desk lamp named "floor lamp" twice among thirty sightings stays a
  confirmed floor lamp while the robot dwells 0.6 m from it, nearer than a miss counts;
- no evidence otherwise (out of view, occluded, or a same-category detection below the
  threshold: it may be this object).

ℓ is clipped to ±``log_odds_limit``. A prototype is *confirmed* at belief ≥
``confirm_at`` and *retired* below ``retire_below``; a retired prototype takes no more
detections (a later detection there starts a new prototype) and is kept, flagged, in the
scene graph. With the defaults a one-off hallucination (belief 0.6) is retired after
four looks from 1.5 m without a detection, and confirmed by one more detection; a real
object reported on a third of the looks still gains on average (2.0/3 - 0.69 x 2/3).

Pure functions; positions in metres in the map frame, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from common.msgs import CameraIntrinsics, Pose2D
from common.scene.labels import NEAR_CATEGORIES
from common.scene.params import VerificationParams


def logit(p: float) -> float:
    """log(p / (1 - p))."""
    return math.log(p / (1.0 - p))


def probability(log_odds: float) -> float:
    """The probability of log-odds ``log_odds``."""
    return 1.0 / (1.0 + math.exp(-log_odds))


def initial_log_odds(params: VerificationParams) -> float:
    """ℓ of a prototype made by its first detection above the threshold."""
    return clip(logit(params.first_belief), params)


def clip(log_odds: float, params: VerificationParams) -> float:
    limit = params.log_odds_limit
    return max(-limit, min(limit, log_odds))


def detection_probability(z_m: float, params: VerificationParams) -> float:
    """p_d(z): the robot's model of the chance that a real object in view at z-depth
    ``z_m`` [m] is reported above the confidence threshold (0 below ``view_min_m``,
    rising linearly to ``full_view_m``: nearer, only part of the object is in the image)."""
    span = params.full_view_m - params.view_min_m
    whole = 1.0 if span <= 0 else min(1.0, max(0.0, (z_m - params.view_min_m) / span))
    beyond = max(0.0, z_m - params.detect_near_m)
    return params.p_detect_near * whole * math.exp(-beyond / params.detect_scale_m)


def miss_log_odds(z_m: float, params: VerificationParams) -> float:
    """The (negative) log-odds of a keyframe that saw the position at z-depth ``z_m`` and
    did not report the object."""
    return math.log(max(1e-6, 1.0 - detection_probability(z_m, params)))


def hit_log_odds(gap_m: float, params: VerificationParams) -> float:
    """The log-odds of a detection fused into a prototype ``gap_m`` [m] from its
    footprint (module docstring)."""
    return params.hit_log_odds if gap_m <= params.hit_radius_m else params.far_hit_log_odds


def lookalike_log_odds(params: VerificationParams) -> float:
    """The (negative) log-odds of a keyframe that named the prototype's spot as a
    look-alike category (module docstring)."""
    return math.log(max(1e-6, 1.0 - params.p_detect_near))


def named_as_lookalike(
    category: str,
    x_m: float,
    y_m: float,
    detected: Sequence[tuple[str, float, float]],
    radius_m: float,
) -> bool:
    """Whether one of the keyframe's ``detected`` prototypes (category, x, y [m]) is of a
    look-alike of ``category`` within ``radius_m`` of (x, y)."""
    if radius_m <= 0.0:
        return False
    near = NEAR_CATEGORIES.get(category, ())
    return any(
        (c in near or category in NEAR_CATEGORIES.get(c, ()))
        and math.hypot(x - x_m, y - y_m) <= radius_m
        for c, x, y in detected
    )


def seen_depth_m(
    x_m: float,
    y_m: float,
    pose: Pose2D,
    depth_m: npt.NDArray[np.floating],
    intrinsics: CameraIntrinsics,
    camera_height_m: float,
    params: VerificationParams,
) -> float | None:
    """The z-depth [m] of (x, y) when the keyframe taken at ``pose`` saw that position
    (see the module docstring), else ``None``. ``depth_m`` is (H, W) or a (W,) row."""
    dx, dy = x_m - pose.x_m, y_m - pose.y_m
    c, s = math.cos(pose.yaw_rad), math.sin(pose.yaw_rad)
    z = dx * c + dy * s  # ahead
    right = dx * s - dy * c
    if z < params.view_min_m or z > params.view_range_m:
        return None
    bearing = math.atan2(-right, z)
    half_fov = math.atan2(intrinsics.width_px / 2.0, intrinsics.fx_px)
    if abs(bearing) > half_fov - math.radians(params.fov_margin_deg):
        return None
    u = intrinsics.cx_px + intrinsics.fx_px * right / z
    width = depth_m.shape[-1]
    col = int(u * width / intrinsics.width_px)
    c0, c1 = max(0, col - 1), min(width, col + 2)
    if c0 >= c1:
        return None
    if depth_m.ndim == 1:
        values = np.asarray(depth_m[c0:c1], dtype=np.float64)
    else:
        height = depth_m.shape[0]
        sy = height / intrinsics.height_px
        horizon = intrinsics.cy_px * sy
        floor_row = (intrinsics.cy_px + intrinsics.fy_px * camera_height_m / z) * sy
        r0 = max(0, int(horizon))
        r1 = min(height, max(r0 + 1, int(floor_row)))
        values = np.asarray(depth_m[r0:r1, c0:c1], dtype=np.float64).ravel()
    values = np.where(np.isnan(values), 0.0, values)
    if values.size == 0:
        return None
    if float(np.median(values)) < z - params.occlusion_tolerance_m:
        return None  # a nearer surface hides the position
    return z

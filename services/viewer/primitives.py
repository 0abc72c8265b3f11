"""Small builders of Foxglove geometry in the map frame: poses from planar poses, colours,
timestamps from stamps [s], and the text and shapes every view module uses."""

from __future__ import annotations

import colorsys
import hashlib
import math

from foxglove.messages import (
    Color,
    CylinderPrimitive,
    Point3,
    Pose,
    Quaternion,
    TextPrimitive,
    Timestamp,
    Vector3,
)

#: Height above the floor [m] of flat shapes (discs), so that they sit over the grid.
FLOOR_Z_M = 0.01


def timestamp(stamp_s: float) -> Timestamp:
    """A Foxglove timestamp from a stamp [s] (sim time in lockstep, wall time in real time);
    negative or non-finite stamps become 0."""
    if not math.isfinite(stamp_s) or stamp_s < 0.0:
        return Timestamp(0, 0)
    sec = int(stamp_s)
    return Timestamp(sec, min(999_999_999, round((stamp_s - sec) * 1e9)))


def yaw_quaternion(yaw_rad: float) -> Quaternion:
    """The rotation by ``yaw_rad`` about z."""
    return Quaternion(x=0.0, y=0.0, z=math.sin(yaw_rad / 2.0), w=math.cos(yaw_rad / 2.0))


def pose(x_m: float, y_m: float, yaw_rad: float = 0.0, z_m: float = 0.0) -> Pose:
    """A pose in the map frame from a planar pose."""
    return Pose(position=Vector3(x=x_m, y=y_m, z=z_m), orientation=yaw_quaternion(yaw_rad))


def point(x_m: float, y_m: float, z_m: float = 0.0) -> Point3:
    return Point3(x=x_m, y=y_m, z=z_m)


def rgba(r: float, g: float, b: float, a: float = 1.0) -> Color:
    return Color(r=r, g=g, b=b, a=a)


def name_colour(name: str, alpha: float = 1.0) -> Color:
    """A stable, saturated colour for a category or room type (the same name, the same
    colour, in every run and on every machine)."""
    hue = int.from_bytes(hashlib.sha1(name.encode()).digest()[:2], "big") / 65536.0
    r, g, b = colorsys.hsv_to_rgb(hue, 0.75, 0.95)
    return rgba(r, g, b, alpha)


def confidence_alpha(confidence: float) -> float:
    """Opacity for a confidence in [0, 1]: 0.25 (barely sure) to 1 (sure)."""
    return 0.25 + 0.75 * min(1.0, max(0.0, confidence))


def label(
    x_m: float, y_m: float, z_m: float, text: str, colour: Color | None = None
) -> TextPrimitive:
    """A billboard text of constant screen size at (x, y, z)."""
    return TextPrimitive(
        pose=pose(x_m, y_m, 0.0, z_m),
        billboard=True,
        font_size=13.0,
        scale_invariant=True,
        color=colour or rgba(1.0, 1.0, 1.0, 1.0),
        text=text,
    )


def disc(
    x_m: float, y_m: float, radius_m: float, colour: Color, height_m: float = 0.02
) -> CylinderPrimitive:
    """A flat disc of ``radius_m`` on the floor."""
    d = 2.0 * max(radius_m, 0.0)
    return CylinderPrimitive(
        pose=pose(x_m, y_m, 0.0, FLOOR_Z_M + height_m / 2.0),
        size=Vector3(x=d, y=d, z=height_m),
        bottom_scale=1.0,
        top_scale=1.0,
        color=colour,
    )

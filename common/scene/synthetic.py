"""Synthetic camera frames: flat-coloured boxes for given instances, the truth embedded.

The smallest frame that exercises perception and the VLM stub without the simulator
(tests, ``coexplore vlm probe`` when no world is available). Depth is a constant wall
with each instance's box at its distance.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
import numpy.typing as npt
from PIL import Image, ImageDraw

from common.world.frame_truth import FrameTruth, VisibleInstance, encode_png


def _colour(name: str) -> tuple[int, int, int]:
    digest = hashlib.sha256(name.encode()).digest()
    return (64 + digest[0] % 160, 64 + digest[1] % 160, 64 + digest[2] % 160)


def synthetic_png(truth: FrameTruth, width_px: int = 320, height_px: int = 240) -> bytes:
    """A PNG with one filled rectangle per instance (farthest first) and ``truth`` embedded."""
    image = Image.new("RGB", (width_px, height_px), (200, 196, 188))
    draw = ImageDraw.Draw(image)
    draw.rectangle((0, height_px // 2, width_px, height_px), fill=(150, 130, 110))
    for inst in sorted(truth.instances, key=lambda i: -i.distance_m):
        x0, y0, x1, y1 = inst.box_px
        draw.rectangle((x0, y0, max(x0, x1 - 1), max(y0, y1 - 1)), fill=_colour(inst.category))
    return encode_png(image, truth)


def synthetic_depth(
    truth: FrameTruth, width_px: int = 320, height_px: int = 240, wall_m: float = 5.0
) -> npt.NDArray[np.float32]:
    """An (H, W) depth image: ``wall_m`` everywhere, each box at its instance's distance
    (nearest in front)."""
    depth = np.full((height_px, width_px), wall_m, dtype=np.float32)
    for inst in sorted(truth.instances, key=lambda i: -i.distance_m):
        x0, y0, x1, y1 = inst.box_px
        depth[y0:y1, x0:x1] = inst.distance_m
    return depth


def instance_box(
    bearing_rad: float,
    depth_m: float,
    width_m: float,
    fx_px: float,
    cx_px: float,
    height_px: int = 240,
) -> tuple[int, int, int, int]:
    """The pixel box of an object ``width_m`` wide whose centre is at ``bearing_rad`` (left
    positive) and z-depth ``depth_m`` in front of a pinhole camera (vertical extent: the
    lower half of the image)."""
    u = cx_px - fx_px * math.tan(bearing_rad)
    half = fx_px * width_m / (2.0 * depth_m)
    return (round(u - half), height_px // 3, round(u + half), height_px - 10)


def example_truth() -> FrameTruth:
    """A living-room view with a sofa, a tv stand and a television."""
    return FrameTruth(
        room_type="living room",
        instances=(
            VisibleInstance("Sofa|2|0", "sofa", (30, 110, 150, 220), 1.0, 2.0),
            VisibleInstance("TVStand|2|1", "tv stand", (190, 140, 290, 210), 0.9, 3.0),
            VisibleInstance("Television|2|2", "television", (200, 90, 280, 140), 0.8, 3.1),
        ),
    )

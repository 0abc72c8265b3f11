"""What the VLM says about one keyframe (paper §IV-A): the room type h of the image and the
objects in view, each with a box in pixels of the original image and a confidence."""

from __future__ import annotations

from dataclasses import dataclass

from common.scene.boxes import Box


@dataclass(frozen=True)
class ImageDetection:
    """An object as the VLM named it, with its box ``(x0, y0, x1, y1)`` in pixels of the
    transmitted image (origin top-left) and its confidence in [0, 1]."""

    label: str
    box_px: Box
    confidence: float


@dataclass(frozen=True)
class FrameAnalysis:
    """The VLM's answer for one keyframe."""

    room_type: str
    detections: tuple[ImageDetection, ...]

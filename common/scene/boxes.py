"""Box coordinates of VLM answers and the Qwen resize arithmetic (paper §IV-A).

Qwen2.5-VL sees an image resized by its processor's ``smart_resize`` (both sides rounded
to multiples of 28, the area kept within [min_pixels, max_pixels]) and writes boxes in
absolute pixels of that resized image. Qwen3-VL writes boxes as 0-1000 relative
coordinates. Both are mapped here to and from pixels of the original image; boxes are
``(x0, y0, x1, y1)`` with the origin at the top-left.
"""

from __future__ import annotations

import math

from common.scene.params import BoxMode

Box = tuple[float, float, float, float]

#: Qwen's processors refuse images more elongated than this.
MAX_ASPECT_RATIO = 200.0


def _round_by(value: float, factor: int) -> int:
    return round(value / factor) * factor


def _floor_by(value: float, factor: int) -> int:
    return math.floor(value / factor) * factor


def _ceil_by(value: float, factor: int) -> int:
    return math.ceil(value / factor) * factor


def smart_resize(
    height_px: int,
    width_px: int,
    factor: int = 28,
    min_pixels: int = 4 * 28 * 28,
    max_pixels: int = 16384 * 28 * 28,
) -> tuple[int, int]:
    """(height, width) of the image as Qwen2.5-VL's processor resizes it: each side a
    multiple of ``factor``, aspect ratio kept as nearly as possible, area within
    [min_pixels, max_pixels]."""
    if height_px <= 0 or width_px <= 0:
        raise ValueError(f"image size must be positive, got {height_px}x{width_px}")
    if max(height_px, width_px) / min(height_px, width_px) > MAX_ASPECT_RATIO:
        raise ValueError(f"aspect ratio above {MAX_ASPECT_RATIO}: {height_px}x{width_px}")
    h_bar = max(factor, _round_by(height_px, factor))
    w_bar = max(factor, _round_by(width_px, factor))
    if h_bar * w_bar > max_pixels:
        beta = math.sqrt(height_px * width_px / max_pixels)
        h_bar = max(factor, _floor_by(height_px / beta, factor))
        w_bar = max(factor, _floor_by(width_px / beta, factor))
    elif h_bar * w_bar < min_pixels:
        beta = math.sqrt(min_pixels / (height_px * width_px))
        h_bar = _ceil_by(height_px * beta, factor)
        w_bar = _ceil_by(width_px * beta, factor)
    return h_bar, w_bar


def _clip(box: Box, width_px: float, height_px: float) -> Box:
    x0, y0, x1, y1 = box
    x0, x1 = sorted((min(max(x0, 0.0), width_px), min(max(x1, 0.0), width_px)))
    y0, y1 = sorted((min(max(y0, 0.0), height_px), min(max(y1, 0.0), height_px)))
    return (x0, y0, x1, y1)


def model_scale(
    mode: BoxMode, width_px: int, height_px: int, factor: int, min_pixels: int, max_pixels: int
) -> tuple[float, float]:
    """The extent (x, y) of the model's coordinate frame for an image of this size."""
    if mode == "norm1000":
        return (1000.0, 1000.0)
    h_bar, w_bar = smart_resize(height_px, width_px, factor, min_pixels, max_pixels)
    return (float(w_bar), float(h_bar))


def to_image_px(
    box: Box,
    mode: BoxMode,
    width_px: int,
    height_px: int,
    factor: int = 28,
    min_pixels: int = 4 * 28 * 28,
    max_pixels: int = 16384 * 28 * 28,
) -> Box:
    """A box in the model's coordinates mapped to pixels of the original image (clipped
    to the image, corners sorted)."""
    sx, sy = model_scale(mode, width_px, height_px, factor, min_pixels, max_pixels)
    x0, y0, x1, y1 = box
    mapped = (x0 * width_px / sx, y0 * height_px / sy, x1 * width_px / sx, y1 * height_px / sy)
    return _clip(mapped, float(width_px), float(height_px))


def from_image_px(
    box: Box,
    mode: BoxMode,
    width_px: int,
    height_px: int,
    factor: int = 28,
    min_pixels: int = 4 * 28 * 28,
    max_pixels: int = 16384 * 28 * 28,
) -> tuple[int, int, int, int]:
    """A box in original pixels as the model writes it (integers, as Qwen does)."""
    sx, sy = model_scale(mode, width_px, height_px, factor, min_pixels, max_pixels)
    x0, y0, x1, y1 = _clip(box, float(width_px), float(height_px))
    return (
        round(x0 * sx / width_px),
        round(y0 * sy / height_px),
        round(x1 * sx / width_px),
        round(y1 * sy / height_px),
    )

"""Ground truth embedded in a rendered camera frame, for the VLM stub only.

The simulator renders what the camera sees and writes, into a PNG text chunk of the same
image, the instances that are visible with their pixel boxes. The VLM stub reads it back
and answers from it through its error model; perception never reads it (to perception a
frame is just an image, as from a real camera).
"""

from __future__ import annotations

import io
import json
from dataclasses import asdict, dataclass

from PIL import Image, PngImagePlugin

#: Name of the PNG ``tEXt`` chunk that carries the truth.
PNG_TEXT_KEY = "coexplore-truth"


@dataclass(frozen=True)
class VisibleInstance:
    """An object instance in view: its box in pixels of the PNG, [x0, y0, x1, y1) with
    the origin at the top-left; the fraction of its silhouette that is not occluded; the
    range from the camera to its nearest visible point (m)."""

    instance_id: str
    category: str
    box_px: tuple[int, int, int, int]
    visible_fraction: float
    distance_m: float


@dataclass(frozen=True)
class FrameTruth:
    """The true room type at the camera and the visible instances."""

    room_type: str
    instances: tuple[VisibleInstance, ...]


class FrameTruthMissing(ValueError):
    """The image carries no (valid) ground-truth chunk."""


def encode_png(rgb: Image.Image, truth: FrameTruth | None) -> bytes:
    """PNG bytes of ``rgb``; with ``truth`` embedded as a text chunk when given."""
    info = PngImagePlugin.PngInfo()
    if truth is not None:
        info.add_text(PNG_TEXT_KEY, json.dumps(asdict(truth), separators=(",", ":")))
    buffer = io.BytesIO()
    rgb.save(buffer, format="PNG", pnginfo=info, compress_level=1)
    return buffer.getvalue()


def decode_truth(png: bytes) -> FrameTruth:
    """The ground truth of a frame made by :func:`encode_png`."""
    try:
        with Image.open(io.BytesIO(png)) as image:
            text = image.text.get(PNG_TEXT_KEY) if hasattr(image, "text") else None
    except Exception as exc:  # Pillow raises many types on a broken image
        raise FrameTruthMissing(f"not a readable image: {exc}") from exc
    if text is None:
        raise FrameTruthMissing("the image has no ground-truth chunk")
    try:
        raw = json.loads(text)
        instances = tuple(
            VisibleInstance(
                instance_id=str(item["instance_id"]),
                category=str(item["category"]),
                box_px=(
                    int(item["box_px"][0]),
                    int(item["box_px"][1]),
                    int(item["box_px"][2]),
                    int(item["box_px"][3]),
                ),
                visible_fraction=float(item["visible_fraction"]),
                distance_m=float(item["distance_m"]),
            )
            for item in raw["instances"]
        )
        return FrameTruth(room_type=str(raw["room_type"]), instances=instances)
    except (KeyError, TypeError, ValueError, IndexError) as exc:
        raise FrameTruthMissing(f"malformed ground-truth chunk: {exc}") from exc

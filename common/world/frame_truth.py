"""Ground truth embedded in a rendered camera frame, for the VLM stub only.

The simulator renders what the camera sees and writes, into a PNG text chunk of the same
image, the instances that are visible with their pixel boxes. The VLM stub reads it back
and answers from it through its error model; perception never reads it (to perception a
frame is just an image, as from a real camera).
"""

from __future__ import annotations

import io
import json
import struct
import zlib
from dataclasses import asdict, dataclass
from functools import lru_cache

from PIL import Image, PngImagePlugin

#: Name of the PNG ``tEXt`` chunk that carries the truth.
PNG_TEXT_KEY = "coexplore-truth"
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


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


def _chunk(kind: bytes, data: bytes) -> bytes:
    return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))


@lru_cache(maxsize=8)
def _blank_idat(width_px: int, height_px: int) -> bytes:
    """The compressed pixel data of an all-black RGB image (each row: filter byte 0)."""
    return zlib.compress(bytes((3 * width_px + 1) * height_px), 9)


def blank_png(width_px: int, height_px: int, truth: FrameTruth | None) -> bytes:
    """A black RGB PNG of the given size carrying ``truth`` as :func:`encode_png` does:
    a frame for a reader of the truth only (the VLM stub), made without drawing or
    compressing pixels. The same truth reads back from it as from the rendered frame."""
    if width_px < 1 or height_px < 1:
        raise ValueError(f"image size {width_px}x{height_px}")
    header = struct.pack(">IIBBBBB", width_px, height_px, 8, 2, 0, 0, 0)
    parts = [_PNG_SIGNATURE, _chunk(b"IHDR", header)]
    if truth is not None:
        text = json.dumps(asdict(truth), separators=(",", ":"))
        keyword = PNG_TEXT_KEY.encode("latin-1")
        parts.append(_chunk(b"tEXt", keyword + b"\0" + text.encode("latin-1")))
    parts += [_chunk(b"IDAT", _blank_idat(width_px, height_px)), _chunk(b"IEND", b"")]
    return b"".join(parts)


def decode_truth(png: bytes) -> FrameTruth:
    """The ground truth of a frame made by :func:`encode_png`."""
    try:
        with Image.open(io.BytesIO(png)) as image:
            # ``info`` holds the chunks before the pixels, where encode_png puts the
            # truth; ``text`` would decode the whole image to look after them.
            text = image.info.get(PNG_TEXT_KEY)
            if text is None and hasattr(image, "text"):
                text = image.text.get(PNG_TEXT_KEY)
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

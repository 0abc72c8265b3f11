"""``coexplore vlm probe --url URL [--image FILE] [--model M]``: check a VLM server.

Sends one camera frame (``--image``, else a frame the simulator rendered in the two-room
house, shipped with the package) with the keyframe question perception asks, and the
L_rel question for one category, through the same client perception uses; prints what
came back and how it was read. Exit status 0 when both answers were readable.
"""

from __future__ import annotations

import argparse
import asyncio
import base64
import io
import json
import logging
import sys
import time
from pathlib import Path

from PIL import Image

from common.scene.params import VlmParams
from common.settings import Settings
from services.perception.node import add_model_arguments
from services.perception.vlm_client import VlmClient, VlmUnavailable

PROBE_FRAME = Path(__file__).with_name("probe_frame.json")


def probe_frame() -> tuple[bytes, str]:
    """(image bytes, media type) of the frame shipped with the package."""
    data = json.loads(PROBE_FRAME.read_text())
    return base64.b64decode(data["png_base64"]), str(data["media_type"])


def _load_image(path: str | None) -> tuple[bytes, str, int, int]:
    if path is None:
        image, media_type = probe_frame()
    else:
        image = Path(path).read_bytes()
        media_type = ""
    with Image.open(io.BytesIO(image)) as decoded:
        width, height = decoded.size
        fmt = (decoded.format or "PNG").lower()
    if not media_type:
        if fmt not in ("png", "jpeg"):
            raise ValueError(f"{path}: send a PNG or JPEG image, not {fmt}")
        media_type = f"image/{fmt}"
    return image, media_type, width, height


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="coexplore vlm", description="probe an OpenAI-compatible VLM server"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    probe = sub.add_parser("probe", help="send one frame to a VLM server and print the answer")
    probe.add_argument("--url", required=True, help="base URL up to /v1, e.g. http://gpu:8000/v1")
    probe.add_argument("--image", help="PNG or JPEG to send (default: a simulator frame)")
    probe.add_argument("--model", help="model name (default: the server's first model)")
    probe.add_argument("--api-key", help="sent as a bearer token")
    add_model_arguments(probe)
    probe.add_argument("--category", default="fridge", help="category for the L_rel question")
    probe.add_argument("--timeout-s", type=float, default=120.0, help="per-request timeout")
    probe.add_argument("--raw", action="store_true", help="also print the raw answer text")
    return parser


async def _probe(args: argparse.Namespace) -> int:
    base = Settings().vlm.model_dump()
    base.update(
        url=args.url,
        retries=0,
        timeout_s=args.timeout_s,
        frame_deadline_s=args.timeout_s * 2,
        breaker_failures=100,
    )
    for field, value in (
        ("api_key", args.api_key),
        ("box_mode", args.box_mode),
        ("server", args.server),
        ("model", args.model),
    ):
        if value is not None:
            base[field] = value
    image, media_type, width, height = _load_image(args.image)
    async with VlmClient(VlmParams.model_validate(base)) as client:
        try:
            models = await client.list_models()
            print(f"server models: {', '.join(models) or '(none listed)'}")
        except VlmUnavailable as exc:
            models = []
            print(f"server models: unavailable ({exc})")
        params = client.params
        model = params.model or (models[0] if models else "default")
        print(f"model {model!r}, dialect {params.server}, boxes {params.box_mode}")
        print(f"sending a {width}x{height} {media_type} frame ({len(image)} bytes)")
        start = time.monotonic()
        analysis = await client.analyze_frame(image, width, height, media_type)
        elapsed = time.monotonic() - start
        ok = analysis is not None
        if analysis is None:
            print(f"keyframe answer: FAILED after {elapsed:.2f} s: {client.last_error}")
        else:
            print(
                f"keyframe answer in {elapsed:.2f} s: room type {analysis.room_type!r}, "
                f"{len(analysis.detections)} objects (boxes in pixels of the image sent)"
            )
            for det in analysis.detections:
                x0, y0, x1, y1 = det.box_px
                mark = "" if det.confidence >= 0.65 else "   (below 0.65: dropped)"
                print(
                    f"  {det.label:<24} conf {det.confidence:.2f}  "
                    f"box [{x0:.0f}, {y0:.0f}, {x1:.0f}, {y1:.0f}]{mark}"
                )
        if client.counters["items_dropped"]:
            print(
                f"  {client.counters['items_dropped']} answer items unreadable or outside the "
                "image: is --box-mode right for this model?"
            )
        if args.raw and client.last_content:
            print("raw answer:\n" + client.last_content)
        start = time.monotonic()
        related = await client.related_categories(args.category)
        elapsed = time.monotonic() - start
        if related is None:
            ok = False
            print(f"L_rel({args.category}): FAILED after {elapsed:.2f} s: {client.last_error}")
        else:
            print(f"L_rel({args.category}) in {elapsed:.2f} s: {', '.join(related) or '(empty)'}")
        if args.raw and client.last_content:
            print("raw answer:\n" + client.last_content)
        counts = {k: v for k, v in sorted(client.counters.items()) if v}
        print(f"counters: {counts}")
    return 0 if ok else 1


def main(argv: list[str]) -> int:
    """``coexplore vlm ...``."""
    args = _parser().parse_args(argv)
    # failures are printed with their reason; the client's log lines would repeat them
    logging.getLogger("services.perception").setLevel(logging.ERROR)
    try:
        return asyncio.run(_probe(args))
    except (OSError, ValueError) as exc:
        print(f"coexplore vlm probe: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""An OpenAI-compatible chat-completions server that answers like a VLM (ARCHITECTURE.md §1).

Endpoints: ``POST /v1/chat/completions`` (non-streaming), ``GET /v1/models``,
``GET /health``. A request with an image (a base64 data URI in an ``image_url`` part) is a
keyframe question: the stub reads the ground truth the simulator embedded in the PNG and
answers through :mod:`services.vlm_stub.error_model`. A text-only request is the L_rel
question: the category is read from the prompt
(:func:`common.scene.vlm_schema.parse_related_category`)
and answered from ProcTHOR's object-room co-occurrence.

Structured output is honoured in every dialect the client may send: ``response_format``
``{"type": "json_schema", "json_schema": {"schema": ...}}`` (OpenAI, vLLM, SGLang, Ollama,
llama.cpp), ``{"type": "json_object", "schema": ...}`` (llama.cpp), and the top-level
``guided_json`` / ``structured_outputs.json`` (vLLM) or ``json_schema`` (llama.cpp). The
answer is checked against the schema; without one it comes, as from a chatty model, inside
a markdown fence (``fence_without_schema``).
"""

from __future__ import annotations

import asyncio
import base64
import binascii
import contextlib
import hashlib
import io
import json
import logging
import socket
from collections.abc import Iterator
from dataclasses import asdict
from typing import Any

import uvicorn
from PIL import Image
from starlette.applications import Starlette
from starlette.requests import Request
from starlette.responses import JSONResponse
from starlette.routing import Route

from common.scene.boxes import from_image_px
from common.scene.cooccurrence import (
    RoomPrior,
    find_annotations,
    load_room_prior,
    related_categories,
)
from common.scene.labels import LabelMatcher
from common.scene.params import VlmStubParams
from common.scene.vlm_schema import parse_related_category
from common.world.frame_truth import FrameTruth, FrameTruthMissing, decode_truth
from services.vlm_stub.error_model import (
    StubAnswer,
    answer_frame,
    false_positive_table,
    latency_s,
    request_rng,
)
from services.vlm_stub.schema_check import validate

log = logging.getLogger(__name__)


class BadRequest(ValueError):
    """A request the server answers with HTTP 400."""


def _error(status: int, message: str, kind: str = "invalid_request_error") -> JSONResponse:
    return JSONResponse({"error": {"message": message, "type": kind, "code": status}}, status)


def requested_schema(body: dict[str, Any]) -> dict[str, Any] | None:
    """The JSON schema a request constrains the answer to, in any supported dialect."""
    fmt = body.get("response_format")
    if isinstance(fmt, dict):
        kind = fmt.get("type")
        if kind == "json_schema":
            spec = fmt.get("json_schema")
            if not isinstance(spec, dict) or not isinstance(spec.get("schema"), dict):
                raise BadRequest("response_format json_schema needs json_schema.schema")
            schema: dict[str, Any] = spec["schema"]
            return schema
        if kind == "json_object":
            inner = fmt.get("schema")
            return inner if isinstance(inner, dict) else {"type": "object"}
        if kind not in (None, "text"):
            raise BadRequest(f"unsupported response_format type {kind!r}")
    for key in ("guided_json", "json_schema"):
        value = body.get(key)
        if isinstance(value, dict):
            return value
        if isinstance(value, str):
            parsed: dict[str, Any] = json.loads(value)
            return parsed
    structured = body.get("structured_outputs")
    if isinstance(structured, dict) and isinstance(structured.get("json"), dict):
        nested: dict[str, Any] = structured["json"]
        return nested
    return None


def _parts(body: dict[str, Any]) -> tuple[list[str], list[bytes]]:
    """Texts and decoded images of the request's user and system messages."""
    messages = body.get("messages")
    if not isinstance(messages, list) or not messages:
        raise BadRequest("messages must be a non-empty list")
    texts: list[str] = []
    images: list[bytes] = []
    for message in messages:
        if not isinstance(message, dict):
            raise BadRequest("each message must be an object")
        content = message.get("content")
        if isinstance(content, str):
            texts.append(content)
            continue
        if not isinstance(content, list):
            continue
        for part in content:
            if not isinstance(part, dict):
                continue
            if part.get("type") == "text" and isinstance(part.get("text"), str):
                texts.append(part["text"])
            elif part.get("type") == "image_url":
                ref = part.get("image_url")
                url = ref.get("url") if isinstance(ref, dict) else ref
                if not isinstance(url, str) or not url.startswith("data:") or "," not in url:
                    raise BadRequest("image_url must be a base64 data URI")
                header, data = url.split(",", 1)
                if ";base64" not in header:
                    raise BadRequest("image_url data URI must be base64")
                try:
                    images.append(base64.b64decode(data, validate=True))
                except (binascii.Error, ValueError) as exc:
                    raise BadRequest(f"image_url is not valid base64: {exc}") from exc
    return texts, images


def keyframe_json(
    answer: StubAnswer, width_px: int, height_px: int, params: VlmStubParams
) -> dict[str, Any]:
    """The keyframe answer as the model writes it (boxes in the model's coordinates)."""
    objects = [
        {
            "label": d.label,
            "bbox_2d": list(
                from_image_px(
                    d.box_px,
                    params.box_mode,
                    width_px,
                    height_px,
                    params.resize_factor_px,
                    params.min_pixels,
                    params.max_pixels,
                )
            ),
            "confidence": d.confidence,
        }
        for d in answer.detections
    ]
    return {"room_type": answer.room_type, "objects": objects}


class StubModel:
    """The stub's answers, independent of HTTP (the app is a thin shell around it)."""

    def __init__(self, params: VlmStubParams, prior: RoomPrior | None = None) -> None:
        self.params = params
        self.prior = (
            prior
            if prior is not None
            else load_room_prior(find_annotations(params.placement_annotations_path))
        )
        self._false_positives = false_positive_table(self.prior)
        self._matcher = LabelMatcher([*self.prior.categories, *self.prior.room_types])

    def answer_image(self, png: bytes, rng_content: bytes) -> tuple[dict[str, Any], float]:
        """(answer JSON, simulated latency) for a keyframe image."""
        rng = request_rng(self.params.seed, rng_content)
        try:
            with Image.open(io.BytesIO(png)) as image:
                width_px, height_px = image.size
        except Exception as exc:  # Pillow raises many types on a broken image
            raise BadRequest(f"image cannot be decoded: {exc}") from exc
        try:
            truth = decode_truth(png)
        except FrameTruthMissing as exc:
            log.info("frame without ground truth (%s): answering nothing seen", exc)
            truth = FrameTruth(room_type="unknown", instances=())
        answer = answer_frame(truth, width_px, height_px, self.params, self._false_positives, rng)
        return keyframe_json(answer, width_px, height_px, self.params), latency_s(self.params, rng)

    def answer_related(self, texts: list[str]) -> dict[str, Any]:
        """The L_rel answer for the category named in the prompt."""
        category = None
        for text in texts:
            category = parse_related_category(text) or category
        if category is None:
            return {"related": []}
        canonical = self._matcher.canonical(category)
        return {"related": list(related_categories(self.prior, canonical, self.params.related_max))}


def _image_identity(png: bytes) -> str:
    """What an image is to the stub: the ground truth it carries (the stub reads nothing
    else), or its bytes' digest when it has none."""
    try:
        return json.dumps(asdict(decode_truth(png)), separators=(",", ":"))
    except FrameTruthMissing:
        return "sha256:" + hashlib.sha256(png).hexdigest()


def _without_pixels(value: Any, images: Iterator[bytes]) -> Any:
    """``value`` (a request's messages) with each image data URI, in request order,
    replaced by the identity of the decoded image ``images`` yields for it."""
    if isinstance(value, dict):
        if value.get("type") == "image_url":
            return {"type": "image_url", "image": _image_identity(next(images, b""))}
        return {k: _without_pixels(v, images) for k, v in value.items()}
    if isinstance(value, list):
        return [_without_pixels(v, images) for v in value]
    return value


def _content_hash(body: dict[str, Any], images: list[bytes]) -> bytes:
    """The seed material of a request's answer: the request with every image replaced by
    what it shows to the stub, so that a frame rendered with pixels and a blank frame
    with the same ground truth get the same answer (the benchmark path's frames)."""
    material = {k: body.get(k) for k in ("messages", "response_format", "model")}
    material["messages"] = _without_pixels(material["messages"], iter(images))
    return hashlib.sha256(json.dumps(material, sort_keys=True, default=str).encode()).digest()


def create_app(params: VlmStubParams, prior: RoomPrior | None = None) -> Starlette:
    """The stub's ASGI application."""
    model = StubModel(params, prior)

    async def models(_: Request) -> JSONResponse:
        return JSONResponse(
            {
                "object": "list",
                "data": [
                    {"id": params.model, "object": "model", "created": 0, "owned_by": "coexplore"}
                ],
            }
        )

    async def health(_: Request) -> JSONResponse:
        return JSONResponse({"status": "ok"})

    async def chat(request: Request) -> JSONResponse:
        try:
            body = await request.json()
        except (json.JSONDecodeError, UnicodeDecodeError):
            return _error(400, "body is not JSON")
        if not isinstance(body, dict):
            return _error(400, "body must be a JSON object")
        try:
            if body.get("stream"):
                raise BadRequest("streaming is not supported by the stub")
            schema = requested_schema(body)
            texts, images = _parts(body)
            digest = _content_hash(body, images)
            delay_s = 0.0
            if images:
                answer, delay_s = model.answer_image(images[-1], digest)
            else:
                answer = model.answer_related(texts)
        except BadRequest as exc:
            return _error(400, str(exc))
        except json.JSONDecodeError as exc:
            return _error(400, f"schema is not JSON: {exc}")
        if schema is not None:
            problems = validate(answer, schema)
            if problems:
                return _error(
                    400, "the answer cannot satisfy the schema: " + "; ".join(problems[:5])
                )
            content = json.dumps(answer)
        else:
            text = json.dumps(answer, indent=2)
            fenced = (
                request_rng(params.seed, digest + b"fence").random() < params.fence_without_schema
            )
            content = f"```json\n{text}\n```" if fenced else text
        if delay_s > 0:
            await asyncio.sleep(delay_s)
        prompt_tokens = sum(len(t.split()) for t in texts) + 256 * len(images)
        completion_tokens = max(1, len(content) // 4)
        return JSONResponse(
            {
                "id": "chatcmpl-" + digest.hex()[:24],
                "object": "chat.completion",
                "created": 0,
                "model": str(body.get("model") or params.model),
                "choices": [
                    {
                        "index": 0,
                        "message": {"role": "assistant", "content": content},
                        "finish_reason": "stop",
                    }
                ],
                "usage": {
                    "prompt_tokens": prompt_tokens,
                    "completion_tokens": completion_tokens,
                    "total_tokens": prompt_tokens + completion_tokens,
                },
            }
        )

    return Starlette(
        routes=[
            Route("/v1/chat/completions", chat, methods=["POST"]),
            Route("/v1/models", models, methods=["GET"]),
            Route("/health", health, methods=["GET"]),
        ]
    )


async def serve(params: VlmStubParams, stop: asyncio.Event | None = None) -> None:
    """Serve the stub on ``params.host:params.port`` until ``stop`` is set (or forever)."""
    running = await start(params)
    try:
        await (stop.wait() if stop is not None else asyncio.Event().wait())
    finally:
        await running.stop()


class _Server(uvicorn.Server):
    """uvicorn without its signal handlers: the process owner decides when to stop."""

    @contextlib.contextmanager
    def capture_signals(self) -> Iterator[None]:
        yield


class RunningStub:
    """A stub listening on a socket; ``url`` ends in ``/v1``."""

    def __init__(
        self, server: uvicorn.Server, task: asyncio.Task[None], sock: socket.socket
    ) -> None:
        self._server = server
        self._task = task
        self.host, self.port = sock.getsockname()[:2]

    @property
    def url(self) -> str:
        return f"http://{self.host}:{self.port}/v1"

    async def stop(self) -> None:
        self._server.should_exit = True
        await self._task


async def start(params: VlmStubParams, prior: RoomPrior | None = None) -> RunningStub:
    """Start the stub in the running loop. The socket listens when this returns (port 0
    picks a free port), so requests sent at once wait in its backlog, never fail."""
    # proto IPPROTO_TCP: asyncio sets TCP_NODELAY only on such sockets; without it every
    # answer waits ~40 ms for a delayed ACK (Nagle)
    family = socket.AF_INET6 if ":" in params.host else socket.AF_INET
    sock = socket.socket(family, socket.SOCK_STREAM, socket.IPPROTO_TCP)
    sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    try:
        sock.bind((params.host, params.port))
        sock.listen(128)
    except OSError:
        sock.close()
        raise
    config = uvicorn.Config(
        create_app(params, prior),
        log_level="warning",
        lifespan="off",
        access_log=False,
    )
    server = _Server(config)
    task = asyncio.create_task(server.serve(sockets=[sock]))
    return RunningStub(server, task, sock)

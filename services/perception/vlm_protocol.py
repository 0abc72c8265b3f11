"""Chat-completions requests and answers for the two VLM questions (paper §IV-A); pure.

Requests follow the OpenAI chat-completions API that vLLM, SGLang, llama.cpp's
``llama-server`` and Ollama's ``/v1`` expose: the image as a base64 data URI in an
``image_url`` part, ``temperature`` 0 and a fixed ``seed``, and structured output through
``response_format``:

- ``openai``, ``vllm``, ``sglang``, ``ollama``: ``{"type": "json_schema", "json_schema":
  {"name", "schema", "strict"}}`` (vLLM >= 0.6 through xgrammar/guidance; Ollama >= 0.5
  compiles it to a grammar; vLLM's older ``guided_json`` extra field was removed in 0.12);
- ``llamacpp``: ``{"type": "json_object", "schema": ...}``, which every ``llama-server``
  release with a schema-to-grammar converter accepts (recent ones take ``json_schema``
  too, some reject it together with a grammar).

Answers are read from ``choices[0].message.content``. Models that think aloud or ignore
the constraint are repaired where it is safe: ``<think>`` blocks and markdown fences
removed, the first balanced JSON object cut out of surrounding prose, trailing commas
dropped, Python-style literals (single quotes, ``True``) read with ``ast.literal_eval``.
Anything else is rejected with a reason; items of an answer that are malformed (no box,
a label that is not text, ...) are dropped one by one.
"""

from __future__ import annotations

import ast
import base64
import json
import math
import re
from dataclasses import dataclass
from typing import Any

from common.scene.boxes import to_image_px
from common.scene.detections import FrameAnalysis, ImageDetection
from common.scene.params import VlmParams
from common.scene.vlm_schema import (
    BOX_HINTS,
    KEYFRAME_SCHEMA_NAME,
    RELATED_SCHEMA_NAME,
    SYSTEM_PROMPT,
    keyframe_prompt,
    keyframe_schema,
    related_prompt,
    related_schema,
)


class MalformedAnswer(ValueError):
    """An answer that cannot be read safely; the message is the reason."""


@dataclass(frozen=True)
class Parsed:
    """A JSON object read from a model's text and how it was obtained."""

    value: dict[str, Any]
    repairs: tuple[str, ...] = ()


def _response_format(params: VlmParams, name: str, schema: dict[str, Any]) -> dict[str, Any]:
    if params.server == "llamacpp":
        return {"type": "json_object", "schema": schema}
    return {"type": "json_schema", "json_schema": {"name": name, "schema": schema, "strict": True}}


def _body(
    params: VlmParams, content: str | list[dict[str, Any]], name: str, schema: dict[str, Any]
) -> dict[str, Any]:
    return {
        "model": params.model,
        "messages": [
            {"role": "system", "content": SYSTEM_PROMPT},
            {"role": "user", "content": content},
        ],
        "temperature": 0,
        "seed": 0,
        "max_tokens": params.max_tokens,
        "stream": False,
        "response_format": _response_format(params, name, schema),
    }


def keyframe_request(
    params: VlmParams, image: bytes, media_type: str = "image/png"
) -> dict[str, Any]:
    """The request body asking for the room type and the objects of one image."""
    uri = f"data:{media_type};base64," + base64.b64encode(image).decode("ascii")
    content: list[dict[str, Any]] = [
        {"type": "image_url", "image_url": {"url": uri}},
        {"type": "text", "text": keyframe_prompt(BOX_HINTS[params.box_mode], params.max_objects)},
    ]
    return _body(params, content, KEYFRAME_SCHEMA_NAME, keyframe_schema(params.max_objects))


def related_request(params: VlmParams, category: str) -> dict[str, Any]:
    """The request body asking for the related categories L_rel of ``category``."""
    return _body(
        params,
        related_prompt(category, params.max_related),
        RELATED_SCHEMA_NAME,
        related_schema(params.max_related),
    )


def message_content(response: Any) -> str:
    """The assistant text of a chat-completions response body."""
    if not isinstance(response, dict):
        raise MalformedAnswer("response is not a JSON object")
    if "choices" not in response and ("error" in response or response.get("object") == "error"):
        detail = response.get("error", response.get("message"))
        raise MalformedAnswer(f"server error: {str(detail)[:200]}")
    choices = response.get("choices")
    if not isinstance(choices, list) or not choices or not isinstance(choices[0], dict):
        raise MalformedAnswer("response has no choices")
    message = choices[0].get("message")
    if not isinstance(message, dict):
        raise MalformedAnswer("choice has no message")
    content = message.get("content")
    if isinstance(content, list):
        content = "".join(
            str(p.get("text", ""))
            for p in content
            if isinstance(p, dict) and p.get("type") == "text"
        )
    if not isinstance(content, str) or not content.strip():
        reason = choices[0].get("finish_reason")
        raise MalformedAnswer(f"empty content (finish_reason {reason!r})")
    return content


_THINK = re.compile(r"<think>.*?</think>", re.DOTALL)
_FENCE = re.compile(r"```(?:json|JSON)?\s*\n?(.*?)```", re.DOTALL)
_TRAILING_COMMA = re.compile(r",\s*([}\]])")


def _balanced_object(text: str) -> str | None:
    """The first ``{...}`` of ``text`` with balanced braces outside strings."""
    start = text.find("{")
    if start < 0:
        return None
    depth = 0
    quote: str | None = None
    escaped = False
    for i in range(start, len(text)):
        ch = text[i]
        if quote is not None:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == quote:
                quote = None
            continue
        if ch in "\"'":
            quote = ch
        elif ch == "{":
            depth += 1
        elif ch == "}":
            depth -= 1
            if depth == 0:
                return text[start : i + 1]
    return None


def _reject_constant(name: str) -> Any:
    raise ValueError(f"non-finite number {name}")


def _loads(text: str) -> Any:
    return json.loads(text, parse_constant=_reject_constant)


def parse_json_object(text: str) -> Parsed:
    """The JSON object in a model's text, repaired where safe (see the module docstring)."""
    repairs: list[str] = []
    candidate = text.strip()
    if "<think>" in candidate:
        candidate = _THINK.sub("", candidate).strip()
        repairs.append("think")
    try:
        value = _loads(candidate)
    except ValueError:
        value = None
    if not isinstance(value, dict):
        fence = _FENCE.search(candidate)
        if fence is not None:
            candidate = fence.group(1).strip()
            repairs.append("fence")
        cut = _balanced_object(candidate)
        if cut is None:
            raise MalformedAnswer("no complete JSON object in the answer (truncated?)")
        if cut != candidate:
            repairs.append("surrounding text")
        candidate = cut
        try:
            value = _loads(candidate)
        except ValueError:
            value = None
    if not isinstance(value, dict):
        fixed = _TRAILING_COMMA.sub(r"\1", candidate)
        try:
            value = _loads(fixed)
            repairs.append("trailing comma")
        except ValueError:
            value = None
    if not isinstance(value, dict):
        try:
            literal = ast.literal_eval(_TRAILING_COMMA.sub(r"\1", candidate))
        except (ValueError, SyntaxError, MemoryError, RecursionError) as exc:
            raise MalformedAnswer(f"not JSON: {type(exc).__name__}: {str(exc)[:80]}") from exc
        value = json.loads(json.dumps(literal, default=str)) if isinstance(literal, dict) else None
        repairs.append("python literal")
    if not isinstance(value, dict):
        raise MalformedAnswer("the answer is not a JSON object")
    return Parsed(value, tuple(repairs))


def _number(value: Any) -> float | None:
    if isinstance(value, bool):
        return None
    if isinstance(value, (int, float)):
        number = float(value)
    elif isinstance(value, str):
        try:
            number = float(value.strip().rstrip("%"))
        except ValueError:
            return None
    else:
        return None
    return number if math.isfinite(number) else None


_BOX_KEYS = ("bbox_2d", "bbox", "box", "box_2d")
_LABEL_KEYS = ("label", "name", "category", "object")


@dataclass(frozen=True)
class KeyframeReading:
    """A keyframe answer read: the analysis and why items were dropped."""

    analysis: FrameAnalysis
    dropped: tuple[str, ...]
    repairs: tuple[str, ...]


def read_keyframe_answer(
    text: str, params: VlmParams, width_px: int, height_px: int
) -> KeyframeReading:
    """The room type and detections (boxes in original image pixels) of an answer."""
    parsed = parse_json_object(text)
    value = parsed.value
    room = value.get("room_type", value.get("room"))
    room_type = room.strip() if isinstance(room, str) and room.strip() else "unknown"
    items = value.get("objects", value.get("detections"))
    if not isinstance(items, list):
        raise MalformedAnswer("no list of objects")
    detections: list[ImageDetection] = []
    dropped: list[str] = []
    for item in items:
        if not isinstance(item, dict):
            dropped.append("item is not an object")
            continue
        label = next((item[k] for k in _LABEL_KEYS if k in item), None)
        if not isinstance(label, str) or not label.strip():
            dropped.append("no label")
            continue
        raw_box = next((item[k] for k in _BOX_KEYS if k in item), None)
        coords = [_number(v) for v in raw_box] if isinstance(raw_box, list) else []
        if len(coords) != 4 or any(c is None for c in coords):
            dropped.append(f"bad box for {label!r}")
            continue
        confidence = _number(item.get("confidence", item.get("score")))
        if confidence is None:
            dropped.append(f"no confidence for {label!r}")
            continue
        if 1.0 < confidence <= 100.0:
            confidence /= 100.0
        if not 0.0 <= confidence <= 1.0:
            dropped.append(f"confidence {confidence} out of range for {label!r}")
            continue
        x0, y0, x1, y1 = (float(c) for c in coords if c is not None)
        box = to_image_px(
            (x0, y0, x1, y1),
            params.box_mode,
            width_px,
            height_px,
            params.resize_factor_px,
            params.min_pixels,
            params.max_pixels,
        )
        if box[2] - box[0] < 1.0 or box[3] - box[1] < 1.0:
            dropped.append(f"empty box for {label!r}")
            continue
        detections.append(ImageDetection(label.strip(), box, confidence))
    return KeyframeReading(
        FrameAnalysis(room_type, tuple(detections)), tuple(dropped), parsed.repairs
    )


def read_related_answer(text: str, max_related: int) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(related categories, repairs) of an L_rel answer; duplicates and non-text dropped."""
    parsed = parse_json_object(text)
    items = parsed.value.get("related")
    if not isinstance(items, list):
        raise MalformedAnswer("no list 'related'")
    out: list[str] = []
    for item in items:
        if isinstance(item, str) and item.strip() and item.strip() not in out:
            out.append(item.strip())
    return tuple(out[:max_related]), parsed.repairs

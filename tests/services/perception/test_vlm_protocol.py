"""Requests in each server's dialect; answers of each server's shape read and repaired."""

from __future__ import annotations

import base64
import json
from pathlib import Path
from typing import Any

import pytest

from common.scene.params import VlmParams
from services.perception.vlm_protocol import (
    MalformedAnswer,
    keyframe_request,
    message_content,
    parse_json_object,
    read_keyframe_answer,
    read_related_answer,
    related_request,
)

FIXTURES = Path(__file__).resolve().parents[2] / "fixtures" / "vlm"


def _fixture(name: str) -> Any:
    return json.loads((FIXTURES / name).read_text())


def test_keyframe_request_openai_shape() -> None:
    params = VlmParams(model="qwen", box_mode="pixels")
    body = keyframe_request(params, b"\x89PNG")
    assert body["temperature"] == 0
    assert body["stream"] is False
    user = body["messages"][-1]
    image = user["content"][0]
    assert image["type"] == "image_url"
    assert (
        image["image_url"]["url"]
        == "data:image/png;base64," + base64.b64encode(b"\x89PNG").decode()
    )
    assert "in pixels of the image" in user["content"][1]["text"]
    fmt = body["response_format"]
    assert fmt["type"] == "json_schema"
    assert fmt["json_schema"]["schema"]["required"] == ["room_type", "objects"]


@pytest.mark.parametrize("server", ["openai", "vllm", "sglang", "ollama"])
def test_json_schema_dialects(server: str) -> None:
    body = related_request(VlmParams(server=server), "fridge")
    assert body["response_format"]["type"] == "json_schema"
    assert isinstance(body["messages"][-1]["content"], str)
    assert 'Category: "fridge"' in body["messages"][-1]["content"]


def test_llamacpp_dialect() -> None:
    body = related_request(VlmParams(server="llamacpp"), "fridge")
    assert body["response_format"]["type"] == "json_object"
    assert body["response_format"]["schema"]["required"] == ["related"]


def _sofa(reading_objects: list[Any]) -> Any:
    return min(reading_objects, key=lambda d: d.box_px[0])


@pytest.mark.parametrize(
    ("name", "mode", "repairs"),
    [
        ("vllm_keyframe_pixels.json", "pixels", ()),
        ("sglang_keyframe_norm1000.json", "norm1000", ()),
        ("llamacpp_keyframe_think_norm1000.json", "norm1000", ("think",)),
        ("ollama_keyframe_fenced_pixels.json", "pixels", ("fence",)),
        ("openai_content_parts.json", "norm1000", ()),
    ],
)
def test_keyframe_answers_of_each_server(name: str, mode: str, repairs: tuple[str, ...]) -> None:
    params = VlmParams(box_mode=mode)
    reading = read_keyframe_answer(message_content(_fixture(name)), params, 320, 240)
    assert reading.analysis.room_type == "living room"
    assert len(reading.analysis.detections) == 3
    assert set(repairs) <= set(reading.repairs)
    sofa = _sofa(list(reading.analysis.detections))
    # the true sofa box is (30, 110, 150, 220) in the 320x240 frame
    for got, want in zip(sofa.box_px, (30, 110, 150, 220), strict=True):
        assert got == pytest.approx(want, abs=1.5)


def test_python_literal_answer_is_repaired() -> None:
    params = VlmParams(box_mode="pixels")
    content = message_content(_fixture("ollama_keyframe_python_literal_pixels.json"))
    reading = read_keyframe_answer(content, params, 320, 240)
    assert "python literal" in reading.repairs
    assert [d.label for d in reading.analysis.detections] == ["couch", "television"]


def test_truncated_answer_is_rejected() -> None:
    content = message_content(_fixture("llamacpp_truncated.json"))
    with pytest.raises(MalformedAnswer, match="truncated"):
        read_keyframe_answer(content, VlmParams(), 320, 240)


def test_error_body_is_rejected() -> None:
    with pytest.raises(MalformedAnswer, match="server error"):
        message_content(_fixture("vllm_error_404.json"))


def test_related_answer_deduplicated() -> None:
    related, repairs = read_related_answer(message_content(_fixture("vllm_related.json")), 8)
    assert related == ("kitchen", "microwave", "kitchen counter", "stove", "Kitchen", "oven")
    assert repairs == ()


@pytest.mark.parametrize(
    ("text", "repair"),
    [
        ('{"a": 1}', None),
        ('Sure! {"a": 1} Hope that helps.', "surrounding text"),
        ('```json\n{"a": 1,}\n```', "trailing comma"),
        ("{'a': 1}", "python literal"),
        ('<think>{"b": 2}</think>{"a": 1}', "think"),
        ('{"a": 1, "s": "brace } inside"} tail', "surrounding text"),
    ],
)
def test_json_repairs(text: str, repair: str | None) -> None:
    parsed = parse_json_object(text)
    assert parsed.value["a"] == 1
    if repair is None:
        assert parsed.repairs == ()
    else:
        assert repair in parsed.repairs


@pytest.mark.parametrize(
    "text",
    ["", "no json here", '{"a": [1, 2', '["a", "b"]', '{"a": NaN}', "{'a': __import__('os')}"],
)
def test_json_rejections(text: str) -> None:
    with pytest.raises(MalformedAnswer):
        parse_json_object(text)


def test_bad_items_dropped_one_by_one() -> None:
    answer = {
        "room_type": "kitchen",
        "objects": [
            {"label": "fridge", "bbox_2d": [0, 0, 500, 1000], "confidence": 0.9},
            {"label": "", "bbox_2d": [0, 0, 10, 10], "confidence": 0.9},
            {"label": "toaster", "bbox_2d": [0, 0, 10], "confidence": 0.9},
            {"label": "kettle", "bbox_2d": [0, 0, 10, 10]},
            {"label": "mug", "bbox_2d": [5, 5, 5, 9], "confidence": 0.9},
            {"label": "pan", "bbox_2d": ["10", 10, 200, 200], "confidence": "85%"},
            "stove",
        ],
    }
    reading = read_keyframe_answer(json.dumps(answer), VlmParams(), 320, 240)
    assert [d.label for d in reading.analysis.detections] == ["fridge", "pan"]
    assert reading.analysis.detections[0].box_px == (0.0, 0.0, 160.0, 240.0)
    assert reading.analysis.detections[1].confidence == pytest.approx(0.85)
    assert len(reading.dropped) == 5

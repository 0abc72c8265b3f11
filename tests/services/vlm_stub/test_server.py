"""The stub speaks the chat-completions API over real HTTP and honours structured output."""

from __future__ import annotations

import argparse
import asyncio
import base64
import json
from collections.abc import AsyncIterator
from typing import Any

import httpx
import pytest

from common.scene.boxes import smart_resize
from common.scene.params import VlmStubParams
from common.scene.synthetic import example_truth, synthetic_png
from common.scene.vlm_schema import (
    keyframe_prompt,
    keyframe_schema,
    related_prompt,
    related_schema,
)
from common.settings import Settings
from services.vlm_stub import node, server
from services.vlm_stub.schema_check import validate


@pytest.fixture
async def stub() -> AsyncIterator[server.RunningStub]:
    params = VlmStubParams(
        port=0,
        p_detect_near=1.0,
        detect_scale_m=1e6,
        occlusion_exponent=0.0,
        false_positive_rate=0.0,
        box_jitter_frac=0.0,
    )
    running = await server.start(params)
    yield running
    await running.stop()


def _image_body(
    png: bytes, response_format: dict[str, Any] | None = None, **extra: Any
) -> dict[str, Any]:
    uri = "data:image/png;base64," + base64.b64encode(png).decode()
    body: dict[str, Any] = {
        "model": "any",
        "temperature": 0,
        "messages": [
            {
                "role": "user",
                "content": [
                    {"type": "image_url", "image_url": {"url": uri}},
                    {"type": "text", "text": keyframe_prompt("in pixels")},
                ],
            }
        ],
        **extra,
    }
    if response_format is not None:
        body["response_format"] = response_format
    return body


def _json_schema(schema: dict[str, Any]) -> dict[str, Any]:
    return {"type": "json_schema", "json_schema": {"name": "x", "schema": schema, "strict": True}}


async def test_models_and_health(stub: server.RunningStub) -> None:
    async with httpx.AsyncClient(base_url=stub.url) as client:
        models = (await client.get("/models")).json()
        assert models["object"] == "list"
        assert models["data"][0]["id"] == "qwen-vl-stub"
        assert (await client.get(stub.url.removesuffix("/v1") + "/health")).json() == {
            "status": "ok"
        }


@pytest.mark.parametrize(
    "dialect",
    [
        {"response_format": "json_schema"},
        {"response_format": "json_object"},
        {"guided_json": True},
        {"structured_outputs": True},
        {"json_schema_top": True},
    ],
)
async def test_keyframe_answer_in_every_dialect(
    stub: server.RunningStub, dialect: dict[str, Any]
) -> None:
    schema = keyframe_schema()
    png = synthetic_png(example_truth())
    if dialect.get("response_format") == "json_schema":
        body = _image_body(png, _json_schema(schema))
    elif dialect.get("response_format") == "json_object":
        body = _image_body(png, {"type": "json_object", "schema": schema})
    elif "guided_json" in dialect:
        body = _image_body(png, guided_json=schema)
    elif "structured_outputs" in dialect:
        body = _image_body(png, structured_outputs={"json": schema})
    else:
        body = _image_body(png, json_schema=schema)
    async with httpx.AsyncClient(base_url=stub.url) as client:
        response = await client.post("/chat/completions", json=body)
    assert response.status_code == 200, response.text
    data = response.json()
    assert data["object"] == "chat.completion"
    answer = json.loads(data["choices"][0]["message"]["content"])
    assert validate(answer, schema) == []
    assert answer["room_type"] in (
        "living room",
        "lounge",
        "family room",
        "kitchen",
        "bedroom",
        "bathroom",
        "sitting room",
        "livingroom",
        "den",
        "tv room",
    )
    assert len(answer["objects"]) == 3
    # default boxes are 0-1000 normalised: the sofa spans x 30..150 of 320 px
    xs = sorted(o["bbox_2d"][0] for o in answer["objects"])
    assert xs[0] == pytest.approx(30 / 320 * 1000, abs=40)


async def test_same_request_same_answer(stub: server.RunningStub) -> None:
    body = _image_body(synthetic_png(example_truth()), _json_schema(keyframe_schema()))
    async with httpx.AsyncClient(base_url=stub.url) as client:
        first = (await client.post("/chat/completions", json=body)).json()
        second = (await client.post("/chat/completions", json=body)).json()
    assert first["choices"] == second["choices"]


async def test_without_schema_the_answer_is_fenced(stub: server.RunningStub) -> None:
    body = _image_body(synthetic_png(example_truth()))
    async with httpx.AsyncClient(base_url=stub.url) as client:
        content = (await client.post("/chat/completions", json=body)).json()["choices"][0][
            "message"
        ]["content"]
    assert content.startswith("```json\n") and content.endswith("\n```")
    assert "objects" in json.loads(content[8:-4])


async def test_pixel_boxes_are_in_resized_image_pixels() -> None:
    params = VlmStubParams(
        port=0,
        box_mode="pixels",
        p_detect_near=1.0,
        box_jitter_frac=0.0,
        detect_scale_m=1e6,
        occlusion_exponent=0.0,
        false_positive_rate=0.0,
    )
    running = await server.start(params)
    try:
        body = _image_body(synthetic_png(example_truth()), _json_schema(keyframe_schema()))
        async with httpx.AsyncClient(base_url=running.url) as client:
            content = (await client.post("/chat/completions", json=body)).json()
    finally:
        await running.stop()
    answer = json.loads(content["choices"][0]["message"]["content"])
    h_bar, w_bar = smart_resize(240, 320)
    assert (h_bar, w_bar) == (252, 308)
    sofa = min(answer["objects"], key=lambda o: o["bbox_2d"][0])
    assert sofa["bbox_2d"] == [
        round(30 * 308 / 320),
        round(110 * 252 / 240),
        round(150 * 308 / 320),
        round(220 * 252 / 240),
    ]


async def test_related_categories_from_cooccurrence(stub: server.RunningStub) -> None:
    body = {
        "model": "any",
        "messages": [{"role": "user", "content": related_prompt("refrigerator")}],
        "response_format": _json_schema(related_schema()),
    }
    async with httpx.AsyncClient(base_url=stub.url) as client:
        data = (await client.post("/chat/completions", json=body)).json()
    related = json.loads(data["choices"][0]["message"]["content"])["related"]
    assert related[0] == "kitchen"
    assert "microwave" in related


async def test_bad_requests_are_400(stub: server.RunningStub) -> None:
    async with httpx.AsyncClient(base_url=stub.url) as client:
        assert (await client.post("/chat/completions", content=b"nope")).status_code == 400
        assert (await client.post("/chat/completions", json={"messages": []})).status_code == 400
        bad_uri = {
            "messages": [
                {
                    "role": "user",
                    "content": [
                        {"type": "image_url", "image_url": {"url": "data:image/png;base64,@@@"}}
                    ],
                }
            ]
        }
        assert (await client.post("/chat/completions", json=bad_uri)).status_code == 400
        impossible = _image_body(
            synthetic_png(example_truth()),
            _json_schema({"type": "object", "required": ["colour"]}),
        )
        response = await client.post("/chat/completions", json=impossible)
        assert response.status_code == 400
        assert "colour" in response.json()["error"]["message"]


async def test_frame_without_truth_sees_nothing(stub: server.RunningStub) -> None:
    import io

    from PIL import Image

    buffer = io.BytesIO()
    Image.new("RGB", (64, 48)).save(buffer, format="PNG")
    body = _image_body(buffer.getvalue(), _json_schema(keyframe_schema()))
    async with httpx.AsyncClient(base_url=stub.url) as client:
        data = (await client.post("/chat/completions", json=body)).json()
    answer = json.loads(data["choices"][0]["message"]["content"])
    assert answer["objects"] == []


async def test_node_serve_stops_on_event() -> None:
    parser = argparse.ArgumentParser()
    node.add_arguments(parser)
    args = parser.parse_args(["--port", "0", "--seed", "3"])
    params = node.build(Settings(), args)
    assert params.seed == 3 and params.port == 0
    stop = asyncio.Event()
    task = asyncio.create_task(node.serve(Settings(), args, stop))
    await asyncio.sleep(0)
    stop.set()
    assert await asyncio.wait_for(task, 10.0) == 0

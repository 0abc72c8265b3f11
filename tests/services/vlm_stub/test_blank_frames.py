"""The benchmark path's frames: a blank image with the rendered frame's depth and ground
truth gets exactly the stub's answer to the rendered frame, through the client's own
requests, over HTTP and in process alike."""

from __future__ import annotations

import httpx
import pytest

from common.scene.params import VlmParams, VlmStubParams
from common.world.frame_truth import blank_png, decode_truth
from common.world.load import load_house
from common.world.params import CameraParams
from services.perception.vlm_client import VlmClient
from services.sim_bridge.camera import Camera
from services.vlm_stub import server


def _views() -> list[tuple[float, float, float]]:
    house = load_house("generated", 3)
    s = house.start
    return [(s.x_m, s.y_m, s.yaw_rad + 0.7 * k) for k in range(9)]


def test_blank_frame_carries_the_same_truth_and_size() -> None:
    house = load_house("generated", 3)
    camera = Camera(house, CameraParams())
    for x, y, yaw in _views():
        drawn = camera.render(x, y, yaw)
        bare = camera.render(x, y, yaw, pixels=False)
        assert bare.rgb is None and drawn.rgb is not None
        assert bare.truth == drawn.truth
        assert (bare.depth_m == drawn.depth_m).all()
        assert (bare.object_index == drawn.object_index).all()
        assert decode_truth(camera.encode(bare)) == decode_truth(camera.encode(drawn))


def test_blank_png_rejects_an_empty_size() -> None:
    with pytest.raises(ValueError, match="image size"):
        blank_png(0, 10, None)


async def test_stub_answers_a_blank_frame_as_the_rendered_one() -> None:
    house = load_house("generated", 3)
    camera = Camera(house, CameraParams())
    stub = await server.start(VlmStubParams(port=0, seed=5))
    in_process = httpx.ASGITransport(app=server.create_app(VlmStubParams(seed=5)))
    params_http = VlmParams(url=stub.url, model="stub")
    params_asgi = VlmParams(url="http://stub.invalid/v1", model="stub")
    seen = 0
    try:
        async with (
            VlmClient(params_http) as over_http,
            VlmClient(params_asgi, transport=in_process) as direct,
        ):
            for x, y, yaw in _views():
                drawn = camera.encode(camera.render(x, y, yaw))
                bare = camera.encode(camera.render(x, y, yaw, pixels=False))
                answers = [
                    await over_http.analyze_frame(drawn, 320, 240),
                    await over_http.analyze_frame(bare, 320, 240),
                    await direct.analyze_frame(drawn, 320, 240),
                    await direct.analyze_frame(bare, 320, 240),
                ]
                assert all(a == answers[0] for a in answers), (x, y, yaw)
                assert answers[0] is not None
                seen += len(answers[0].detections)
            assert over_http.counters == direct.counters
    finally:
        await stub.stop()
    assert seen > 0  # the views show objects

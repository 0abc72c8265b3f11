"""The perception service on hand-built ticks, with the stub server in-process."""

from __future__ import annotations

import argparse
import asyncio
import math
from collections import Counter
from collections.abc import AsyncIterator
from pathlib import Path

import httpx
import pytest

from common import codec, keys
from common.bus.service import TickContext
from common.msgs import (
    CameraFrame,
    CameraIntrinsics,
    Header,
    KeyframeDetections,
    Message,
    NDArray,
    Pose2D,
    PoseStamped,
    SceneGraph,
    SnapshotRequest,
)
from common.scene.params import VlmParams, VlmStubParams
from common.scene.synthetic import instance_box, synthetic_depth, synthetic_png
from common.settings import Settings
from common.world.frame_truth import FrameTruth, VisibleInstance
from services.perception import node
from services.perception.vlm_client import VlmClient
from services.vlm_stub import server

ROBOT = "robot1"
FX = 160.0 / math.tan(math.radians(79.0) / 2.0)
K = CameraIntrinsics(width_px=320, height_px=240, fx_px=FX, fy_px=FX, cx_px=160.0, cy_px=120.0)
#: a fridge 2 m ahead of the origin, on the axis: at (2, 0) for a robot at the origin
FRIDGE = VisibleInstance("Fridge|2|0", "fridge", instance_box(0.0, 2.0, 0.7, FX, 160.0), 1.0, 2.0)


def _frame(tick: int, x_m: float, truth: FrameTruth) -> CameraFrame:
    header = Header(robot_id=ROBOT, stamp_s=tick * 0.1, seq=tick, tick=tick)
    shifted = FrameTruth(
        truth.room_type,
        tuple(
            VisibleInstance(
                i.instance_id, i.category, i.box_px, i.visible_fraction, i.distance_m - x_m
            )
            for i in truth.instances
        ),
    )
    return CameraFrame(
        header=header,
        pose=Pose2D(x_m=x_m, y_m=0.0, yaw_rad=0.0),
        rgb=synthetic_png(shifted),
        depth_m=NDArray.from_array(synthetic_depth(shifted)),
        intrinsics=K,
    )


def _ctx(tick: int, frame: CameraFrame | None) -> TickContext:
    inbox: dict[str, list[Message]] = {}
    if frame is not None:
        inbox[keys.camera(ROBOT)] = [frame]
        inbox[keys.pose(ROBOT)] = [PoseStamped(header=frame.header, pose=frame.pose)]
    return TickContext(
        robot_id=ROBOT,
        tick=tick,
        stamp_s=tick * 0.1,
        dt_s=0.1,
        inbox=inbox,
        counters=Counter(),
        _next_seq={},
    )


@pytest.fixture
async def stub_url() -> AsyncIterator[str]:
    stub = await server.start(
        VlmStubParams(
            port=0,
            p_detect_near=1.0,
            detect_scale_m=1e6,
            false_positive_rate=0.0,
            synonym_rate=0.5,
            near_category_rate=0.0,
            room_confusion_rate=0.0,
        )
    )
    yield stub.url
    await stub.stop()


async def test_keyframes_to_scene_graph(stub_url: str) -> None:
    settings = Settings()
    client = VlmClient(VlmParams(url=stub_url))
    service = node.PerceptionService(settings, ["fridge"], client)
    assert service.name == "perception"
    assert {i.key for i in service.inputs} == {keys.camera(ROBOT), keys.pose(ROBOT)}
    truth = FrameTruth("kitchen", (FRIDGE,))
    graphs: list[SceneGraph] = []
    boxes: list[KeyframeDetections] = []
    frames = 0
    for tick in range(12):
        # a frame every 3 ticks (0.3 s), the robot creeping forward 0.1 m per frame
        frame = _frame(tick, 0.1 * (tick // 3), truth) if tick % 3 == 0 else None
        frames += frame is not None
        ctx = _ctx(tick, frame)
        await service.on_tick(ctx)
        *seen, (key, message) = ctx.outbox
        assert key == keys.scene_graph(ROBOT)
        assert isinstance(message, SceneGraph)
        graphs.append(message)
        # an analysed keyframe also publishes the VLM's boxes for that frame
        for seen_key, detections in seen:
            assert seen_key == keys.detections(ROBOT)
            assert isinstance(detections, KeyframeDetections) and frame is not None
            assert detections.frame_seq == frame.header.seq
            boxes.append(detections)
        assert ctx.counters["frames_sent"] == service.client.counters["frames_sent"]
    await client.aclose()
    final = graphs[-1]
    assert final.related["fridge"][0] == "kitchen"
    (fridge,) = final.objects
    assert fridge.category == "fridge"
    # the visible face of the fridge is 2 m ahead of where the robot started
    assert math.hypot(fridge.x_m - 2.0, fridge.y_m) < 0.15
    assert fridge.times_seen == client.counters["frames_sent"] >= 2
    assert [r.room_type for r in final.rooms] == ["kitchen"]
    assert fridge.room_id == final.rooms[0].room_id
    assert service.health_detail() == ("ok", "")
    # the first frame is a keyframe; later ones only once the robot moved 0.15 m
    assert client.counters["frames_sent"] < frames
    assert len(boxes) == client.counters["frames_sent"]
    assert all(d.room_type for d in boxes)  # the raw answer; the room layer matches it
    labels = {b.label.lower() for d in boxes for b in d.detections if b.x1_px > b.x0_px}
    assert labels & {"fridge", "refrigerator"}, labels  # the VLM may name a synonym


async def test_snapshot_queryable(stub_url: str) -> None:
    client = VlmClient(VlmParams(url=stub_url))
    service = node.PerceptionService(Settings(), ["fridge"], client)
    await service.on_tick(_ctx(0, _frame(0, 0.0, FrameTruth("kitchen", (FRIDGE,)))))
    handler = service.queryables()[keys.scene_snapshot(ROBOT)]
    reply = codec.decode(await handler(codec.encode(SnapshotRequest(robot_id=ROBOT))), SceneGraph)
    assert [o.category for o in reply.objects] == ["fridge"]
    garbage = codec.decode(await handler(b"\x00junk"), SceneGraph)
    assert garbage.objects == reply.objects
    await client.aclose()


async def test_failing_vlm_degrades_but_publishes() -> None:
    def handler(request: httpx.Request) -> httpx.Response:
        return httpx.Response(503, text="overloaded")

    params = VlmParams(url="http://vlm.test/v1", retries=0, breaker_failures=2)
    client = VlmClient(params, transport=httpx.MockTransport(handler))
    service = node.PerceptionService(Settings(), ["fridge"], client, vocabulary=["fridge"])
    truth = FrameTruth("kitchen", (FRIDGE,))
    for tick in range(0, 30, 3):
        ctx = _ctx(tick, _frame(tick, 0.05 * tick, truth))
        await service.on_tick(ctx)
        ((_, graph),) = ctx.outbox
        assert isinstance(graph, SceneGraph) and graph.objects == ()
    status, detail = service.health_detail()
    assert status == "degraded"
    assert "L_rel" in detail or "breaker" in detail
    assert ctx.counters["frames_dropped"] >= 1
    assert ctx.counters["vlm_errors"] >= 2
    assert ctx.counters["breaker_rejected"] >= 1


def test_build_and_arguments(tmp_path: Path) -> None:
    parser = argparse.ArgumentParser()
    node.add_arguments(parser)
    args = parser.parse_args(
        [
            "--categories",
            "fridge, bed,fridge",
            "--vlm-url",
            "http://x:1/v1",
            "--box-mode",
            "pixels",
            "--server",
            "llamacpp",
        ]
    )
    service = node.build(Settings(), args)
    assert service.mission_categories == ("fridge", "bed")
    assert service.client.params.url == "http://x:1/v1"
    assert service.client.params.box_mode == "pixels"
    assert service.client.params.server == "llamacpp"
    mission = tmp_path / "m.yaml"
    mission.write_text(
        "name: laundry\nformula: F(wash & F bed) & G !sofa\natoms:\n"
        "  wash: {object: washing machine, dwell_s: 10}\n  bed: {object: bed}\n"
        "  sofa: {object: sofa}\n"
    )
    args = parser.parse_args(["--mission", str(mission)])
    assert node.mission_categories(args) == ("washing machine", "bed", "sofa")


async def test_a_hanging_vlm_cannot_hold_a_tick_beyond_the_frame_deadline() -> None:
    """The L_rel question and the keyframe's share one deadline per tick: two questions
    of 45 s each used to stall lockstep past its 60 s watermark timeout."""
    asked: list[str] = []

    async def hang(request: httpx.Request) -> httpx.Response:
        asked.append(request.url.path)
        await asyncio.sleep(30)
        raise AssertionError("never answered")

    vlm = Settings().vlm.model_copy(update={"frame_deadline_s": 0.3})
    settings = Settings().model_copy(update={"vlm": vlm})
    # The client's own deadline per question is longer than the tick's.
    client = VlmClient(
        VlmParams(url="http://vlm.test/v1", model="m", frame_deadline_s=0.5, retries=0),
        transport=httpx.MockTransport(hang),
    )
    service = node.PerceptionService(settings, ["fridge"], client)
    ctx = _ctx(0, _frame(0, 0.0, FrameTruth("kitchen", (FRIDGE,))))
    await service.on_tick(ctx)
    assert asked == ["/v1/chat/completions"]  # L_rel only: the keyframe was not asked
    assert ctx.counters["vlm_tick_deadline"] == 1
    assert [k for k, _ in ctx.outbox] == [keys.scene_graph(ROBOT)]
    await client.aclose()


async def test_a_restarted_perception_resumes_its_scene_graph(
    stub_url: str, tmp_path: Path
) -> None:
    settings = Settings(state_dir=str(tmp_path), episode_id="ep1")
    truth = FrameTruth("kitchen", (FRIDGE,))
    client = VlmClient(VlmParams(url=stub_url))
    service = node.PerceptionService(settings, ["fridge"], client)
    for tick in range(0, 30, 3):  # 3 s of frames: saved at 0 s and 2 s at least
        await service.on_tick(_ctx(tick, _frame(tick, 0.05 * tick, truth)))
    await client.aclose()
    before = service.builder.to_message(Header(robot_id=ROBOT, stamp_s=0, seq=0, tick=0))
    assert before.objects
    # A new process of the same episode (the first one was killed) finds the fridge again.
    reborn = node.PerceptionService(settings, ["fridge"], VlmClient(VlmParams(url=stub_url)))
    await reborn.on_tick(_ctx(31, None))  # it joins at 3.1 s: the saved graph is its past
    await reborn.client.aclose()
    after = reborn.builder.to_message(Header(robot_id=ROBOT, stamp_s=0, seq=0, tick=0))
    assert [o.category for o in after.objects] == [o.category for o in before.objects]
    assert after.related == before.related
    assert reborn.counters["keyframes"] >= 1
    # Another episode's state is not taken.
    other = Settings(state_dir=str(tmp_path), episode_id="ep2")
    fresh = node.PerceptionService(other, ["fridge"], VlmClient(VlmParams(url=stub_url)))
    await fresh.client.aclose()
    assert not fresh.builder.to_message(Header(robot_id=ROBOT, stamp_s=0, seq=0, tick=0)).objects
    # Nor the same episode id's when the clock starts again (a new episode).
    again = node.PerceptionService(settings, ["fridge"], VlmClient(VlmParams(url=stub_url)))
    await again.on_tick(_ctx(0, None))
    await again.client.aclose()
    assert not again.builder.to_message(Header(robot_id=ROBOT, stamp_s=0, seq=0, tick=0)).objects

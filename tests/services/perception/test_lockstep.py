"""Perception in lockstep over the in-memory bus with the stub over HTTP: the scene graph
does not depend on how fast the VLM answers."""

from __future__ import annotations

import asyncio
import math
from collections.abc import Sequence

from common import keys
from common.bus.memory import InMemoryNetwork
from common.bus.runtime import ServiceRuntime
from common.bus.service import Input, RequestHandler, TickContext
from common.msgs import CameraFrame, CameraIntrinsics, NDArray, Pose2D, PoseStamped, SceneGraph
from common.scene.params import VlmParams, VlmStubParams
from common.scene.synthetic import instance_box, synthetic_depth, synthetic_png
from common.settings import ClockParams, Settings
from common.world.frame_truth import FrameTruth, VisibleInstance
from services.perception.node import PerceptionService
from services.perception.vlm_client import VlmClient
from services.vlm_stub import server

SETTINGS = Settings(clock=ClockParams(watermark_timeout_s=20.0, participants=("perception",)))
ROBOT = SETTINGS.robot_id
FX = 160.0 / math.tan(math.radians(79.0) / 2.0)
K = CameraIntrinsics(width_px=320, height_px=240, fx_px=FX, fy_px=FX, cx_px=160.0, cy_px=120.0)
#: a sofa and a fridge at x = 3 m and 4 m, seen from a robot driving along the x axis
OBJECTS = (("Sofa|1|0", "sofa", 3.0, 0.6, 1.2), ("Fridge|2|0", "fridge", 4.0, -0.5, 0.7))


def _truth(x_m: float) -> FrameTruth:
    instances = []
    for instance_id, category, ox, oy, width in OBJECTS:
        z = ox - x_m
        if z > 0.5:
            box = instance_box(math.atan2(oy, z), z, width, FX, 160.0)
            instances.append(VisibleInstance(instance_id, category, box, 1.0, z))
    return FrameTruth("kitchen" if x_m > 2.0 else "living room", tuple(instances))


class ScriptedCamera:
    """A clock master that drives along x at 0.5 m/s and sends a frame every 0.3 s."""

    name = "sim_bridge"
    period_ticks = 1

    def __init__(self, ticks: int) -> None:
        self.ticks = ticks
        self.inputs: Sequence[Input] = ()

    def queryables(self) -> dict[str, RequestHandler]:
        return {}

    def health_detail(self) -> tuple[str, str]:
        return ("ok", "")

    async def on_tick(self, ctx: TickContext) -> None:
        pose = Pose2D(x_m=0.05 * ctx.tick, y_m=0.0, yaw_rad=0.0)
        key = keys.pose(ROBOT)
        ctx.publish(key, PoseStamped(header=ctx.header(key), pose=pose))
        if ctx.tick % 3 == 0:
            truth = _truth(pose.x_m)
            key = keys.camera(ROBOT)
            ctx.publish(
                key,
                CameraFrame(
                    header=ctx.header(key),
                    pose=pose,
                    rgb=synthetic_png(truth),
                    depth_m=NDArray.from_array(synthetic_depth(truth)),
                    intrinsics=K,
                ),
            )
        ctx.final = ctx.tick + 1 >= self.ticks


async def _episode(latency_mean_s: float) -> SceneGraph:
    stub = await server.start(
        VlmStubParams(port=0, latency_mean_s=latency_mean_s, latency_std_s=latency_mean_s / 2)
    )
    client = VlmClient(VlmParams(url=stub.url))
    perception = PerceptionService(SETTINGS, ["fridge"], client)
    net = InMemoryNetwork()
    runtimes = [
        ServiceRuntime(ScriptedCamera(40), net.bus(), SETTINGS),
        ServiceRuntime(perception, net.bus(), SETTINGS),
    ]
    try:
        results = await asyncio.wait_for(asyncio.gather(*(r.run() for r in runtimes)), 60)
    finally:
        await client.aclose()
        await stub.stop()
    assert all(r.final for r in results)
    assert results[1].counters["frames_sent"] >= 5
    return perception.snapshot()


async def test_scene_graph_is_independent_of_vlm_latency() -> None:
    fast = await _episode(0.0)
    slow = await _episode(0.01)
    assert fast.objects == slow.objects
    assert fast.rooms == slow.rooms
    assert fast.related == slow.related
    categories = {o.category for o in fast.objects}
    assert "fridge" in categories or "sofa" in categories
    assert fast.related["fridge"][0] == "kitchen"

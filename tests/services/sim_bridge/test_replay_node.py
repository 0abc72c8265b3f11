"""sim_bridge --replay: a recorded run played open loop drives a fresh mapping service to
exactly the grid messages of the original run."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from common import codec, keys
from common.bus.memory import InMemoryNetwork
from common.bus.runtime import ServiceRuntime
from common.msgs import Message
from common.settings import ClockParams, Settings
from common.world.fixtures import two_room_house
from services.mapping.node import MappingService
from services.sim_bridge.node import SimBridgeService, is_replayed
from services.sim_bridge.recording import read_recording, replay
from services.viewer.recorder import record

SETTINGS = Settings(
    clock=ClockParams(max_sim_time_s=2.0, participants=("mapping",), watermark_timeout_s=20)
)
ROBOT = SETTINGS.robot_id


async def _grids(net: InMemoryNetwork) -> tuple[list[bytes], asyncio.Task[None]]:
    out: list[bytes] = []
    sub = net.bus().subscribe(keys.grid(ROBOT))

    async def collect() -> None:
        async for sample in sub:
            out.append(sample.payload)

    return out, asyncio.create_task(collect())


async def test_replay_reproduces_the_map(tmp_path: Path, caplog: pytest.LogCaptureFixture) -> None:
    caplog.set_level("INFO", logger="services.sim_bridge.node")
    path = tmp_path / "run.mcap"
    net = InMemoryNetwork()
    original, collector = await _grids(net)
    stop = asyncio.Event()
    recorder = asyncio.create_task(record(net.bus(), path, ROBOT, stop=stop))
    await asyncio.sleep(0)  # let the recorder subscribe before the first tick
    sim = SimBridgeService(SETTINGS, two_room_house())
    runtimes = [
        ServiceRuntime(sim, net.bus(), SETTINGS),
        ServiceRuntime(MappingService(SETTINGS), net.bus(), SETTINGS),
    ]
    await asyncio.wait_for(asyncio.gather(*(r.run() for r in runtimes)), 60)
    stop.set()
    await recorder
    # The outcome is in sim_bridge's log (what a container shows).
    assert any(r.getMessage().startswith("episode TIMEOUT at 2.0 s") for r in caplog.records)
    collector.cancel()
    recorded_keys = {key for _, key, _ in read_recording(path)}
    assert keys.scan(ROBOT) in recorded_keys and keys.grid(ROBOT) in recorded_keys

    net2 = InMemoryNetwork()
    replayed, collector2 = await _grids(net2)
    mapping = ServiceRuntime(MappingService(SETTINGS), net2.bus(), SETTINGS)
    consumer = asyncio.create_task(mapping.run())
    await asyncio.sleep(0)
    count = await replay(path, net2.bus(), rate=0.0, select=is_replayed)
    await asyncio.wait_for(consumer, 30)
    collector2.cancel()
    assert count > 0
    assert _without_publisher(replayed) == _without_publisher(original) and len(original) == 21


def _without_publisher(payloads: list[bytes]) -> list[Message]:
    """The messages with the publishing session's random id blanked."""
    out = []
    for payload in payloads:
        msg = codec.decode_any(payload)
        header = msg.header.model_copy(update={"publisher": ""})  # type: ignore[attr-defined]
        out.append(msg.model_copy(update={"header": header}))
    return out

"""A recorded episode opens as Foxglove opens it: every Foxglove channel decodes against
its schema and shows the episode (the map grows, the robot moves, the mission ends
accepted); the raw channels replayed into a fresh mapping service give the same grid
messages as the original run."""

from __future__ import annotations

import asyncio
from collections import Counter, defaultdict
from pathlib import Path
from typing import Any

import pytest

from bench.episode import run_episode
from common import codec, keys
from common.bus.memory import InMemoryNetwork
from common.bus.runtime import ServiceRuntime
from common.msgs import GridDelta, GridSnapshot
from common.settings import Settings
from services.mapping.node import MappingService
from services.sim_bridge.node import is_replayed
from services.sim_bridge.recording import read_recording, replay
from services.viewer import topics
from services.viewer.node import build_view
from services.viewer.readback import read_view
from services.viewer.recorder import record

pytestmark = pytest.mark.slow
ROBOT = "robot1"


@pytest.fixture(scope="module")
def recording(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Any]:
    """The default episode (seed 3) recorded through the in-memory bus it runs on."""
    path = tmp_path_factory.mktemp("rec") / "episode.mcap"

    async def main() -> Any:
        net = InMemoryNetwork()
        stop = asyncio.Event()
        view = build_view(Settings(), "two_room", "missions/find_fridge.yaml")
        # In-memory subscriptions are immediate: the recorder sees the episode from tick 0.
        recorder = asyncio.create_task(record(net.bus(), path, ROBOT, view=view, stop=stop))
        await asyncio.sleep(0)
        # The full-fidelity path: camera pixels, as coexplore up renders them.
        result = await run_episode(seed=3, network=net, fast=False)
        await asyncio.sleep(0)  # the recorder takes what is already delivered
        stop.set()
        await recorder
        return result

    return path, asyncio.run(main())


def test_every_foxglove_channel_decodes_and_shows_the_episode(recording: tuple[Path, Any]) -> None:
    path, result = recording
    assert result.summary is not None and result.summary.outcome == "accepted"
    counts: Counter[str] = Counter()
    last: dict[str, Any] = {}
    grid_known: list[int] = []
    for m in read_view(path):  # raises on any message that breaks its schema
        expected = next(t for t in topics.TOPICS if t.name == m.topic)
        assert m.schema_name == (
            "coexplore.MissionView" if expected.schema == "json" else expected.schema
        )
        counts[m.topic] += 1
        last[m.topic] = m.message
        if m.topic == topics.GRID.name:
            grid_known.append(sum(1 for b in m.message.data[::2] if b != 0xFF))
    assert set(counts) == {t.name for t in topics.TOPICS}, set(counts) ^ {
        t.name for t in topics.TOPICS
    }
    # the map grows, the robot moves and is followed to the end, the mission ends accepted
    assert grid_known[-1] > grid_known[0]
    trajectory = last[topics.TRAJECTORY.name].poses
    end = trajectory[-1].position
    assert len(trajectory) > 50
    now = last[topics.POSE.name].pose.position
    assert (end.x, end.y) == pytest.approx((now.x, now.y), abs=0.03)  # kept every 2 cm
    assert last[topics.MISSION.name]["status"] == "accepted"
    assert last[topics.MISSION.name]["formula"] == "F fridge"
    assert counts[topics.IMAGE.name] >= counts[topics.DETECTIONS.name] > 0
    fridges = [e for e in last[topics.OBJECTS.name].entities if "fridge" in e.texts[0].text]
    assert fridges, "the fridge the mission found is in the scene graph"
    assert any("true fridge" in e.texts[0].text for e in last[topics.TRUTH.name].entities)


def test_raw_channels_replay_to_the_same_grid(recording: tuple[Path, Any]) -> None:
    path, _ = recording
    by_key: dict[str, list[bytes]] = defaultdict(list)
    for _, key, payload in read_recording(path):
        by_key[key].append(payload)
    original = by_key[keys.grid(ROBOT)]
    assert len(original) > 100 and keys.scan(ROBOT) in by_key

    async def main() -> list[bytes]:
        net = InMemoryNetwork()
        out: list[bytes] = []
        sub = net.bus().subscribe(keys.grid(ROBOT))

        async def collect() -> None:
            async for sample in sub:
                out.append(sample.payload)

        collector = asyncio.create_task(collect())
        mapping = ServiceRuntime(MappingService(Settings()), net.bus(), Settings())
        consumer = asyncio.create_task(mapping.run())
        await asyncio.sleep(0)  # subscriptions of the in-memory bus are immediate
        await replay(path, net.bus(), rate=0.0, select=is_replayed)
        await asyncio.wait_for(consumer, 120)
        collector.cancel()
        return out

    replayed = asyncio.run(main())

    def grids(payloads: list[bytes]) -> list[Any]:
        return [
            codec.decode(p, (GridSnapshot, GridDelta)).model_dump(
                exclude={"header": {"stamp_s", "publisher"}}
            )
            for p in payloads
        ]

    assert grids(replayed) == grids(original)


def test_render_draws_the_recording(recording: tuple[Path, Any], tmp_path: Path) -> None:
    from PIL import Image

    from services.viewer.render import collect, main

    path, _ = recording
    state = collect(path)
    assert state.image is not None and state.annotations is not None
    assert topics.GRID.name in state.latest and topics.TRAJECTORY.name in state.latest
    png = tmp_path / "view.png"
    assert main([str(path), "--png", str(png)]) == 0
    with Image.open(png) as picture:
        assert picture.size[0] > 1000
    assert main([str(path), "--png", str(png), "--at", "5"]) == 0
    empty = tmp_path / "empty.mcap"
    empty.write_bytes(b"")
    assert main([str(empty), "--png", str(png)]) == 1

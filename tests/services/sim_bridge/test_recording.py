"""MCAP recording and replay: a recorded run reads back and replays to the same messages."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from common import codec, keys
from common.bus.base import Sample
from common.bus.memory import InMemoryNetwork
from common.msgs import Header, LaserScan, NDArray, Pose2D, PoseStamped
from services.sim_bridge.recording import read_recording, replay
from services.viewer.recorder import record

ROBOT = "robot1"


def _messages(n: int) -> list[tuple[str, bytes]]:
    out = []
    for i in range(n):
        pose = Pose2D(x_m=0.1 * i, y_m=0.0, yaw_rad=0.0)
        key = keys.pose(ROBOT)
        out.append(
            (
                key,
                codec.encode(
                    PoseStamped(header=Header(robot_id=ROBOT, stamp_s=0.1 * i, seq=i), pose=pose)
                ),
            )
        )
        key = keys.scan(ROBOT)
        ranges = np.full(220, 1.0 + i, dtype=np.float32)
        scan = LaserScan(
            header=Header(robot_id=ROBOT, stamp_s=0.1 * i, seq=i),
            pose=pose,
            angle_min_rad=-1.0,
            angle_increment_rad=0.01,
            range_max_m=4.0,
            ranges_m=NDArray.from_array(ranges),
        )
        out.append((key, codec.encode(scan)))
        out.append((keys.plan(ROBOT), b"not a codec envelope"))
    return out


class FakeSubscription:
    def __init__(self, samples: list[Sample]) -> None:
        self._samples = list(samples)
        self.dropped = 0
        self.closed = False

    def __aiter__(self) -> AsyncIterator[Sample]:
        return self

    async def __anext__(self) -> Sample:
        if not self._samples:
            raise StopAsyncIteration
        return self._samples.pop(0)

    async def close(self) -> None:
        self.closed = True


class FakeBus:
    """Just enough of the Bus protocol: a canned subscription, a publish log."""

    def __init__(self, samples: list[Sample]) -> None:
        self.samples = samples
        self.published: list[tuple[str, bytes, bool]] = []
        self.subscribed: list[str] = []
        self.subscription: FakeSubscription | None = None

    async def publish(self, key: str, payload: bytes, *, large: bool = False) -> None:
        self.published.append((key, payload, large))

    def subscribe(self, key_expr: str, *, keep_last: int | None = None) -> FakeSubscription:
        self.subscribed.append(key_expr)
        self.subscription = FakeSubscription(self.samples)
        return self.subscription


async def test_recording_reads_back_the_same_messages(tmp_path: Path) -> None:
    messages = _messages(20)
    bus = FakeBus([Sample(k, p) for k, p in messages])
    ticks = iter(range(1_000, 10_000_000, 1_000))
    out = tmp_path / "run.mcap"
    count = await record(bus, out, ROBOT, clock_ns=lambda: next(ticks))  # type: ignore[arg-type]
    assert count == len(messages)
    assert bus.subscribed == [keys.everything(ROBOT)]
    assert bus.subscription is not None and bus.subscription.closed
    back = list(read_recording(out))
    assert [(k, p) for _, k, p in back] == messages
    times = [t for t, _, _ in back]
    assert times == sorted(times) and times[0] == 1_000
    decoded = codec.decode_any(back[1][2])
    assert isinstance(decoded, LaserScan)


async def test_replay_publishes_the_sensor_messages_in_order(tmp_path: Path) -> None:
    messages = _messages(10)
    out = tmp_path / "run.mcap"
    ticks = iter(range(0, 10**12, 10_000_000))  # 10 ms apart
    await record(
        FakeBus([Sample(k, p) for k, p in messages]),
        out,
        ROBOT,  # type: ignore[arg-type]
        clock_ns=lambda: next(ticks),
    )
    target = FakeBus([])
    n = await replay(out, target, rate=0.0)  # type: ignore[arg-type]
    sensors = [(k, p) for k, p in messages if "/sensors/" in k]
    assert n == len(sensors)
    assert [(k, p) for k, p, _ in target.published] == sensors
    # Paced replay: 10 x 3 messages 10 ms apart, the sensors span ~0.28 s; at rate 10 ~28 ms.
    loop = asyncio.get_running_loop()
    t0 = loop.time()
    await replay(out, FakeBus([]), rate=10.0)  # type: ignore[arg-type]
    assert loop.time() - t0 >= 0.02


async def test_record_over_the_in_memory_bus(tmp_path: Path) -> None:
    net = InMemoryNetwork()
    recorder_bus, publisher = net.bus(), net.bus()
    messages = _messages(5)
    out = tmp_path / "mem.mcap"
    task = asyncio.ensure_future(record(recorder_bus, out, ROBOT, max_messages=len(messages)))
    await asyncio.sleep(0)  # let the recorder subscribe
    for key, payload in messages:
        await publisher.publish(key, payload)
    await publisher.publish(keys.pose("other"), b"x")  # another robot: not recorded
    assert await asyncio.wait_for(task, 5.0) == len(messages)
    assert [(k, p) for _, k, p in read_recording(out)] == messages
    # Replayed onto the bus, a subscriber sees the recorded sensor messages.
    listener = net.bus().subscribe(keys.everything(ROBOT))
    n = await replay(out, publisher, rate=0.0)
    got = [await asyncio.wait_for(listener.__anext__(), 1.0) for _ in range(n)]
    assert [(s.key, s.payload) for s in got] == [(k, p) for k, p in messages if "/sensors/" in k]
    await recorder_bus.close()
    await publisher.close()


async def test_stop_event_and_duration(tmp_path: Path) -> None:
    net = InMemoryNetwork()
    bus = net.bus()
    stop = asyncio.Event()
    task = asyncio.ensure_future(record(bus, tmp_path / "a.mcap", ROBOT, stop=stop))
    await asyncio.sleep(0)
    stop.set()
    assert await asyncio.wait_for(task, 5.0) == 0
    assert await record(bus, tmp_path / "b.mcap", ROBOT, duration_s=0.01) == 0
    assert list(read_recording(tmp_path / "b.mcap")) == []
    await bus.close()


async def test_record_and_replay_over_both_transports(
    bus_pair: tuple[Any, Any], tmp_path: Path
) -> None:
    recorder_bus, publisher = bus_pair
    messages = _messages(5)
    out = tmp_path / "pair.mcap"
    task = asyncio.ensure_future(record(recorder_bus, out, ROBOT, max_messages=len(messages)))
    await asyncio.sleep(0)  # let the recorder declare its subscription
    # Zenoh routes declarations asynchronously: probe a later subscription of the same
    # session (declarations are routed in order) on another robot's keys.
    probe_key = keys.pose("probe")
    probe = recorder_bus.subscribe(probe_key)
    async with asyncio.timeout(10):
        while True:
            await publisher.publish(probe_key, b"probe")
            try:
                await asyncio.wait_for(probe.__anext__(), 0.05)
                break
            except TimeoutError:
                continue
    await probe.close()
    for key, payload in messages:
        await publisher.publish(key, payload)
    assert await asyncio.wait_for(task, 10.0) == len(messages)
    assert [(k, p) for _, k, p in read_recording(out)] == messages


def _legacy_recording(path: Path, messages: list[tuple[str, bytes]]) -> None:
    """A recording as ``coexplore record`` wrote them before the Foxglove view: raw msgpack
    channels only, no schema, written with the mcap package's writer."""
    from mcap.writer import Writer

    with path.open("wb") as stream:
        writer = Writer(stream)
        writer.start(profile="coexplore", library="coexplore")
        channels: dict[str, int] = {}
        for i, (key, payload) in enumerate(messages):
            if key not in channels:
                channels[key] = writer.register_channel(
                    topic=key, message_encoding="msgpack", schema_id=0
                )
            t = 1_000 * (i + 1)
            writer.add_message(channels[key], log_time=t, data=payload, publish_time=t)
        writer.finish()  # type: ignore[no-untyped-call]


async def test_old_recordings_still_read_and_replay(tmp_path: Path) -> None:
    messages = _messages(6)
    old = tmp_path / "old.mcap"
    _legacy_recording(old, messages)
    assert [(k, p) for _, k, p in read_recording(old)] == messages
    target = FakeBus([])
    n = await replay(old, target, rate=0.0)  # type: ignore[arg-type]
    assert [(k, p) for k, p, _ in target.published] == [
        (k, p) for k, p in messages if "/sensors/" in k
    ]
    assert n == len(target.published)


def test_a_file_that_is_no_recording_is_a_clear_error(tmp_path: Path) -> None:
    from services.sim_bridge.recording import RecordingError

    bad = tmp_path / "bad.mcap"
    bad.write_bytes(b"this is not an mcap file at all" * 10)
    with pytest.raises(RecordingError, match="not a readable MCAP recording"):
        list(read_recording(bad))

"""Recording and replay of the bus in MCAP (https://mcap.dev, the log format of the
robotics ecosystem, readable by Foxglove).

``coexplore record --out FILE [--robot R] [--duration S]`` subscribes to everything of a
robot (``common.keys.everything``) and writes each sample with its key as the channel
(topic), message encoding ``"msgpack"`` (the payload is a :mod:`common.codec` envelope,
``[type_name, fields]``, so a recording describes itself), the receive time as log time
and the message's header stamp, when it has one, as publish time.

:func:`read_recording` iterates ``(log_time_ns, key, payload)`` in log order;
:func:`replay` publishes the recorded sensor messages (``sensors/*``) on a bus in order,
at the recorded pace scaled by ``rate`` (open loop: what the robot sensed, not what a
new run would sense).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import signal
import sys
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO, Any

import msgpack
from mcap.reader import make_reader
from mcap.writer import Writer

from common import keys
from common.bus.base import Bus

MESSAGE_ENCODING = "msgpack"
PROFILE = "coexplore"
#: Payloads above this size are published as large (DROP congestion control, §3).
LARGE_PAYLOAD_BYTES = 64 * 1024


def _stamp_ns(payload: bytes) -> int | None:
    """The header stamp of an envelope (ns), or None."""
    try:
        obj = msgpack.unpackb(payload, raw=False)
        stamp = obj[1]["header"]["stamp_s"]
        return round(float(stamp) * 1e9)
    except Exception:  # any payload may arrive; the stamp is optional
        return None


class McapRecorder:
    """Writes samples to an MCAP file, one channel per key."""

    def __init__(self, stream: IO[bytes], *, metadata: dict[str, str] | None = None) -> None:
        self._writer = Writer(stream)
        self._writer.start(profile=PROFILE, library="coexplore")
        self._channels: dict[str, int] = {}
        self._sequence: dict[str, int] = {}
        self.count = 0
        if metadata:
            self._writer.add_metadata("coexplore", metadata)

    def write(self, log_time_ns: int, key: str, payload: bytes) -> None:
        channel = self._channels.get(key)
        if channel is None:
            channel = self._writer.register_channel(
                topic=key, message_encoding=MESSAGE_ENCODING, schema_id=0
            )
            self._channels[key] = channel
            self._sequence[key] = 0
        stamp = _stamp_ns(payload)
        self._writer.add_message(
            channel_id=channel,
            log_time=log_time_ns,
            data=bytes(payload),
            publish_time=log_time_ns if stamp is None else stamp,
            sequence=self._sequence[key],
        )
        self._sequence[key] += 1
        self.count += 1

    def finish(self) -> None:
        self._writer.finish()  # type: ignore[no-untyped-call]


async def record(
    bus: Bus,
    path: str | Path,
    robot_id: str,
    *,
    duration_s: float | None = None,
    max_messages: int | None = None,
    stop: asyncio.Event | None = None,
    clock_ns: Callable[[], int] = time.time_ns,
) -> int:
    """Record every sample of ``robot_id`` into ``path`` until ``duration_s`` elapses,
    ``max_messages`` are written, ``stop`` is set or the subscription ends; the count."""
    loop = asyncio.get_running_loop()
    deadline = None if duration_s is None else loop.time() + duration_s
    sub = bus.subscribe(keys.everything(robot_id))
    stopper = asyncio.ensure_future(stop.wait()) if stop is not None else None
    # Opening may block on a slow disk; the writes are buffered in chunks by the writer.
    stream = await asyncio.to_thread(Path(path).open, "wb")
    recorder = McapRecorder(
        stream, metadata={"robot_id": robot_id, "payload": "common.codec msgpack envelope"}
    )
    try:
        while max_messages is None or recorder.count < max_messages:
            timeout = None if deadline is None else max(0.0, deadline - loop.time())
            if timeout == 0.0:
                break
            nxt = asyncio.ensure_future(sub.__anext__())
            waiters: set[asyncio.Future[Any]] = {nxt}
            if stopper is not None:
                waiters.add(stopper)
            done, _ = await asyncio.wait(
                waiters, timeout=timeout, return_when=asyncio.FIRST_COMPLETED
            )
            if nxt not in done:
                nxt.cancel()
                with contextlib.suppress(asyncio.CancelledError, StopAsyncIteration):
                    await nxt
                break
            try:
                sample = nxt.result()
            except StopAsyncIteration:
                break
            recorder.write(clock_ns(), sample.key, sample.payload)
    finally:
        recorder.finish()
        stream.close()
        if stopper is not None:
            stopper.cancel()
        await sub.close()
    return recorder.count


def read_recording(path: str | Path) -> Iterator[tuple[int, str, bytes]]:
    """``(log_time_ns, key, payload)`` of every message, in log-time order."""
    with open(path, "rb") as stream:
        reader = make_reader(stream)
        for _schema, channel, message in reader.iter_messages(log_time_order=True):
            yield message.log_time, channel.topic, bytes(message.data)


def is_sensor_key(key: str) -> bool:
    """True for the sensor topics a replay publishes (pose, scan, camera)."""
    return "/sensors/" in key


async def replay(
    path: str | Path,
    bus: Bus,
    rate: float = 1.0,
    *,
    select: Callable[[str], bool] = is_sensor_key,
) -> int:
    """Publish the recorded messages whose key passes ``select`` in order; ``rate`` 2
    plays twice as fast, ``rate`` <= 0 as fast as possible. The count published."""
    loop = asyncio.get_running_loop()
    start_wall: float | None = None
    start_log = 0
    count = 0
    for log_time_ns, key, payload in read_recording(path):
        if not select(key):
            continue
        if rate > 0.0:
            if start_wall is None:
                start_wall, start_log = loop.time(), log_time_ns
            due = start_wall + (log_time_ns - start_log) / 1e9 / rate
            delay = due - loop.time()
            if delay > 0.0:
                await asyncio.sleep(delay)
        await bus.publish(key, payload, large=len(payload) > LARGE_PAYLOAD_BYTES)
        count += 1
    return count


def main(argv: list[str]) -> int:
    """``coexplore record --out FILE [--robot R] [--duration S]``."""
    parser = argparse.ArgumentParser(
        prog="coexplore record", description="record what flows on the bus to an MCAP file"
    )
    parser.add_argument("--out", required=True, help="output .mcap file")
    parser.add_argument("--robot", default=None, help="robot id (default: from settings)")
    parser.add_argument(
        "--duration", type=float, default=None, help="seconds (default: until Ctrl-C)"
    )
    args = parser.parse_args(argv)

    from common.settings import Settings

    settings = Settings()
    robot = args.robot or settings.robot_id

    async def run() -> int:
        from common.bus.zenoh_bus import open_bus

        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(NotImplementedError, RuntimeError):
                loop.add_signal_handler(sig, stop.set)
        bus = await open_bus(settings.bus)
        try:
            return await record(bus, args.out, robot, duration_s=args.duration, stop=stop)
        finally:
            await bus.close()

    try:
        count = asyncio.run(run())
    except Exception as exc:  # report transport errors as a failed command
        print(f"coexplore record: {exc}", file=sys.stderr)
        return 1
    print(f"{args.out}: {count} messages")
    return 0

"""Reading recordings and replaying them (``sim_bridge --replay``).

A recording (``coexplore record``, :mod:`services.viewer.recorder`; layout in
:mod:`common.recording_format`) holds one raw channel per bus key, message encoding
``msgpack`` (the :mod:`common.codec` envelope as it was on the bus), and, in recordings
made since the Foxglove view exists, the Foxglove channels beside them. Both kinds of file
are read the same way: only the raw channels are bus messages.

:func:`read_recording` iterates ``(log_time_ns, key, payload)`` of the raw channels in log
order; :func:`replay` publishes the recorded sensor messages (``sensors/*``) on a bus in
order, at the recorded pace scaled by ``rate`` (open loop: what the robot sensed, not what
a new run would sense).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import Callable, Iterator
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader

from common import keys
from common.bus.base import Bus, Subscription
from common.codec import DecodeError, decode
from common.msgs import ClockTick, Watermark
from common.recording_format import RAW_ENCODING

log = logging.getLogger(__name__)

CLOCK_SUFFIX = "/sim/clock"

#: Payloads above this size are published as large (DROP congestion control, §3).
LARGE_PAYLOAD_BYTES = 64 * 1024


class RecordingError(ValueError):
    """A file that is not a readable recording."""


def read_recording(path: str | Path) -> Iterator[tuple[int, str, bytes]]:
    """``(log_time_ns, key, payload)`` of every bus message, in log-time order."""
    try:
        with open(path, "rb") as stream:
            reader = make_reader(stream)
            for _schema, channel, message in reader.iter_messages(log_time_order=True):
                if channel.message_encoding == RAW_ENCODING:
                    yield message.log_time, channel.topic, bytes(message.data)
    except (McapError, EOFError, ValueError) as exc:
        raise RecordingError(f"{path}: not a readable MCAP recording: {exc}") from exc


def is_sensor_key(key: str) -> bool:
    """True for the sensor topics a replay publishes (pose, scan, camera)."""
    return "/sensors/" in key


class _Pacer:
    """Holds a replayed clock back so that it never runs more than ``ahead`` ticks past
    the slowest lockstep consumer (by their watermarks): consumers keep only a bounded
    window of future ticks (:data:`common.bus.runtime.TICK_WINDOW`), as a live clock
    master never outruns them. With no consumer heard of within ``timeout_s``, it stops
    holding back (a replay to a viewer only)."""

    def __init__(self, bus: Bus, ahead: int, timeout_s: float) -> None:
        self.bus = bus
        self.ahead = ahead
        self.timeout_s = timeout_s
        self.done: dict[str, int] = {}
        self.sub: Subscription | None = None
        self.task: asyncio.Task[None] | None = None
        self.changed = asyncio.Event()
        self.enabled = True

    def start(self, robot_id: str) -> None:
        self.sub = self.bus.subscribe(keys.all_watermarks(robot_id))
        self.task = asyncio.create_task(self._listen(self.sub))

    async def _listen(self, sub: Subscription) -> None:
        async for sample in sub:
            with contextlib.suppress(DecodeError):
                mark = decode(sample.payload, Watermark)
                self.done[mark.service] = max(self.done.get(mark.service, -1), mark.tick)
                self.changed.set()

    async def before_tick(self, tick: int) -> None:
        while self.enabled and tick > self.ahead:
            if self.done and min(self.done.values()) >= tick - self.ahead:
                return
            self.changed.clear()
            try:
                async with asyncio.timeout(self.timeout_s):
                    await self.changed.wait()
            except TimeoutError:
                log.warning("replay: no consumer keeps up; playing on without waiting")
                self.enabled = False

    async def close(self) -> None:
        if self.task is not None:
            self.task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await self.task
        if self.sub is not None:
            await self.sub.close()


async def replay(
    path: str | Path,
    bus: Bus,
    rate: float = 1.0,
    *,
    select: Callable[[str], bool] = is_sensor_key,
    ahead_ticks: int = 16,
    pace_timeout_s: float = 10.0,
) -> int:
    """Publish the recorded messages whose key passes ``select`` in order; ``rate`` 2
    plays twice as fast, ``rate`` <= 0 as fast as possible, the clock at most
    ``ahead_ticks`` ahead of lockstep consumers (:class:`_Pacer`). The count published."""
    pacer = _Pacer(bus, ahead_ticks, pace_timeout_s)
    try:
        return await _play(path, bus, rate, select, pacer)
    finally:
        await pacer.close()


async def _play(
    path: str | Path, bus: Bus, rate: float, select: Callable[[str], bool], pacer: _Pacer
) -> int:
    loop = asyncio.get_running_loop()
    start_wall: float | None = None
    start_log = 0
    count = 0
    for log_time_ns, key, payload in read_recording(path):
        if not select(key):
            continue
        if key.endswith(CLOCK_SUFFIX):
            with contextlib.suppress(DecodeError):
                tick = decode(payload, ClockTick)
                if pacer.sub is None:
                    pacer.start(tick.header.robot_id)
                await pacer.before_tick(tick.tick)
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

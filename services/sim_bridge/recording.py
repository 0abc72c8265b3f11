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
from collections.abc import Callable, Iterator
from pathlib import Path

from mcap.exceptions import McapError
from mcap.reader import make_reader

from common.bus.base import Bus
from common.recording_format import RAW_ENCODING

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

"""The channels of the view in a Foxglove SDK context (``foxglove.Context``): one typed
channel per topic of :mod:`services.viewer.topics`, created up front so that a WebSocket
client sees them all advertised at once, and an MCAP writer in the same context records
them. The newest message of every channel is kept so that a client that subscribes late
gets the current picture at once (the grid, the scene, the mission)."""

from __future__ import annotations

import json
import threading
from collections.abc import Iterable
from typing import Any, Protocol

from foxglove import Channel, Context
from foxglove.channels import (
    CompressedImageChannel,
    GridChannel,
    ImageAnnotationsChannel,
    LaserScanChannel,
    LogChannel,
    PoseInFrameChannel,
    PosesInFrameChannel,
    SceneUpdateChannel,
)

from services.viewer.topics import MISSION_SCHEMA, TOPICS, Topic
from services.viewer.view import Output

_TYPED: dict[str, Any] = {
    "foxglove.Grid": GridChannel,
    "foxglove.SceneUpdate": SceneUpdateChannel,
    "foxglove.PoseInFrame": PoseInFrameChannel,
    "foxglove.PosesInFrame": PosesInFrameChannel,
    "foxglove.LaserScan": LaserScanChannel,
    "foxglove.CompressedImage": CompressedImageChannel,
    "foxglove.ImageAnnotations": ImageAnnotationsChannel,
    "foxglove.Log": LogChannel,
}


class _Loggable(Protocol):
    def log(self, msg: Any, *, log_time: int | None = None, sink_id: int | None = None) -> None: ...

    def close(self) -> None: ...


def _channel(topic: Topic, context: Context) -> _Loggable:
    if topic.schema == "json":
        channel: _Loggable = Channel(topic.name, schema=MISSION_SCHEMA, context=context)
        return channel
    typed: _Loggable = _TYPED[topic.schema](topic.name, context=context)
    return typed


class ViewChannels:
    """Every channel of the view in ``context``; :meth:`log` writes outputs to them."""

    def __init__(self, context: Context, topics: Iterable[Topic] = TOPICS) -> None:
        self.context = context
        self._channels = {t.name: _channel(t, context) for t in topics}
        self._latest: dict[str, tuple[Any, int]] = {}
        self._lock = threading.Lock()
        self.count = 0

    def log(self, outputs: Iterable[Output], log_time_ns: int) -> None:
        for topic, message in outputs:
            channel = self._channels.get(topic.name)
            if channel is None:
                continue
            payload: Any = json.loads(json.dumps(message)) if isinstance(message, dict) else message
            channel.log(payload, log_time=log_time_ns)
            with self._lock:
                self._latest[topic.name] = (payload, log_time_ns)
            self.count += 1

    def resend(self, topic_name: str, sink_id: int | None = None) -> bool:
        """Log the newest message of ``topic_name`` again (to one sink, if given): what a
        client that just subscribed needs. Whether there was one."""
        with self._lock:
            latest = self._latest.get(topic_name)
        channel = self._channels.get(topic_name)
        if latest is None or channel is None:
            return False
        channel.log(latest[0], log_time=latest[1], sink_id=sink_id)
        return True

    def close(self) -> None:
        for channel in self._channels.values():
            channel.close()

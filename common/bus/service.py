"""What a service is to the runtime (ARCHITECTURE.md §1, §4).

A service is a small object with a name, the inputs it consumes and an ``on_tick``
coroutine; :mod:`common.bus.runtime` does everything else: subscriptions, decoding
(malformed payloads are counted and dropped), lockstep gating on watermarks, sequence
numbers, watermarks, health and liveliness. The same service object runs over zenoh in
its own process and over :class:`common.bus.memory.InMemoryBus` in one process.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Awaitable, Callable, Sequence
from dataclasses import dataclass, field
from typing import Protocol

from common.msgs import Header, Message
from common.settings import Settings


@dataclass(frozen=True)
class Input:
    """A topic a service consumes.

    ``producer`` is the service that publishes it (``"sim_bridge"`` for sensors): in
    lockstep, tick t is handled only once the producer's watermark for ``t - lag`` has
    arrived and every message it announces is held. ``keep_last`` bounds the inbox (the
    oldest are dropped, counted); ``None`` keeps all messages of the tick.
    """

    key: str
    types: type[Message] | tuple[type[Message], ...]
    producer: str
    lag: int = 0
    keep_last: int | None = None


@dataclass
class TickContext:
    """What ``on_tick`` sees: the tick, its inputs, and a way to publish.

    ``inbox[key]`` holds the messages received on that input since the previous call, in
    the producer's sequence order. ``publish`` buffers; the runtime sends the messages in
    call order after ``on_tick`` returns, then the watermark.
    """

    robot_id: str
    tick: int
    stamp_s: float
    dt_s: float
    inbox: dict[str, list[Message]]
    counters: Counter[str]
    _next_seq: dict[str, int]
    outbox: list[tuple[str, Message]] = field(default_factory=list)
    final: bool = False
    #: Stamped into every header: the episode and the publishing session.
    episode: str = ""
    publisher: str = ""

    def header(self, key: str) -> Header:
        """A header for the next message on ``key`` (allocates its sequence number)."""
        seq = self._next_seq.get(key, 0)
        self._next_seq[key] = seq + 1
        return Header(
            robot_id=self.robot_id,
            stamp_s=self.stamp_s,
            seq=seq,
            tick=self.tick,
            episode=self.episode,
            publisher=self.publisher,
        )

    def publish(self, key: str, message: Message) -> None:
        self.outbox.append((key, message))

    def latest(self, key: str) -> Message | None:
        """The newest message of this tick's inbox on ``key``, if any."""
        items = self.inbox.get(key)
        return items[-1] if items else None


RequestHandler = Callable[[bytes], Awaitable[bytes]]


class Service(Protocol):
    """A coexplore process's logic, independent of transport and clock mode."""

    name: str
    inputs: Sequence[Input]
    #: ``on_tick`` runs every ``period_ticks`` ticks (the planner: 0.5 s / 0.1 s = 5).
    period_ticks: int

    def queryables(self) -> dict[str, RequestHandler]:
        """Keys this service answers requests on (``mission/set``, ``map/snapshot``)."""
        ...

    async def on_tick(self, ctx: TickContext) -> None:
        """Handle one tick: read ``ctx.inbox``, call pure code, ``ctx.publish`` results."""
        ...

    def health_detail(self) -> tuple[str, str]:
        """(status, detail) for the health message: ``("ok", "")`` when all is well."""
        ...

    # Optional: ``async def aclose(self) -> None`` releases what the service holds
    # (HTTP clients, files); the runtime awaits it when the service stops.


ServiceFactory = Callable[[Settings], Service]

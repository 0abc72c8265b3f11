"""The Bus protocol (ARCHITECTURE.md §3): what every transport offers a process.

Payloads are bytes (see :mod:`common.codec`). Implementations: :class:`ZenohBus`
(``common.bus.zenoh_bus``, the only module that imports zenoh) and
:class:`InMemoryBus` (``common.bus.memory``) for tests and in-process episodes.
"""

from __future__ import annotations

from collections.abc import AsyncIterator, Awaitable, Callable
from dataclasses import dataclass, field
from typing import Protocol


@dataclass(frozen=True)
class Sample:
    """One message as received: the concrete key it was published on and its bytes.

    ``message`` is the publisher's own decoded message when the transport hands it over
    with the bytes (an in-process bus that shares messages); ``None`` otherwise."""

    key: str
    payload: bytes
    message: object | None = field(default=None, compare=False)


@dataclass(frozen=True)
class LivelinessEvent:
    """A liveliness token appeared (``alive``) or vanished on ``key``."""

    key: str
    alive: bool


class BusError(RuntimeError):
    """A transport failure (no route, timeout, closed bus)."""


class Subscription(Protocol):
    """An async iterator over the samples of one key expression; ``close`` ends it.

    ``keep_last`` subscriptions hold only the newest N samples (older ones are dropped and
    counted in ``dropped``), the inbox for large messages such as maps and images.
    """

    @property
    def dropped(self) -> int: ...

    def __aiter__(self) -> AsyncIterator[Sample]: ...

    async def __anext__(self) -> Sample: ...

    async def close(self) -> None: ...


class LivelinessWatch(Protocol):
    """An async iterator over liveliness changes under a key expression."""

    def __aiter__(self) -> AsyncIterator[LivelinessEvent]: ...

    async def __anext__(self) -> LivelinessEvent: ...

    async def close(self) -> None: ...


QueryHandler = Callable[[bytes], Awaitable[bytes]]


class Closeable(Protocol):
    async def close(self) -> None: ...


class Bus(Protocol):
    """Publish/subscribe, request/reply and liveliness over key expressions."""

    async def publish(self, key: str, payload: bytes, *, large: bool = False) -> None:
        """Send ``payload`` on ``key``. ``large`` payloads use DROP congestion control."""
        ...

    def subscribe(self, key_expr: str, *, keep_last: int | None = None) -> Subscription:
        """Samples on every key matching ``key_expr``, from now on, in arrival order."""
        ...

    async def serve(self, key: str, handler: QueryHandler) -> Closeable:
        """Answer requests on ``key`` with ``await handler(request_bytes)``."""
        ...

    async def request(self, key: str, payload: bytes, *, timeout_s: float = 5.0) -> bytes:
        """The first reply to ``payload`` on ``key``; :class:`BusError` if none in time."""
        ...

    async def declare_liveliness(self, key: str) -> Closeable:
        """Announce that this process is alive on ``key`` until the token is closed."""
        ...

    async def watch_liveliness(self, key_expr: str) -> LivelinessWatch:
        """Liveliness changes under ``key_expr``, starting with the tokens alive now."""
        ...

    async def close(self) -> None:
        """Close every entity and the session (bounded by a timeout)."""
        ...

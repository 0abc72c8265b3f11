"""An in-process Bus: every service of an episode in one event loop, no sockets.

Delivery is synchronous and in publish order, so an in-process episode is deterministic;
it is the transport of unit tests and of ``bench``'s in-process runner.
"""

from __future__ import annotations

import asyncio
from collections.abc import Callable

from common.bus.base import BusError, LivelinessEvent, QueryHandler, Sample
from common.bus.inbox import Inbox, InboxStream
from common.bus.keyexpr import key_matches


class _Handle:
    def __init__(self, remove: Callable[[], None]) -> None:
        self._remove: Callable[[], None] | None = remove

    async def close(self) -> None:
        remove, self._remove = self._remove, None
        if remove is not None:
            remove()


class InMemoryNetwork:
    """The shared medium: buses made by :meth:`bus` see each other's traffic."""

    def __init__(self) -> None:
        #: Every open stream and the key expression it listens to.
        self._subscriptions: dict[InboxStream[Sample], str] = {}
        self._watches: dict[InboxStream[LivelinessEvent], str] = {}
        self._queryables: dict[str, QueryHandler] = {}
        self._tokens: dict[str, int] = {}

    def bus(self) -> InMemoryBus:
        return InMemoryBus(self)

    def _deliver(self, key: str, payload: bytes) -> None:
        for sub, expr in list(self._subscriptions.items()):
            if key_matches(expr, key):
                sub.inbox.push(Sample(key, payload))

    def _liveliness(self, key: str, alive: bool) -> None:
        for watch, expr in list(self._watches.items()):
            if key_matches(expr, key):
                watch.inbox.push(LivelinessEvent(key, alive))


class InMemoryBus:
    """A :class:`common.bus.base.Bus` over an :class:`InMemoryNetwork`."""

    def __init__(self, net: InMemoryNetwork) -> None:
        self._net = net
        self._closeables: list[InboxStream[Sample] | InboxStream[LivelinessEvent] | _Handle] = []
        self._closed = False

    def _check(self) -> None:
        if self._closed:
            raise BusError("bus closed")

    async def publish(self, key: str, payload: bytes, *, large: bool = False) -> None:
        self._check()
        self._net._deliver(key, bytes(payload))

    def subscribe(self, key_expr: str, *, keep_last: int | None = None) -> InboxStream[Sample]:
        self._check()
        subs = self._net._subscriptions
        sub: InboxStream[Sample] = InboxStream(
            Inbox(asyncio.get_running_loop(), keep_last=keep_last)
        )
        sub.on_close = lambda: subs.pop(sub, None)
        subs[sub] = key_expr
        self._closeables.append(sub)
        return sub

    async def serve(self, key: str, handler: QueryHandler) -> _Handle:
        self._check()
        if key in self._net._queryables:
            raise BusError(f"{key} is already served")
        self._net._queryables[key] = handler

        def remove() -> None:
            self._net._queryables.pop(key, None)

        handle = _Handle(remove)
        self._closeables.append(handle)
        return handle

    async def request(self, key: str, payload: bytes, *, timeout_s: float = 5.0) -> bytes:
        self._check()
        for expr, handler in list(self._net._queryables.items()):
            if key_matches(expr, key) or key_matches(key, expr):
                try:
                    return await asyncio.wait_for(handler(bytes(payload)), timeout_s)
                except TimeoutError as exc:
                    raise BusError(f"no reply on {key} within {timeout_s} s") from exc
                except Exception as exc:  # as over zenoh: the requester gets an error reply
                    raise BusError(f"query on {key} failed: {exc}") from exc
        raise BusError(f"nobody serves {key}")

    async def declare_liveliness(self, key: str) -> _Handle:
        self._check()
        net = self._net
        net._tokens[key] = net._tokens.get(key, 0) + 1
        net._liveliness(key, True)

        def remove() -> None:
            net._tokens[key] -= 1
            if net._tokens[key] == 0:
                del net._tokens[key]
                net._liveliness(key, False)

        handle = _Handle(remove)
        self._closeables.append(handle)
        return handle

    async def watch_liveliness(self, key_expr: str) -> InboxStream[LivelinessEvent]:
        self._check()
        watches = self._net._watches
        watch: InboxStream[LivelinessEvent] = InboxStream(Inbox(asyncio.get_running_loop()))
        watch.on_close = lambda: watches.pop(watch, None)
        for key in sorted(self._net._tokens):
            if key_matches(key_expr, key):
                watch.inbox.push(LivelinessEvent(key, True))
        watches[watch] = key_expr
        self._closeables.append(watch)
        return watch

    async def close(self) -> None:
        if self._closed:
            return
        self._closed = True
        for item in reversed(self._closeables):
            await item.close()
        self._closeables.clear()

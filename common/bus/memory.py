"""An in-process Bus: every service of an episode in one event loop, no sockets.

Delivery is synchronous and in publish order, so an in-process episode is deterministic;
it is the transport of unit tests and of ``bench``'s in-process runner.

A network made with ``share_messages`` also hands each subscriber the publisher's decoded
message with the bytes (:meth:`InMemoryBus.publish_message`), so that a receiver may skip
decoding what it would decode to an equal, immutable message (the benchmark path).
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

    def __init__(self, *, share_messages: bool = False) -> None:
        #: Every open stream and the key expression it listens to.
        self._subscriptions: dict[InboxStream[Sample], str] = {}
        self._watches: dict[InboxStream[LivelinessEvent], str] = {}
        self._queryables: dict[str, QueryHandler] = {}
        self._tokens: dict[str, int] = {}
        self.share_messages = share_messages
        #: Per concrete key, the streams it reaches, in subscription order (rebuilt when
        #: a subscription opens or closes).
        self._routes: dict[str, list[InboxStream[Sample]]] = {}

    def bus(self) -> InMemoryBus:
        return InMemoryBus(self)

    def _add_subscription(self, sub: InboxStream[Sample], key_expr: str) -> None:
        self._subscriptions[sub] = key_expr
        self._routes.clear()

    def _remove_subscription(self, sub: InboxStream[Sample]) -> None:
        self._subscriptions.pop(sub, None)
        self._routes.clear()

    def _deliver(self, key: str, payload: bytes, message: object | None = None) -> None:
        route = self._routes.get(key)
        if route is None:
            route = [sub for sub, expr in self._subscriptions.items() if key_matches(expr, key)]
            self._routes[key] = route
        sample = Sample(key, payload, message if self.share_messages else None)
        for sub in list(route):
            sub.inbox.push(sample)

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

    @property
    def shares_messages(self) -> bool:
        """Whether :meth:`publish_message` hands subscribers the message itself."""
        return self._net.share_messages

    async def publish_message(
        self, key: str, payload: bytes, message: object, *, large: bool = False
    ) -> None:
        """:meth:`publish` ``payload``, the encoding of the immutable ``message``, which
        subscribers also get when the network shares messages."""
        self._check()
        self._net._deliver(key, bytes(payload), message)

    def subscribe(self, key_expr: str, *, keep_last: int | None = None) -> InboxStream[Sample]:
        self._check()
        net = self._net
        sub: InboxStream[Sample] = InboxStream(
            Inbox(asyncio.get_running_loop(), keep_last=keep_last)
        )
        sub.on_close = lambda: net._remove_subscription(sub)
        net._add_subscription(sub, key_expr)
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

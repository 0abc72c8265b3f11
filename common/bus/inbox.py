"""The asyncio side of a subscription: a queue that zenoh threads feed without blocking.

Callbacks append under a lock and schedule one drain on the loop per burst
(``call_soon_threadsafe`` once, not once a sample), the coalescing ARCHITECTURE.md §3 asks
for. ``keep_last`` bounds the queue: the oldest items are dropped and counted.
"""

from __future__ import annotations

import asyncio
import contextlib
import threading
from collections import deque
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")


class _Closed:
    pass


_CLOSED = _Closed()


class Inbox(Generic[T]):
    """A bounded or unbounded async queue fed from any thread."""

    def __init__(self, loop: asyncio.AbstractEventLoop, keep_last: int | None = None) -> None:
        if keep_last is not None and keep_last < 1:
            raise ValueError("keep_last must be >= 1")
        self._loop = loop
        self._items: deque[T] = deque()
        self._keep_last = keep_last
        self._pending: list[T] = []
        self._lock = threading.Lock()
        self._scheduled = False
        self._waiter: asyncio.Future[None] | None = None
        self._closed = False
        self.dropped = 0

    # --- producer side (any thread) ---
    def push_threadsafe(self, item: T) -> None:
        with self._lock:
            if self._closed:
                return
            self._pending.append(item)
            if self._scheduled:
                return
            self._scheduled = True
        # A closed loop means the process is shutting down: nothing left to deliver to.
        with contextlib.suppress(RuntimeError):
            self._loop.call_soon_threadsafe(self._drain)

    def _drain(self) -> None:
        with self._lock:
            batch, self._pending = self._pending, []
            self._scheduled = False
        for item in batch:
            self.push(item)

    # --- loop side ---
    def push(self, item: T) -> None:
        if self._closed:
            return
        self._items.append(item)
        if self._keep_last is not None:
            while len(self._items) > self._keep_last:
                self._items.popleft()
                self.dropped += 1
        self._wake()

    def _wake(self) -> None:
        if self._waiter is not None and not self._waiter.done():
            self._waiter.set_result(None)

    def close(self) -> None:
        with self._lock:
            self._closed = True
        self._wake()

    @property
    def closed(self) -> bool:
        return self._closed

    async def get(self) -> T:
        """The next item; raises :class:`StopAsyncIteration` once closed and empty."""
        while not self._items:
            if self._closed:
                raise StopAsyncIteration
            self._waiter = self._loop.create_future()
            try:
                await self._waiter
            finally:
                self._waiter = None
        return self._items.popleft()

    def get_nowait(self) -> T | None:
        return self._items.popleft() if self._items else None

    def __len__(self) -> int:
        return len(self._items)


class InboxStream(Generic[T]):
    """An :class:`Inbox` as an async iterator (a Subscription or a LivelinessWatch);
    ``close`` closes the inbox, then runs ``on_close`` once (undeclare, unregister)."""

    def __init__(self, inbox: Inbox[T], on_close: Callable[[], object] | None = None) -> None:
        self.inbox = inbox
        self.on_close = on_close

    @property
    def dropped(self) -> int:
        return self.inbox.dropped

    def __aiter__(self) -> InboxStream[T]:
        return self

    async def __anext__(self) -> T:
        return await self.inbox.get()

    async def close(self) -> None:
        self.inbox.close()
        on_close, self.on_close = self.on_close, None
        if on_close is not None:
            on_close()

"""The Bus over Eclipse Zenoh (ARCHITECTURE.md §3); the only module that imports zenoh.

zenoh-python 1.x has no asyncio API: its callbacks run on zenoh threads, so they only hand
bytes to the event loop through :class:`common.bus.inbox.Inbox` (one
``call_soon_threadsafe`` per burst) and never call zenoh themselves. Large payloads use
DROP congestion control (BLOCK would let a stalled subscriber stall the publisher).
Multicast scouting is off and endpoints are explicit; shared memory is off by default,
because zenoh leaves its segment files in ``/dev/shm`` behind when a process is killed.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
import threading
from typing import Any

import zenoh

from common.bus.base import BusError, LivelinessEvent, QueryHandler, Sample
from common.bus.inbox import Inbox, InboxStream
from common.settings import BusParams

log = logging.getLogger(__name__)


def _load_file(path: str) -> tuple[zenoh.Config, dict[str, Any]]:
    """The zenoh configuration in ``path`` and the keys it sets (as JSON), or BusError."""
    try:
        conf = zenoh.Config.from_file(path)
    except (zenoh.ZError, OSError, ValueError) as exc:
        raise BusError(f"zenoh configuration {path}: {exc}") from exc
    given: dict[str, Any] = {}
    for key in ("mode", "connect/endpoints", "listen/endpoints"):
        with contextlib.suppress(Exception):
            given[key] = json.loads(conf.get_json(key))
    return conf, given


def make_config(params: BusParams) -> zenoh.Config:
    """A zenoh configuration from the project's bus parameters (and its config file)."""
    if params.config_file:
        conf, given = _load_file(params.config_file)
        # zenoh reports a mode the file leaves unset as its default, "peer": the file's
        # mode is taken only when it is not that default.
        mode = given.get("mode") if given.get("mode") not in (None, "peer") else params.mode
        if not given.get("connect/endpoints") and mode != "router":
            conf.insert_json5("connect/endpoints", json.dumps(list(params.connect)))
        if not given.get("listen/endpoints"):
            conf.insert_json5("listen/endpoints", json.dumps(list(params.listen)))
    else:
        conf = zenoh.Config()
        mode = params.mode
        conf.insert_json5("connect/endpoints", json.dumps(list(params.connect)))
        conf.insert_json5("listen/endpoints", json.dumps(list(params.listen)))
        conf.insert_json5("transport/shared_memory/enabled", json.dumps(params.shared_memory))
    conf.insert_json5("mode", json.dumps(mode))
    conf.insert_json5("scouting/multicast/enabled", "false")
    conf.insert_json5("scouting/gossip/enabled", "true" if mode != "client" else "false")
    if mode == "client":
        # Fail fast when the router is not up rather than retrying for ever.
        conf.insert_json5("connect/timeout_ms", json.dumps(int(params.connect_timeout_s * 1000)))
    return conf


class _Entity:
    """A declared zenoh entity (queryable, token) with an async close."""

    def __init__(self, entity: Any, tasks: set[asyncio.Task[None]] | None = None) -> None:
        self._entity: Any = entity
        self._tasks = tasks

    async def close(self) -> None:
        entity, self._entity = self._entity, None
        if entity is not None:
            entity.undeclare()
        if self._tasks:
            for task in list(self._tasks):
                task.cancel()


class ZenohBus:
    """A :class:`common.bus.base.Bus` over one zenoh session."""

    def __init__(self, session: zenoh.Session, params: BusParams) -> None:
        self._session = session
        self._params = params
        self._loop = asyncio.get_running_loop()
        self._publishers: dict[tuple[str, bool], zenoh.Publisher] = {}
        self._closeables: list[Any] = []
        self._closed = False

    @property
    def session(self) -> zenoh.Session:
        return self._session

    def _check(self) -> None:
        if self._closed:
            raise BusError("bus closed")

    def _publisher(self, key: str, large: bool) -> zenoh.Publisher:
        pub = self._publishers.get((key, large))
        if pub is None:
            pub = self._session.declare_publisher(
                key,
                congestion_control=(
                    zenoh.CongestionControl.DROP if large else zenoh.CongestionControl.BLOCK
                ),
                priority=zenoh.Priority.DATA_LOW if large else zenoh.Priority.DATA,
            )
            self._publishers[(key, large)] = pub
        return pub

    async def publish(self, key: str, payload: bytes, *, large: bool = False) -> None:
        self._check()
        self._publisher(key, large).put(payload)

    def subscribe(self, key_expr: str, *, keep_last: int | None = None) -> InboxStream[Sample]:
        self._check()
        inbox: Inbox[Sample] = Inbox(self._loop, keep_last=keep_last)

        def on_sample(sample: zenoh.Sample) -> None:
            inbox.push_threadsafe(Sample(str(sample.key_expr), sample.payload.to_bytes()))

        entity = self._session.declare_subscriber(key_expr, on_sample)
        sub = InboxStream(inbox, on_close=entity.undeclare)
        self._closeables.append(sub)
        return sub

    async def serve(self, key: str, handler: QueryHandler) -> _Entity:
        self._check()
        tasks: set[asyncio.Task[None]] = set()
        loop = self._loop

        async def answer(query: zenoh.Query) -> None:
            try:
                request = query.payload.to_bytes() if query.payload is not None else b""
                reply = await handler(request)
                query.reply(key, reply)
            except Exception as exc:  # a failing handler answers with an error, never dies
                log.warning("query on %s failed: %s", key, exc)
                query.reply_err(str(exc).encode())
            finally:
                query.drop()  # type: ignore[no-untyped-call]

        def spawn(query: zenoh.Query) -> None:
            task = loop.create_task(answer(query))
            tasks.add(task)
            task.add_done_callback(tasks.discard)

        def on_query(query: zenoh.Query) -> None:
            try:
                loop.call_soon_threadsafe(spawn, query)
            except RuntimeError:
                query.drop()  # type: ignore[no-untyped-call]

        entity = _Entity(self._session.declare_queryable(key, on_query), tasks)
        self._closeables.append(entity)
        return entity

    async def request(self, key: str, payload: bytes, *, timeout_s: float = 5.0) -> bytes:
        self._check()
        future: asyncio.Future[bytes] = self._loop.create_future()
        errors: list[str] = []
        lock = threading.Lock()

        def settle(value: bytes | None, error: str | None) -> None:
            if future.done():
                return
            if value is not None:
                future.set_result(value)
            else:
                future.set_exception(BusError(error or f"no reply on {key}"))

        def on_reply(reply: zenoh.Reply) -> None:
            with lock:
                if reply.ok is not None:
                    value = reply.ok.payload.to_bytes()
                    self._loop.call_soon_threadsafe(settle, value, None)
                else:
                    errors.append(reply.err.payload.to_string() if reply.err else "error")

        def on_done() -> None:
            with lock:
                detail = "; ".join(errors) if errors else f"no reply on {key}"
            with contextlib.suppress(RuntimeError):
                self._loop.call_soon_threadsafe(settle, None, detail)

        handler = zenoh.handlers.Callback(on_reply, on_done)
        self._session.get(key, handler, payload=payload, timeout=timeout_s)
        try:
            return await asyncio.wait_for(future, timeout_s + 1.0)
        except TimeoutError as exc:
            raise BusError(f"no reply on {key} within {timeout_s} s") from exc

    async def declare_liveliness(self, key: str) -> _Entity:
        self._check()
        entity = _Entity(self._session.liveliness().declare_token(key))
        self._closeables.append(entity)
        return entity

    async def watch_liveliness(self, key_expr: str) -> InboxStream[LivelinessEvent]:
        self._check()
        inbox: Inbox[LivelinessEvent] = Inbox(self._loop)

        def on_sample(sample: zenoh.Sample) -> None:
            alive = sample.kind == zenoh.SampleKind.PUT
            inbox.push_threadsafe(LivelinessEvent(str(sample.key_expr), alive))

        entity = self._session.liveliness().declare_subscriber(key_expr, on_sample, history=True)
        watch = InboxStream(inbox, on_close=entity.undeclare)
        self._closeables.append(watch)
        return watch

    async def close(self) -> None:
        """Undeclare every entity, then close the session within the configured timeout."""
        if self._closed:
            return
        self._closed = True
        for item in reversed(self._closeables):
            try:
                await item.close()
            except Exception as exc:  # already gone with the session: nothing to undo
                log.debug("close: %s", exc)
        for pub in self._publishers.values():
            try:
                pub.undeclare()  # type: ignore[no-untyped-call]
            except Exception as exc:
                log.debug("close publisher: %s", exc)
        self._closeables.clear()
        self._publishers.clear()
        try:
            await asyncio.wait_for(
                asyncio.to_thread(self._session.close), self._params.close_timeout_s
            )
        except TimeoutError:
            log.warning("zenoh session did not close within %s s", self._params.close_timeout_s)


async def open_bus(params: BusParams) -> ZenohBus:
    """Open a zenoh session (off the event loop: connecting may take a while)."""
    conf = make_config(params)
    try:
        session = await asyncio.to_thread(zenoh.open, conf)
    except zenoh.ZError as exc:
        detail = f"{params.mode} {params.connect}"
        raise BusError(f"cannot open zenoh session ({detail}): {exc}") from exc
    return ZenohBus(session, params)


def open_router(listen: tuple[str, ...], config_file: str | None = None) -> zenoh.Session:
    """A zenoh router as a Python session (PyPI has no zenohd), for ``coexplore up``;
    ``config_file`` adds TLS, authentication and access control."""
    params = BusParams(mode="router", connect=(), listen=listen, config_file=config_file)
    conf = make_config(params)
    try:
        return zenoh.open(conf)
    except zenoh.ZError as exc:
        raise BusError(f"cannot start the zenoh router on {', '.join(listen)}: {exc}") from exc

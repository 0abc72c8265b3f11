"""One contract suite for both Bus implementations (in-memory and zenoh on loopback).

Zenoh propagates declarations asynchronously, so readiness is established by probing
(publish until the subscriber sees a probe; request until someone answers), never by
sleeping.
"""

from __future__ import annotations

import asyncio
from typing import Any

import pytest

from common.bus.base import BusError, Sample


async def routed(pub: Any, sub: Any, key: str) -> None:
    """Publish probes on ``key`` until ``sub`` receives one; drain the probes."""
    async with asyncio.timeout(10):
        while True:
            await pub.publish(key, b"probe")
            try:
                sample = await asyncio.wait_for(sub.__anext__(), 0.05)
            except TimeoutError:
                continue
            assert sample.payload == b"probe"
            break
    while True:
        try:
            await asyncio.wait_for(sub.__anext__(), 0.05)
        except TimeoutError:
            return


async def served(bus: Any, key: str) -> bytes:
    async with asyncio.timeout(10):
        while True:
            try:
                return bytes(await bus.request(key, b"ping", timeout_s=0.5))
            except BusError:
                await asyncio.sleep(0)  # yield; the next request is the probe


async def test_publish_subscribe_in_order(bus_pair: tuple[Any, Any]) -> None:
    a, b = bus_pair
    sub = b.subscribe("coexplore/r/test/**")
    await routed(a, sub, "coexplore/r/test/probe")
    for i in range(50):
        await a.publish("coexplore/r/test/x", str(i).encode())
    got = [await asyncio.wait_for(sub.__anext__(), 5) for _ in range(50)]
    assert [s.payload for s in got] == [str(i).encode() for i in range(50)]
    assert all(isinstance(s, Sample) and s.key == "coexplore/r/test/x" for s in got)


async def test_wildcards_match_like_zenoh(bus_pair: tuple[Any, Any]) -> None:
    a, b = bus_pair
    one = b.subscribe("coexplore/r/*/watermark")
    await routed(a, one, "coexplore/r/probe/watermark")
    await a.publish("coexplore/r/mapping/watermark", b"1")
    await a.publish("coexplore/r/mapping/deep/watermark", b"2")
    await a.publish("coexplore/r/planner/watermark", b"3")
    got = [await asyncio.wait_for(one.__anext__(), 5) for _ in range(2)]
    assert [s.payload for s in got] == [b"1", b"3"]


async def test_keep_last_drops_the_oldest(bus_pair: tuple[Any, Any]) -> None:
    a, b = bus_pair
    sub = b.subscribe("coexplore/r/img", keep_last=2)
    await routed(a, sub, "coexplore/r/img")
    before = sub.dropped
    for i in range(10):
        await a.publish("coexplore/r/img", bytes([i]), large=True)
    received: list[bytes] = []
    async with asyncio.timeout(5):
        while not received or received[-1] != bytes([9]):
            received.append((await sub.__anext__()).payload)
    # Every sample is either delivered, in order, or dropped as older than the last two.
    assert received == sorted(received)
    assert len(received) + (sub.dropped - before) == 10


def test_inbox_keeps_the_newest() -> None:
    from common.bus.inbox import Inbox

    loop = asyncio.new_event_loop()
    try:
        inbox: Inbox[int] = Inbox(loop, keep_last=2)
        for i in range(10):
            inbox.push(i)
        assert inbox.dropped == 8
        assert [inbox.get_nowait(), inbox.get_nowait(), inbox.get_nowait()] == [8, 9, None]
    finally:
        loop.close()


async def test_request_reply(bus_pair: tuple[Any, Any]) -> None:
    a, b = bus_pair

    async def reverse(request: bytes) -> bytes:
        return request[::-1]

    await b.serve("coexplore/r/q", reverse)
    assert await served(a, "coexplore/r/q") == b"gnip"
    assert await a.request("coexplore/r/q", b"abc") == b"cba"


async def test_request_without_server_is_a_bus_error(bus_pair: tuple[Any, Any]) -> None:
    a, _ = bus_pair
    with pytest.raises(BusError):
        await a.request("coexplore/r/nobody", b"", timeout_s=0.3)


async def test_failing_handler_is_a_bus_error_not_a_crash(bus_pair: tuple[Any, Any]) -> None:
    a, b = bus_pair

    async def broken(request: bytes) -> bytes:
        if request == b"ping":
            return b"pong"
        raise ValueError("bad request")

    await b.serve("coexplore/r/broken", broken)
    assert await served(a, "coexplore/r/broken") == b"pong"
    with pytest.raises(BusError):
        await a.request("coexplore/r/broken", b"boom", timeout_s=1.0)
    assert await a.request("coexplore/r/broken", b"ping") == b"pong"


async def test_liveliness_appears_and_vanishes(bus_pair: tuple[Any, Any]) -> None:
    a, b = bus_pair
    watch = await b.watch_liveliness("coexplore/r/alive/*")
    token = await a.declare_liveliness("coexplore/r/alive/mapping")
    event = await asyncio.wait_for(watch.__anext__(), 5)
    assert (event.key, event.alive) == ("coexplore/r/alive/mapping", True)
    await token.close()
    event = await asyncio.wait_for(watch.__anext__(), 5)
    assert (event.key, event.alive) == ("coexplore/r/alive/mapping", False)


async def test_existing_tokens_are_reported_to_a_new_watch(bus_pair: tuple[Any, Any]) -> None:
    a, b = bus_pair
    await a.declare_liveliness("coexplore/r/alive/planner")
    async with asyncio.timeout(10):
        while True:
            watch = await b.watch_liveliness("coexplore/r/alive/*")
            try:
                event = await asyncio.wait_for(watch.__anext__(), 0.2)
                break
            except TimeoutError:
                await watch.close()
    assert event.alive and event.key.endswith("planner")


async def test_closed_bus_refuses_to_publish(bus_pair: tuple[Any, Any]) -> None:
    a, _ = bus_pair
    await a.close()
    with pytest.raises(BusError):
        await a.publish("coexplore/r/x", b"")
    await a.close()  # idempotent

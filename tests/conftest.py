"""Shared fixtures: free ports, a zenoh router on loopback, bus pairs for both transports."""

from __future__ import annotations

import socket
from collections.abc import AsyncIterator, Iterator
from typing import Any

import pytest

from common.settings import BusParams


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


@pytest.fixture
def zenoh_router() -> Iterator[str]:
    """A zenoh router on a free loopback port; yields its endpoint."""
    from common.bus.zenoh_bus import open_router

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    session = open_router((endpoint,))
    try:
        yield endpoint
    finally:
        session.close()


@pytest.fixture(params=["memory", pytest.param("zenoh", marks=pytest.mark.zenoh)])
async def bus_pair(request: pytest.FixtureRequest) -> AsyncIterator[tuple[Any, Any]]:
    """Two buses that see each other, over each transport."""
    if request.param == "memory":
        from common.bus.memory import InMemoryNetwork

        net = InMemoryNetwork()
        a, b = net.bus(), net.bus()
    else:
        from common.bus.zenoh_bus import open_bus

        endpoint = request.getfixturevalue("zenoh_router")
        params = BusParams(connect=(endpoint,))
        a, b = await open_bus(params), await open_bus(params)
    try:
        yield a, b
    finally:
        await a.close()
        await b.close()

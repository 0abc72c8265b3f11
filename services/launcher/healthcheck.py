"""Health of a service, as compose's healthcheck and ``coexplore up`` ask for it.

``python -m services.launcher.healthcheck NAME`` exits 0 when NAME is healthy:
the router accepts a zenoh session; the VLM stub answers ``GET /models``; every other
service holds its liveliness token (declared once its subscriptions are in place).
"""

from __future__ import annotations

import asyncio
import sys

import httpx

from common import keys
from common.bus.base import Bus, BusError
from common.bus.zenoh_bus import open_bus
from common.settings import Settings


async def check(name: str, settings: Settings, bus: Bus | None = None) -> bool:
    """Whether service ``name`` is healthy now (one probe, no retries)."""
    if name == "vlm_stub":
        try:
            async with httpx.AsyncClient(timeout=2.0) as client:
                response = await client.get(settings.vlm.url.rstrip("/") + "/models")
            return response.status_code == 200
        except httpx.HTTPError:
            return False
    if bus is not None:
        return await _alive(bus, name, settings)
    try:
        own: Bus = await open_bus(settings.bus.model_copy(update={"connect_timeout_s": 2.0}))
    except BusError:
        return False
    try:
        return name == "router" or await _alive(own, name, settings)
    finally:
        await own.close()


async def _alive(bus: Bus, name: str, settings: Settings) -> bool:
    """Whether the liveliness token of ``name`` is up."""
    watch = await bus.watch_liveliness(keys.liveliness(settings.robot_id, name))
    try:
        event = await asyncio.wait_for(watch.__anext__(), 1.0)
        return bool(event.alive)
    except (TimeoutError, StopAsyncIteration):
        return False
    finally:
        await watch.close()


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1:
        print("usage: python -m services.launcher.healthcheck SERVICE", file=sys.stderr)
        return 2
    healthy = asyncio.run(check(args[0], Settings()))
    return 0 if healthy else 1


if __name__ == "__main__":
    sys.exit(main())

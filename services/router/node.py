"""The zenoh router of a deployment: a Python session in router mode (ARCHITECTURE.md §3).

Every other process connects to it as a client; across machines, point their
``COEXPLORE_BUS__CONNECT`` at this router's listening endpoint.
"""

from __future__ import annotations

import argparse
import asyncio
import logging

from common.bus.zenoh_bus import open_router
from common.settings import Settings

log = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--listen",
        action="append",
        default=None,
        help="endpoint to listen on (repeatable), default tcp/0.0.0.0:7447",
    )


async def serve(settings: Settings, args: argparse.Namespace, stop: asyncio.Event) -> int:
    listen = tuple(args.listen or settings.bus.listen or ("tcp/0.0.0.0:7447",))
    session = await asyncio.to_thread(open_router, listen)
    log.info("zenoh router listening on %s", ", ".join(listen))
    try:
        await stop.wait()
    finally:
        await asyncio.wait_for(asyncio.to_thread(session.close), settings.bus.close_timeout_s)
    return 0

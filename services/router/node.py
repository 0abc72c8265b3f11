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
        help="endpoint to listen on (repeatable), default tcp/127.0.0.1:7447 (loopback: "
        "give tcp/0.0.0.0:7447, or a deploy/zenoh config, to serve other machines)",
    )
    parser.add_argument(
        "--config",
        default=None,
        help="zenoh JSON5 configuration (deploy/zenoh/*.json5: TLS, users, access control); "
        "default settings bus.config_file",
    )


async def serve(settings: Settings, args: argparse.Namespace, stop: asyncio.Event) -> int:
    config = args.config or settings.bus.config_file
    default = () if config else ("tcp/127.0.0.1:7447",)
    listen = tuple(args.listen or settings.bus.listen or default)
    session = await asyncio.to_thread(open_router, listen, config)
    log.info("zenoh router listening on %s", ", ".join(listen) or f"what {config} names")
    try:
        await stop.wait()
    finally:
        await asyncio.wait_for(asyncio.to_thread(session.close), settings.bus.close_timeout_s)
    return 0

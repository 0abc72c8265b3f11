"""viewer: a live Foxglove view of one robot (what it senses, maps, believes and plans).

It subscribes to the robot's bus keys, turns each message into Foxglove messages
(:class:`services.viewer.view.RobotView`, pure) and streams them from a Foxglove WebSocket
server (the ``foxglove-sdk`` package; open ``ws://HOST:PORT`` in Foxglove). It only
listens: it is no lockstep participant, publishes nothing on the bus, and its
subscriptions to the camera and the scan keep only the newest messages, so a slow viewer
drops frames instead of holding anything up. Its liveliness token (``alive/viewer``) is
declared once the server listens and the subscriptions are in place.

With ``--house`` (simulation) it also shows the true objects of that house on
``/truth/objects``; with ``--mission`` the formula on ``/mission/state``.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import logging
import time

import foxglove
from foxglove import Context
from foxglove.websocket import ChannelView, Client, ServerListener

from common import keys
from common.bus.base import Bus, Subscription
from common.bus.zenoh_bus import open_bus
from common.settings import Settings
from services.viewer.sink import ViewChannels
from services.viewer.view import RobotView

log = logging.getLogger(__name__)

DEFAULT_PORT = 8765
#: Newest-only inboxes for the large or frequent sensor streams.
_KEEP_LAST = {"sensors/camera": 2, "sensors/scan": 4}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--host", default="127.0.0.1", help="address to listen on (0.0.0.0: all)")
    parser.add_argument(
        "--port", type=int, default=DEFAULT_PORT, help=f"WebSocket port (default {DEFAULT_PORT})"
    )
    parser.add_argument(
        "--house",
        default="",
        help="the simulated house (two_room, generated, a ProcTHOR JSON): show its true objects",
    )
    parser.add_argument("--mission", default="", help="mission file: show its formula")
    parser.add_argument("--placeholders", default="", help="values of the mission's placeholders")


def serves(args: argparse.Namespace) -> bool:
    return True


def build_view(
    settings: Settings, house: str = "", mission: str = "", placeholders: str = ""
) -> RobotView:
    """The view, with the true objects of ``house`` and the formula of ``mission`` when
    they load (a view concern: a bad file is logged, never fatal)."""
    truth = None
    if house:
        from common.world.load import load_house

        try:
            truth = load_house(house, settings.seed).objects
        except (OSError, ValueError, KeyError) as exc:
            log.warning("no ground truth: cannot load house %r: %s", house, exc)
    formula = ""
    if mission:
        from common.ltlf.mission_file import load_mission, parse_placeholders

        try:
            spec = load_mission(mission, parse_placeholders(placeholders) or None)
            formula = spec.formula
        except (OSError, ValueError) as exc:
            log.warning("no formula: cannot load mission %r: %s", mission, exc)
    return RobotView(settings, formula=formula, truth=truth)


class _Listener(ServerListener):
    """Gives a client that subscribes to a channel its newest message at once."""

    def __init__(self, loop: asyncio.AbstractEventLoop, channels: ViewChannels) -> None:
        self._loop = loop
        self._channels = channels

    def on_subscribe(self, client: Client, channel: ChannelView) -> None:
        # Called on the server's thread: hand over to the loop.
        self._loop.call_soon_threadsafe(self._channels.resend, str(channel.topic))


async def _pump(sub: Subscription, view: RobotView, channels: ViewChannels) -> None:
    async for sample in sub:
        channels.log(view.feed(sample.key, sample.payload), time.time_ns())


async def run_view(
    bus: Bus,
    view: RobotView,
    channels: ViewChannels,
    stop: asyncio.Event,
    *,
    ready: asyncio.Event | None = None,
) -> None:
    """Stream ``view`` of the bus to ``channels`` until ``stop`` is set."""
    subs = [bus.subscribe(key, keep_last=_keep_last(key)) for key in view.keys]
    tasks = [asyncio.create_task(_pump(sub, view, channels)) for sub in subs]
    token = await bus.declare_liveliness(keys.liveliness(view.robot, "viewer"))
    channels.log(view.initial(), time.time_ns())
    if ready is not None:
        ready.set()
    try:
        await stop.wait()
    finally:
        for task in tasks:
            task.cancel()
        for task in tasks:
            with contextlib.suppress(asyncio.CancelledError):
                await task
        await token.close()
        for sub in subs:
            await sub.close()


def _keep_last(key: str) -> int | None:
    for suffix, n in _KEEP_LAST.items():
        if key.endswith(suffix):
            return n
    return None


async def serve(settings: Settings, args: argparse.Namespace, stop: asyncio.Event) -> int:
    """Run the WebSocket server and the view until ``stop`` is set."""
    view = build_view(settings, args.house, args.mission, args.placeholders)
    context = Context()
    channels = ViewChannels(context)
    server = foxglove.start_server(
        name=f"coexplore {settings.robot_id}",
        host=args.host,
        port=args.port,
        context=context,
        server_listener=_Listener(asyncio.get_running_loop(), channels),
    )
    log.info("Foxglove WebSocket server on ws://%s:%d", args.host, server.port)
    bus = await open_bus(settings.bus)
    try:
        await run_view(bus, view, channels, stop)
    finally:
        await bus.close()
        channels.close()
        server.stop()
        log.info("viewer stopped: %s", dict(view.counters))
    return 0

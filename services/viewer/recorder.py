"""``coexplore record``: the bus of one robot to an MCAP file that Foxglove opens and
``sim_bridge --replay`` plays (layout: :mod:`common.recording_format`).

Every sample is written twice: as it was, on a raw channel named by its key (replay, and
any tool that reads the wire contract), and as what the live viewer shows, on the
Foxglove channels of :mod:`services.viewer.topics` (the same :class:`RobotView`). The log
time of both is the receive time. The file is written by the Foxglove SDK's MCAP writer
(zstd chunks, a summary with statistics and indexes).
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import signal
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import foxglove
from foxglove import Channel, Context, Schema
from foxglove.mcap import MCAPWriteOptions

from common import keys
from common.bus.base import Bus
from common.recording_format import (
    METADATA_NAME,
    PROFILE,
    RAW_ENCODING,
    RAW_METADATA,
    RAW_SCHEMA_NAME,
)
from common.settings import Settings
from services.viewer.sink import ViewChannels
from services.viewer.view import RobotView

#: Called after every sample with (messages written, payload bytes so far).
ProgressFn = Callable[[int, int], None]


class McapRecorder:
    """Writes bus samples to an MCAP file: raw channels and the Foxglove view."""

    def __init__(
        self,
        path: str | Path,
        view: RobotView,
        *,
        metadata: dict[str, str] | None = None,
    ) -> None:
        self.context = Context()
        self._writer = foxglove.open_mcap(
            path,
            allow_overwrite=True,
            context=self.context,
            writer_options=MCAPWriteOptions(profile=PROFILE),
        )
        self.view = view
        self.channels = ViewChannels(self.context)
        self._raw: dict[str, Channel] = {}
        self._schema = Schema(name=RAW_SCHEMA_NAME, encoding="", data=b"")
        self.count = 0
        self.bytes = 0
        if metadata:
            self._writer.write_metadata(METADATA_NAME, metadata)
        self.channels.log(view.initial(), time.time_ns())

    def write(self, log_time_ns: int, key: str, payload: bytes) -> None:
        channel = self._raw.get(key)
        if channel is None:
            channel = Channel(
                key,
                message_encoding=RAW_ENCODING,
                schema=self._schema,
                context=self.context,
                metadata=dict(RAW_METADATA),
            )
            self._raw[key] = channel
        channel.log(bytes(payload), log_time=log_time_ns)
        self.channels.log(self.view.feed(key, bytes(payload)), log_time_ns)
        self.count += 1
        self.bytes += len(payload)

    def finish(self) -> None:
        self.channels.close()
        for channel in self._raw.values():
            channel.close()
        self._writer.close()


async def record(
    bus: Bus,
    path: str | Path,
    robot_id: str,
    *,
    view: RobotView | None = None,
    duration_s: float | None = None,
    max_messages: int | None = None,
    stop: asyncio.Event | None = None,
    clock_ns: Callable[[], int] = time.time_ns,
    progress: ProgressFn | None = None,
) -> int:
    """Record every sample of ``robot_id`` into ``path`` until ``duration_s`` elapses,
    ``max_messages`` are written, ``stop`` is set or the subscription ends; the count of
    bus messages written."""
    loop = asyncio.get_running_loop()
    deadline = None if duration_s is None else loop.time() + duration_s
    sub = bus.subscribe(keys.everything(robot_id))
    stopper = asyncio.ensure_future(stop.wait()) if stop is not None else None
    if view is None:
        view = RobotView(Settings(robot_id=robot_id))
    recorder = await asyncio.to_thread(
        McapRecorder,
        path,
        view,
        metadata={"robot_id": robot_id, "payload": "common.codec msgpack envelope"},
    )
    try:
        while max_messages is None or recorder.count < max_messages:
            timeout = None if deadline is None else max(0.0, deadline - loop.time())
            if timeout == 0.0:
                break
            nxt = asyncio.ensure_future(sub.__anext__())
            waiters: set[asyncio.Future[Any]] = {nxt}
            if stopper is not None:
                waiters.add(stopper)
            done, _ = await asyncio.wait(
                waiters, timeout=timeout, return_when=asyncio.FIRST_COMPLETED
            )
            if nxt not in done:
                nxt.cancel()
                with contextlib.suppress(asyncio.CancelledError, StopAsyncIteration):
                    await nxt
                break
            try:
                sample = nxt.result()
            except StopAsyncIteration:
                break
            recorder.write(clock_ns(), sample.key, sample.payload)
            if progress is not None:
                progress(recorder.count, recorder.bytes)
    finally:
        recorder.finish()
        if stopper is not None:
            stopper.cancel()
        await sub.close()
    return recorder.count


def main(argv: list[str]) -> int:
    """``coexplore record --out FILE [--robot R] [--duration S] [--house H] [--mission F]``."""
    parser = argparse.ArgumentParser(
        prog="coexplore record",
        description="record what flows on the bus to an MCAP file that Foxglove opens "
        "(raw bus messages and the Foxglove view) and sim_bridge --replay plays",
    )
    parser.add_argument("--out", required=True, help="output .mcap file")
    parser.add_argument("--robot", default=None, help="robot id (default: from settings)")
    parser.add_argument(
        "--duration", type=float, default=None, help="seconds (default: until Ctrl-C)"
    )
    parser.add_argument("--house", default="", help="simulated house: record its true objects")
    parser.add_argument("--mission", default="", help="mission file: record its formula")
    parser.add_argument("--placeholders", default="", help="values of the mission's placeholders")
    args = parser.parse_args(argv)

    from bench.progress import Progress
    from services.viewer.node import build_view

    base = Settings()
    settings = base.model_copy(update={"robot_id": args.robot}) if args.robot else base
    view = build_view(settings, args.house, args.mission, args.placeholders)

    async def run(bar: Progress) -> int:
        from common.bus.zenoh_bus import open_bus

        stop = asyncio.Event()
        loop = asyncio.get_running_loop()
        for sig in (signal.SIGINT, signal.SIGTERM):
            with contextlib.suppress(NotImplementedError, RuntimeError):
                loop.add_signal_handler(sig, stop.set)
        started = loop.time()

        def show(count: int, size: int) -> None:
            elapsed = loop.time() - started
            detail = f"{size / 1e6:.1f} MB" + (f", {count} messages" if args.duration else "")
            bar.update(elapsed if args.duration else count, detail)

        bus = await open_bus(settings.bus)
        try:
            return await record(
                bus,
                args.out,
                settings.robot_id,
                view=view,
                duration_s=args.duration,
                stop=stop,
                progress=show,
            )
        finally:
            await bus.close()

    unit = "s" if args.duration else "messages"
    try:
        with Progress("recording", total=args.duration, unit=unit) as bar:
            count = asyncio.run(run(bar))
    except Exception as exc:  # report transport and file errors as a failed command
        print(f"coexplore record: {exc}", file=sys.stderr)
        return 1
    print(f"{args.out}: {count} messages")
    return 0

"""`coexplore up --foxglove`: a client of the Foxglove WebSocket protocol sees every channel
of the view advertised, subscribes to all of them and decodes every message it gets
against the advertised schema, for a whole episode; the viewer only listens (the episode
has the same trajectory as without it, in one process)."""

from __future__ import annotations

import asyncio
import base64
import json
import re
import socket
import struct
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path
from typing import Any

import pytest
import websockets

from bench.episode import run_in_process
from services.viewer import topics
from services.viewer.readback import json_decoder, protobuf_decoder

REPO = Path(__file__).resolve().parents[2]
pytestmark = [pytest.mark.e2e, pytest.mark.zenoh, pytest.mark.slow]
#: The protocol's subprotocol names: the SDK's current one and the original.
SUBPROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"]
MESSAGE_DATA = 0x01


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def decoder_for(channel: dict[str, Any]) -> Any:
    if channel["encoding"] == "json":
        return json_decoder(channel["schema"])
    assert channel["encoding"] == "protobuf" and channel["schemaEncoding"] == "protobuf"
    return protobuf_decoder(channel["schemaName"], base64.b64decode(channel["schema"]))


async def watch(
    port: int, deadline_s: float
) -> tuple[dict[str, dict[str, Any]], Counter[str], dict[str, Any]]:
    """Connect (retrying while the viewer starts), subscribe to every advertised channel,
    decode every message until the server goes away."""
    loop = asyncio.get_running_loop()
    while True:
        try:
            ws = await websockets.connect(
                f"ws://127.0.0.1:{port}", subprotocols=SUBPROTOCOLS, max_size=None
            )  # type: ignore[list-item]
            break
        except OSError:
            assert loop.time() < deadline_s, "the viewer never listened"
            await asyncio.sleep(0.1)  # polling a server that is starting up
    assert ws.subprotocol in SUBPROTOCOLS
    channels: dict[str, dict[str, Any]] = {}
    decoders: dict[int, tuple[str, Any]] = {}
    counts: Counter[str] = Counter()
    last: dict[str, Any] = {}
    next_sub = 0
    try:
        async for frame in ws:
            assert loop.time() < deadline_s, "the episode did not end in time"
            if isinstance(frame, str):
                op = json.loads(frame)
                if op["op"] != "advertise":
                    continue
                subs = []
                for channel in op["channels"]:
                    channels[channel["topic"]] = channel
                    next_sub += 1
                    decoders[next_sub] = (channel["topic"], decoder_for(channel))
                    subs.append({"id": next_sub, "channelId": channel["id"]})
                await ws.send(json.dumps({"op": "subscribe", "subscriptions": subs}))
                continue
            assert frame[0] == MESSAGE_DATA
            sub_id, _log_time = struct.unpack_from("<IQ", frame, 1)
            topic, decode = decoders[sub_id]
            last[topic] = decode(bytes(frame[13:]))  # raises if it breaks its schema
            counts[topic] += 1
    except websockets.ConnectionClosed:
        pass  # the launcher stopped the viewer at the end of the episode
    return channels, counts, last


def test_live_view_streams_a_whole_episode_and_never_changes_it() -> None:
    port = free_port()
    command = [
        sys.executable, "-m", "services.launcher.cli", "up",
        "--seed", "3",
        "--port", str(free_port()),
        "--vlm-port", str(free_port()),
        "--foxglove", str(port),
    ]  # fmt: skip
    proc = subprocess.Popen(
        command, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True
    )
    try:
        channels, counts, last = asyncio.run(watch(port, time.monotonic() + 240))
        output = proc.communicate(timeout=120)[0]
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 0, output[-4000:]
    assert f"Foxglove: open ws://127.0.0.1:{port}" in output
    assert set(channels) == {t.name for t in topics.TOPICS}
    for t in topics.TOPICS:
        expected = "coexplore.MissionView" if t.schema == "json" else t.schema
        assert channels[t.name]["schemaName"] == expected
    missing = {t.name for t in topics.TOPICS} - set(counts)
    assert not missing, f"no message on {missing}"
    # a whole episode: the trajectory starts at the house's start pose and the mission
    # state ends accepted, as the summary says
    from common.world.fixtures import two_room_house

    start = two_room_house().start
    first = last[topics.TRAJECTORY.name].poses[0].position
    assert (first.x, first.y) == pytest.approx((start.x_m, start.y_m), abs=0.05)
    assert last[topics.MISSION.name]["status"] == "accepted"
    assert "outcome     ACCEPTED" in output
    assert counts[topics.POSE.name] > 100
    # the viewer only listens: the same trajectory as the in-process run, which has none
    digest = re.search(r"trajectory\s+([0-9a-f]{64})", output)
    assert digest is not None
    in_process = run_in_process(seed=3)
    assert in_process.summary is not None
    assert in_process.summary.trajectory_sha256 == digest.group(1)


def test_the_viewer_is_optional() -> None:
    """Without --foxglove the compose file's viewer does not start."""
    from services.launcher.compose import load_compose
    from services.launcher.up import DEFAULT_COMPOSE, Launcher, build_parser

    specs = load_compose(DEFAULT_COMPOSE, {})
    assert specs["viewer"].profiles == ("foxglove",)
    assert "viewer" not in Launcher(build_parser().parse_args([])).selected(specs)
    assert "viewer" in Launcher(build_parser().parse_args(["--foxglove"])).selected(specs)
    only = build_parser().parse_args(["--only", "viewer", "--connect", "tcp/robot:7447"])
    assert Launcher(only).selected(specs) == ["viewer"]
    assert build_parser().parse_args(["--foxglove"]).foxglove == 8765
    # the server is on loopback unless --listen-all opens it, like the router
    for argv, host in (
        (["--foxglove", "9001"], "127.0.0.1"),
        (["--foxglove", "--listen-all"], "0.0.0.0"),
    ):
        env = Launcher(build_parser().parse_args(argv)).environment(Path("/tmp"))
        viewer = load_compose(DEFAULT_COMPOSE, env)["viewer"].command
        assert viewer[viewer.index("--host") + 1] == host
    env = Launcher(build_parser().parse_args(["--foxglove", "9001"])).environment(Path("/tmp"))
    viewer = load_compose(DEFAULT_COMPOSE, env)["viewer"].command
    assert viewer[viewer.index("--port") + 1] == "9001"

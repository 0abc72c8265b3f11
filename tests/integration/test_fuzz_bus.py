"""Every subscriber of a whole episode fuzzed at once: 10,000 hostile messages on every
input topic, watermark and clock key (random bytes, truncated msgpack, wrong types and
schema versions, NaN and infinite poses, absurd shapes and sizes, huge strings, forged
future sequence numbers, watermarks of made-up services, messages and clock ticks of
another episode) while the default episode runs in lockstep. No service crashes, no
input task ends, nothing is taken for real data: the episode gives the same trajectory
digest as without the noise (zero accepted messages lost), and the services count what
they dropped.

Not here: clock ticks and watermarks forged in the name of a real service, in the
current episode. Nothing in a payload tells them from the real ones; the access-control
list of deploy/zenoh/robot_secure.json5 refuses them to any session but the robot's
services (tests/deploy/test_secure_bus.py)."""

from __future__ import annotations

import asyncio
import math
import random
from typing import Any

import msgpack
import numpy as np
import pytest

from bench.episode import run_episode
from common import codec, keys
from common.bus.memory import InMemoryNetwork
from common.msgs import (
    ClockTick,
    GridInfo,
    Header,
    Health,
    LaserScan,
    MissionState,
    NavGoal,
    NDArray,
    Pose2D,
    PoseStamped,
    SceneGraph,
    Watermark,
)

pytestmark = [pytest.mark.slow]

ROBOT = "robot1"
N_MESSAGES = 10_000
#: The run's episode id (what `coexplore up` draws): messages of others are dropped.
EPISODE = {"COEXPLORE_EPISODE_ID": "this-run"}
SERVICES = ("sim_bridge", "mapping", "perception", "mission", "planner")
TOPICS = (
    keys.pose(ROBOT),
    keys.scan(ROBOT),
    keys.camera(ROBOT),
    keys.grid(ROBOT),
    keys.frontiers(ROBOT),
    keys.scene_graph(ROBOT),
    keys.mission_dfa(ROBOT),
    keys.mission_state(ROBOT),
    keys.plan(ROBOT),
    keys.nav_goal(ROBOT),
    keys.clock(ROBOT),
    *(keys.watermark(ROBOT, s) for s in SERVICES),
)


def _raw(name: str, body: Any) -> bytes:
    packed: bytes = msgpack.packb([name, body], use_bin_type=True)
    return packed


def _header(rng: random.Random, seq: int | None = None) -> Header:
    return Header(
        robot_id=ROBOT,
        stamp_s=rng.uniform(0, 100),
        seq=rng.randrange(10**6, 10**12) if seq is None else seq,
        tick=rng.randrange(0, 10**6),
        publisher=f"stranger{rng.randrange(1000)}",
    )


def hostile(rng: random.Random) -> tuple[str, bytes]:
    """One hostile (key, payload); the kinds cycle through the module docstring's list."""
    key = rng.choice(TOPICS)
    kind = rng.randrange(13)
    pose = PoseStamped(header=_header(rng), pose=Pose2D(x_m=1.0, y_m=2.0, yaw_rad=0.0))
    if kind == 0:
        return key, rng.randbytes(rng.randrange(0, 300))
    if kind == 1:
        whole = codec.encode(pose)
        return key, whole[: rng.randrange(1, len(whole))]
    if kind == 2:  # a valid message of the wrong type for the key
        health = Health(header=_header(rng), service="x", status="ok")
        return key, codec.encode(health)
    if kind == 3:  # another schema version
        body = pose.model_dump(mode="python")
        body["schema_version"] = 99
        return keys.pose(ROBOT), _raw("PoseStamped", body)
    if kind == 4:  # NaN and infinity where the robot base would read them
        body = NavGoal(
            header=_header(rng, seq=rng.randrange(0, 5)),
            goal_id=1,
            goal=Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0),
            path_xy_m=NDArray.from_array(np.zeros((1, 2))),
        ).model_dump(mode="python")
        body["goal"]["x_m"] = rng.choice([math.nan, math.inf, -math.inf])
        return keys.nav_goal(ROBOT), _raw("NavGoal", body)
    if kind == 5:  # shapes that overflow or lie
        body = LaserScan(
            header=_header(rng, seq=rng.randrange(0, 5)),
            pose=pose.pose,
            angle_min_rad=0.0,
            angle_increment_rad=0.01,
            range_max_m=4.0,
            ranges_m=NDArray.from_array(np.ones(3, np.float32)),
        ).model_dump(mode="python")
        shape = rng.choice([[2**63], [2**32, 2**32], [0, 2**40], [1] * 9])
        body["ranges_m"] = {"data": b"", "shape": shape, "dtype": "float32"}
        return keys.scan(ROBOT), _raw("LaserScan", body)
    if kind == 6:  # a grid claiming 30000^2 cells
        info = GridInfo(resolution_m=0.05, origin_x_m=0, origin_y_m=0, rows=4, cols=4)
        body = {
            "schema_version": 2,
            "kind": "snapshot",
            "header": _header(rng, seq=rng.randrange(0, 5)).model_dump(mode="python"),
            "info": {**info.model_dump(mode="python"), "rows": 30_000, "cols": 30_000},
            "cells": {"data": b"", "shape": [30_000, 30_000], "dtype": "int8"},
        }
        return keys.grid(ROBOT), _raw("GridSnapshot", body)
    if kind == 7:  # a huge string in an otherwise valid message from a stranger
        state = MissionState(
            header=_header(rng, seq=rng.randrange(0, 5)),
            mission_name="x" * 1_000_000,
            dfa_state=0,
            status="accepted",
        )
        return keys.mission_state(ROBOT), codec.encode(state)
    if kind == 8:  # a clock tick of another episode
        tick = ClockTick(
            header=_header(rng).model_copy(update={"episode": "an-earlier-run"}),
            tick=rng.randrange(0, 50),
            dt_s=0.1,
            final=True,
        )
        return keys.clock(ROBOT), codec.encode(tick)
    if kind == 9:  # watermarks of made-up services (a flood of names)
        service = f"fake{rng.randrange(10**6)}"
        mark = Watermark(
            header=_header(rng),
            service=service,
            tick=rng.randrange(0, 50),
            published={keys.scan(ROBOT): 10**9},
        )
        return keys.watermark(ROBOT, "planner"), codec.encode(mark)
    if kind == 10:  # a valid scene graph of another episode
        graph = SceneGraph(
            header=_header(rng, seq=0).model_copy(update={"episode": "an-earlier-run"}),
            objects=(),
            rooms=(),
        )
        return keys.scene_graph(ROBOT), codec.encode(graph)
    if kind == 11:  # a message nested too deep for any decoder
        return key, b"\x91" * 5000 + b"\xc0"
    # a valid pose far ahead in its (stranger's) sequence
    return keys.pose(ROBOT), codec.encode(pose)


async def _fuzzed_episode(seed: int) -> tuple[Any, int]:
    net = InMemoryNetwork(share_messages=True)
    vandal = net.bus()
    rng = random.Random(seed)
    sent = 0

    async def flood() -> None:
        nonlocal sent
        for _ in range(N_MESSAGES):
            key, payload = hostile(rng)
            await vandal.publish(key, payload)
            sent += 1
            if sent % 20 == 0:
                await asyncio.sleep(0)  # interleave with the episode's own messages

    flooding = asyncio.create_task(flood())
    result = await run_episode(seed=0, network=net, extra_env=EPISODE)
    await flooding
    await vandal.close()
    return result, sent


def test_ten_thousand_hostile_messages_change_nothing() -> None:
    clean = asyncio.run(run_episode(seed=0, extra_env=EPISODE))
    fuzzed, sent = asyncio.run(_fuzzed_episode(seed=1))
    assert sent == N_MESSAGES
    assert clean.summary is not None and fuzzed.summary is not None
    assert fuzzed.summary.trajectory_sha256 == clean.summary.trajectory_sha256
    assert fuzzed.summary.outcome == clean.summary.outcome
    dropped: dict[str, int] = {}
    by_reason: dict[str, int] = {}
    for name, result in fuzzed.results.items():
        assert result.final, name
        assert result.counters["input_errors"] == 0, (name, result.counters)
        assert result.counters["tick_errors"] == clean.results[name].counters["tick_errors"]
        reasons = ("malformed", "seq_ahead", "other_episode", "ignored_watermarks")
        reasons += ("unannounced_dropped",)
        dropped[name] = sum(result.counters[c] for c in reasons)
        for c in reasons:
            by_reason[c] = by_reason.get(c, 0) + result.counters[c]
    assert all(dropped[name] > 0 for name in SERVICES), dropped
    total = sum(dropped.values())
    print(f"fuzzed {sent} messages; dropped (summed over the 5 services) {total}: {dropped}")
    print(f"by reason: {by_reason}; lost: 0 (same digest {fuzzed.summary.trajectory_sha256})")

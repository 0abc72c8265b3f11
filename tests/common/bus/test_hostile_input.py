"""Hostile input on the bus: one message never ends an input task, sizes are bounded,
NaN never passes, forged sequence numbers and episodes are dropped and counted, and the
state kept per publisher, producer and tick stays bounded under a flood."""

from __future__ import annotations

import asyncio
import importlib.util
import math
import sys
from pathlib import Path
from typing import Any

import msgpack
import numpy as np
import pytest

from common import codec, keys
from common.bus.memory import InMemoryNetwork
from common.bus.runtime import (
    MAX_JOIN_PENDING,
    MAX_PUBLISHERS,
    SEQ_RESYNC,
    SEQ_WINDOW_LOCKSTEP,
    TICK_WINDOW,
    ServiceRuntime,
)
from common.codec import DecodeError
from common.msgs import (
    MAX_GRID_CELLS,
    ClockTick,
    GridDelta,
    GridInfo,
    GridSnapshot,
    GridTile,
    Header,
    LaserScan,
    MissionSpec,
    NavGoal,
    NDArray,
    Pose2D,
    PoseStamped,
    Watermark,
)
from common.settings import ClockParams, Settings

_spec = importlib.util.spec_from_file_location(
    "toy_services", Path(__file__).with_name("toy_services.py")
)
assert _spec and _spec.loader
toy = importlib.util.module_from_spec(_spec)
sys.modules["toy_services"] = toy
_spec.loader.exec_module(toy)

SETTINGS = Settings(
    clock=ClockParams(watermark_timeout_s=20.0, participants=("mapping", "controller"))
)
ROBOT = SETTINGS.robot_id
H = Header(robot_id=ROBOT, stamp_s=0.0, seq=0)
P = Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0)


def _raw(name: str, body: dict[str, Any]) -> bytes:
    packed: bytes = msgpack.packb([name, body], use_bin_type=True)
    return packed


def _pose_body(**pose: float) -> dict[str, Any]:
    msg = PoseStamped(header=H, pose=P)
    body = msg.model_dump(mode="python")
    body["pose"].update(pose)
    return body


# ----------------------------------------------------------------------- decoder


@pytest.mark.parametrize(
    "shape",
    [
        (2**64 - 1,),  # beyond int64: np.prod raised OverflowError out of the decoder
        (2**32, 2**32),  # wraps to 0 in int64: an empty buffer passed as 2**64 cells
        (1,) * 9,  # too many dimensions
        (0, 2**40),  # zero elements, an absurd dimension
    ],
)
def test_absurd_array_shapes_are_decode_errors(shape: tuple[int, ...]) -> None:
    body = LaserScan(
        header=H,
        pose=P,
        angle_min_rad=0.0,
        angle_increment_rad=0.01,
        range_max_m=4.0,
        ranges_m=NDArray.from_array(np.ones(3, np.float32)),
    ).model_dump(mode="python")
    body["ranges_m"] = {"data": b"", "shape": list(shape), "dtype": "float32"}
    with pytest.raises(DecodeError):
        codec.decode(_raw("LaserScan", body), LaserScan)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_nan_and_infinity_in_poses_are_rejected(value: float) -> None:
    with pytest.raises(DecodeError):
        codec.decode(_raw("PoseStamped", _pose_body(x_m=value)), PoseStamped)
    goal = NavGoal(
        header=H, goal_id=1, goal=P, path_xy_m=NDArray.from_array(np.zeros((2, 2)))
    ).model_dump(mode="python")
    goal["goal"]["y_m"] = value
    with pytest.raises(DecodeError):
        codec.decode(_raw("NavGoal", goal), NavGoal)
    goal["goal"]["y_m"] = 0.0
    goal["path_xy_m"] = NDArray.from_array(np.array([[0.0, value]])).model_dump(mode="python")
    with pytest.raises(DecodeError):
        codec.decode(_raw("NavGoal", goal), NavGoal)


def test_sizes_from_the_bus_are_bounded() -> None:
    scan = dict(
        header=H,
        pose=P,
        angle_min_rad=0.0,
        angle_increment_rad=0.01,
        ranges_m=NDArray.from_array(np.ones(3, np.float32)),
    )
    with pytest.raises(ValueError, match="range_max_m"):
        LaserScan(**scan, range_max_m=500.0)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="beams"):
        LaserScan(
            **{**scan, "ranges_m": NDArray.from_array(np.ones(20_000, np.float32))},  # type: ignore[arg-type]
            range_max_m=4.0,
        )
    with pytest.raises(ValueError, match="cells"):
        GridInfo(resolution_m=0.05, origin_x_m=0, origin_y_m=0, rows=30_000, cols=30_000)
    assert MAX_GRID_CELLS < 30_000**2
    info = GridInfo(resolution_m=0.05, origin_x_m=0, origin_y_m=0, rows=4, cols=4)
    with pytest.raises(ValueError, match="grid"):
        GridSnapshot(header=H, info=info, cells=NDArray.from_array(np.zeros((2, 8), np.int8)))
    with pytest.raises(ValueError, match="outside"):
        GridDelta(
            header=H,
            info=info,
            base_seq=0,
            tiles=(GridTile(row0=3, col0=0, cells=NDArray.from_array(np.zeros((2, 2), np.int8))),),
        )
    with pytest.raises(ValueError, match="atoms"):
        MissionSpec(
            name="m", formula="F a0", atoms={f"a{i}": {"object": "sofa"} for i in range(100)}
        )
    with pytest.raises(ValueError, match="characters"):
        MissionSpec(name="m", formula="F a" + " & F a" * 10_000, atoms={"a": {"object": "sofa"}})


# -------------------------------------------------------------- runtime, in a run


async def _episode(net: InMemoryNetwork, ticks: int, attack: Any = None) -> tuple[list[float], Any]:
    """The toy episode of ``test_runtime``; ``attack(runtimes)`` runs once it has begun."""
    master = toy.ToyMaster(ROBOT, ticks)
    doubler = toy.ToyDoubler(ROBOT)
    controller = toy.ToyController(ROBOT)
    runtimes = [
        ServiceRuntime(master, net.bus(), SETTINGS),
        ServiceRuntime(doubler, net.bus(), SETTINGS),
        ServiceRuntime(controller, net.bus(), SETTINGS),
    ]
    started = asyncio.Event()
    inner = doubler.on_tick

    async def on_tick(ctx: Any) -> None:
        await inner(ctx)
        started.set()

    doubler.on_tick = on_tick
    task = asyncio.gather(*(r.run() for r in runtimes))
    if attack is not None:
        await started.wait()
        await attack(runtimes)
    results = await asyncio.wait_for(task, 60)
    assert all(r.final for r in results)
    assert doubler.seen == list(range(ticks))
    return list(master.trace), runtimes


async def test_a_hostile_message_never_ends_an_input_and_the_run_is_unchanged() -> None:
    reference, _ = await _episode(InMemoryNetwork(), 20)
    net = InMemoryNetwork()
    vandal = net.bus()

    async def attack(runtimes: list[ServiceRuntime]) -> None:
        overflow = _pose_body()
        overflow_scan = {"data": b"", "shape": [2**63], "dtype": "float32"}
        for payload in (
            _raw("PoseStamped", _pose_body(x_m=math.nan)),
            _raw("LaserScan", {**overflow, "ranges_m": overflow_scan}),
            _raw("PoseStamped", {**overflow, "header": {**overflow["header"], "seq": 2**64 - 1}}),
            b"\x92\xa0",
            b"\xdd\xff\xff\xff\xff",  # an array claiming 4 G elements
        ):
            await vandal.publish(keys.pose(ROBOT), payload)

    trace, runtimes = await _episode(net, 20, attack)
    assert trace == reference
    assert runtimes[1].counters["malformed"] == 4
    assert runtimes[1].counters["seq_ahead"] == 1  # the valid message with seq 2**64 - 1
    assert runtimes[1].counters["input_errors"] == 0


async def test_forged_future_sequence_numbers_do_not_make_lockstep_skip_real_data() -> None:
    reference, _ = await _episode(InMemoryNetwork(), 20)
    net = InMemoryNetwork()
    vandal = net.bus()

    async def attack(runtimes: list[ServiceRuntime]) -> None:
        master = runtimes[0]
        # The master's own publisher id, forged, far ahead (dropped); a stranger's id just
        # ahead (held apart: lockstep consumes only what the producer's watermarks name).
        # A forgery of the producer's id *within* the window needs the access control of
        # deploy/ to be refused; it can replace one message, never blind the input.
        forgeries = [(10**12, master.publisher), (10**9, master.publisher)]
        forgeries += [(10**6, master.publisher), (5, "stranger"), (6, "stranger")]
        for seq, publisher in forgeries:
            header = Header(robot_id=ROBOT, stamp_s=0.0, seq=seq, publisher=publisher)
            forged = PoseStamped(header=header, pose=Pose2D(x_m=99.0, y_m=0.0, yaw_rad=0.0))
            await vandal.publish(keys.pose(ROBOT), codec.encode(forged))

    trace, runtimes = await _episode(net, 20, attack)
    assert trace == reference
    assert runtimes[1].counters["seq_ahead"] == 3


async def test_messages_of_another_episode_are_dropped() -> None:
    settings = SETTINGS.model_copy(update={"episode_id": "ep-1"})
    runtime = ServiceRuntime(toy.ToyDoubler(ROBOT), InMemoryNetwork().bus(), settings)
    state = runtime._inputs[keys.pose(ROBOT)]
    orphan = Header(robot_id=ROBOT, stamp_s=0.0, seq=0, episode="ep-0", publisher="old")
    assert runtime._foreign(orphan)
    ours = orphan.model_copy(update={"episode": "ep-1"})
    assert not runtime._foreign(ours)
    assert not runtime._foreign(orphan.model_copy(update={"episode": ""}))  # unknown
    runtime._accept(state, ours, PoseStamped(header=ours, pose=P))
    assert runtime.counters["other_episode"] == 1
    ctx = await runtime._run_tick(0, 0.0, 0.1)
    stamped = ctx.header(keys.frontiers(ROBOT))
    assert (stamped.episode, stamped.publisher) == ("ep-1", runtime.publisher)


# ----------------------------------------------------------- runtime, real time


def _realtime(service: Any) -> ServiceRuntime:
    settings = SETTINGS.model_copy(
        update={"clock": SETTINGS.clock.model_copy(update={"mode": "realtime"})}
    )
    return ServiceRuntime(service, InMemoryNetwork().bus(), settings)


def _goal(seq: int, x: float, publisher: str) -> tuple[Header, PoseStamped]:
    header = Header(robot_id=ROBOT, stamp_s=0.0, seq=seq, publisher=publisher)
    return header, PoseStamped(header=header, pose=Pose2D(x_m=x, y_m=0.0, yaw_rad=0.0))


def test_a_huge_sequence_number_cannot_hijack_a_realtime_input() -> None:
    runtime = _realtime(toy.ToyMaster(ROBOT, 10))
    key = keys.nav_goal(ROBOT)
    state = runtime._inputs[key]
    runtime._accept(state, *_goal(0, 1.0, "planner"))
    # The real publisher's id with a huge seq: dropped; a stranger's: its own stream.
    runtime._accept(state, *_goal(2**62, 50.0, "planner"))
    runtime._accept(state, *_goal(2**62, 60.0, "stranger"))
    assert runtime.counters["seq_ahead"] == 1
    first = runtime._take_inbox(0)[key]
    assert [m.pose.x_m for m in first] == [1.0, 60.0]  # type: ignore[attr-defined]
    # The real planner keeps steering: nothing of it is taken for a duplicate.
    for seq in range(1, 6):
        runtime._accept(state, *_goal(seq, float(seq + 1), "planner"))
    later = runtime._take_inbox(1)[key]
    assert [m.pose.x_m for m in later] == [2.0, 3.0, 4.0, 5.0, 6.0]  # type: ignore[attr-defined]
    assert runtime.counters["duplicates"] == 0


def test_a_publisher_that_really_jumps_is_followed_after_a_while() -> None:
    runtime = _realtime(toy.ToyMaster(ROBOT, 10))
    key = keys.nav_goal(ROBOT)
    state = runtime._inputs[key]
    runtime._accept(state, *_goal(0, 1.0, "planner"))
    for k in range(SEQ_RESYNC):
        runtime._accept(state, *_goal(100_000 + k, 2.0, "planner"))
    assert runtime.counters["seq_ahead"] == SEQ_RESYNC - 1
    assert runtime.counters["seq_resync"] == 1
    assert len(runtime._take_inbox(0)[key]) == 2


def test_flooded_state_stays_bounded() -> None:
    runtime = ServiceRuntime(toy.ToyDoubler(ROBOT), InMemoryNetwork().bus(), SETTINGS)
    state = runtime._inputs[keys.pose(ROBOT)]
    for k in range(10_000):
        header, msg = _goal(k % 5000 * 7 + 10**6 * (k % 3), 0.0, f"p{k % 40}")
        runtime._accept(state, header, msg)
        runtime._note_watermark(f"fake{k}", k, "x", {keys.pose(ROBOT): k})
        runtime._note_watermark("sim_bridge", k, f"pub{k}", {keys.pose(ROBOT): k})
        runtime._file_tick(ClockTick(header=H, tick=k, dt_s=0.1))
    assert len(state.streams) <= MAX_PUBLISHERS
    assert len(state.join_pending) <= MAX_JOIN_PENDING
    assert all(len(s.received) <= SEQ_WINDOW_LOCKSTEP + 1 for s in state.streams.values())
    assert len(state.announced) <= MAX_PUBLISHERS
    assert set(runtime._watermarks) == {"sim_bridge"}
    assert len(runtime._watermarks["sim_bridge"]) <= TICK_WINDOW + 5
    assert len(runtime._ticks) <= TICK_WINDOW + 1
    assert runtime.counters["ignored_watermarks"] == 10_000
    wm = Watermark(header=H, service="x" * 10, tick=0)
    assert codec.decode(codec.encode(wm), Watermark) == wm

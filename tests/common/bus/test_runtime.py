"""The lockstep runtime: same trajectory over both transports, at any speed; malformed
input counted and dropped; lost messages recovered by resending."""

from __future__ import annotations

import asyncio
import importlib.util
import sys
from pathlib import Path
from typing import Any

import pytest

from common import codec, keys
from common.bus.memory import InMemoryBus, InMemoryNetwork
from common.bus.runtime import ServiceRuntime
from common.msgs import Watermark
from common.settings import BusParams, ClockParams, Settings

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


async def _episode(buses: list[Any], ticks: int = 30, delay_s: float = 0.0) -> list[float]:
    master = toy.ToyMaster(ROBOT, ticks)
    doubler = toy.ToyDoubler(ROBOT)
    controller = toy.ToyController(ROBOT)
    if delay_s:
        inner = doubler.on_tick

        async def slow(ctx: Any) -> None:
            await asyncio.sleep(delay_s * (ctx.tick % 3))  # uneven service speed
            await inner(ctx)

        doubler.on_tick = slow  # type: ignore[method-assign]
    runtimes = [
        ServiceRuntime(master, buses[0], SETTINGS),
        ServiceRuntime(doubler, buses[1], SETTINGS),
        ServiceRuntime(controller, buses[2], SETTINGS),
    ]
    results = await asyncio.wait_for(asyncio.gather(*(r.run() for r in runtimes)), 60)
    assert all(r.final for r in results)
    assert doubler.seen == list(range(ticks))
    trace: list[float] = master.trace
    return trace


async def test_lockstep_is_deterministic_in_memory() -> None:
    net = InMemoryNetwork()
    first = await _episode([net.bus(), net.bus(), net.bus()])
    net = InMemoryNetwork()
    second = await _episode([net.bus(), net.bus(), net.bus()], delay_s=0.002)
    assert first == second
    assert first[1] == 0.5  # the controller's first goal (2*0+1) reached the master at tick 1


async def test_shared_messages_give_the_same_run_without_decoding() -> None:
    net = InMemoryNetwork()
    reference = await _episode([net.bus(), net.bus(), net.bus()])
    shared = InMemoryNetwork(share_messages=True)
    listener = shared.bus()
    sub = listener.subscribe(keys.all_watermarks(ROBOT))
    assert await _episode([shared.bus(), shared.bus(), shared.bus()]) == reference
    sample = sub.inbox.get_nowait()
    assert sample is not None and sample.message is not None
    assert codec.decode(sample.payload, Watermark) == sample.message
    await listener.close()


async def test_shared_network_still_decodes_plain_bytes() -> None:
    shared = InMemoryNetwork(share_messages=True)
    bus = shared.bus()
    sub = bus.subscribe("a/**")
    await bus.publish("a/b", b"raw")
    sample = await sub.__anext__()
    assert sample.payload == b"raw" and sample.message is None
    await bus.close()


@pytest.mark.zenoh
async def test_lockstep_over_zenoh_equals_in_memory(zenoh_router: str) -> None:
    from common.bus.zenoh_bus import open_bus

    net = InMemoryNetwork()
    reference = await _episode([net.bus(), net.bus(), net.bus()])
    params = BusParams(connect=(zenoh_router,))
    buses = [await open_bus(params) for _ in range(3)]
    try:
        over_zenoh = await _episode(buses, delay_s=0.001)
    finally:
        for bus in buses:
            await bus.close()
    assert over_zenoh == reference


async def test_malformed_input_is_counted_and_dropped() -> None:
    net = InMemoryNetwork()
    buses = [net.bus(), net.bus(), net.bus()]
    vandal = net.bus()
    doubler_rt: list[ServiceRuntime] = []
    original_init = ServiceRuntime.__init__

    def spy(self: ServiceRuntime, *args: Any, **kwargs: Any) -> None:
        original_init(self, *args, **kwargs)
        if self.service.name == "mapping":
            doubler_rt.append(self)

    ServiceRuntime.__init__ = spy  # type: ignore[method-assign]
    try:
        task = asyncio.create_task(_episode(buses, ticks=10))
        for _ in range(20):
            await asyncio.sleep(0)
        await vandal.publish(keys.pose(ROBOT), b"\x93garbage")
        await vandal.publish(keys.pose(ROBOT), b"")
        trace = await task
    finally:
        ServiceRuntime.__init__ = original_init  # type: ignore[method-assign]
    net2 = InMemoryNetwork()
    assert trace == await _episode([net2.bus(), net2.bus(), net2.bus()], ticks=10)
    assert doubler_rt[0].counters["malformed"] == 2


class _LossyBus(InMemoryBus):
    """Drops the first message published on each of the given keys."""

    def __init__(self, net: InMemoryNetwork, lose: set[str]) -> None:
        super().__init__(net)
        self._lose = set(lose)

    async def publish(self, key: str, payload: bytes, *, large: bool = False) -> None:
        if key in self._lose:
            self._lose.discard(key)
            return
        await super().publish(key, payload, large=large)


async def test_lost_messages_are_resent_and_the_run_is_unchanged() -> None:
    net = InMemoryNetwork()
    reference = await _episode([net.bus(), net.bus(), net.bus()], ticks=12)
    net = InMemoryNetwork()
    lossy_master = _LossyBus(net, {keys.pose(ROBOT)})
    lossy_doubler = _LossyBus(net, {keys.watermark(ROBOT, "mapping")})
    lossy_controller = _LossyBus(net, {keys.nav_goal(ROBOT)})
    fast = SETTINGS
    master = toy.ToyMaster(ROBOT, 12)
    doubler = toy.ToyDoubler(ROBOT)
    controller = toy.ToyController(ROBOT)
    runtimes = [
        ServiceRuntime(master, lossy_master, fast, resend_after_s=0.05),
        ServiceRuntime(doubler, lossy_doubler, fast, resend_after_s=0.05),
        ServiceRuntime(controller, lossy_controller, fast, resend_after_s=0.05),
    ]
    results = await asyncio.wait_for(asyncio.gather(*(r.run() for r in runtimes)), 30)
    assert master.trace == reference
    assert results[0].counters["stalls"] >= 1
    assert sum(r.counters["duplicates"] for r in results) >= 1


async def _kill_and_restart(victim: str, ticks: int = 40, kill_at: int = 15) -> tuple[Any, ...]:
    """An episode in which ``victim``'s runtime dies (cancelled, as by kill -9) after
    ``kill_at`` ticks and a new process of the same service joins on a new bus."""
    net = InMemoryNetwork()
    master = toy.ToyMaster(ROBOT, ticks)
    services = {"mapping": toy.ToyDoubler(ROBOT), "controller": toy.ToyController(ROBOT)}
    runtimes = {
        "sim_bridge": ServiceRuntime(master, net.bus(), SETTINGS, resend_after_s=0.05),
        **{
            name: ServiceRuntime(s, net.bus(), SETTINGS, resend_after_s=0.05)
            for name, s in services.items()
        },
    }
    reached = asyncio.Event()
    inner = master.on_tick

    async def on_tick(ctx: Any) -> None:
        await inner(ctx)
        if len(master.trace) >= kill_at:
            reached.set()

    master.on_tick = on_tick  # type: ignore[method-assign]
    tasks = {name: asyncio.create_task(rt.run()) for name, rt in runtimes.items()}
    await reached.wait()
    tasks[victim].cancel()
    with pytest.raises(asyncio.CancelledError):
        await tasks[victim]
    reborn = toy.ToyDoubler(ROBOT) if victim == "mapping" else toy.ToyController(ROBOT)
    runtime = ServiceRuntime(reborn, net.bus(), SETTINGS, resend_after_s=0.05)
    tasks[victim] = asyncio.create_task(runtime.run())
    results = await asyncio.wait_for(asyncio.gather(*tasks.values()), 30)
    assert all(r.final for r in results)
    return master, reborn, runtime


@pytest.mark.parametrize("victim", ["mapping", "controller"])
async def test_a_participant_restarted_mid_episode_joins_and_the_run_is_unchanged(
    victim: str,
) -> None:
    net = InMemoryNetwork()
    reference = await _episode([net.bus(), net.bus(), net.bus()], ticks=40)
    master, reborn, runtime = await _kill_and_restart(victim)
    # The toy services keep no state, so the same run results: nothing was lost.
    assert master.trace == reference
    assert runtime.joined_at is not None and 14 <= runtime.joined_at < 40
    assert runtime.counters["joined_mid_episode"] == 1
    if victim == "mapping":
        # It took exactly the ticks from the one it joined at, each once.
        assert reborn.seen == list(range(runtime.joined_at, 40))

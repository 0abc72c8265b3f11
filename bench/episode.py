"""The in-process episode: every service of ``deploy/compose.yaml`` in one event loop over
:class:`common.bus.memory.InMemoryBus` (ARCHITECTURE.md §4, §7).

The services are built exactly as their processes build them: the same compose file,
interpolated with the same variables, gives each service's module, arguments and
environment (hence settings). Lockstep then makes the episode identical to the
multi-process run of ``coexplore up`` with the same options, which the integration tests
check by the trajectory digest of the episode summary.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import importlib
import os
import socket
import tempfile
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from common import codec, keys
from common.bus.memory import InMemoryNetwork
from common.bus.runtime import RunResult, ServiceRuntime
from common.msgs import EpisodeSummary
from common.settings import Settings
from services.launcher.compose import ServiceSpec, load_compose
from services.launcher.up import DEFAULT_COMPOSE, DEFAULT_MISSION

SERVERS = ("router", "vlm_stub")


@dataclass
class EpisodeResult:
    summary: EpisodeSummary | None
    results: dict[str, RunResult] = field(default_factory=dict)
    recorded: dict[str, list[Any]] = field(default_factory=dict)


@contextlib.contextmanager
def _environment(env: Mapping[str, str]) -> Iterator[None]:
    saved = dict(os.environ)
    os.environ.clear()
    os.environ.update(env)
    try:
        yield
    finally:
        os.environ.clear()
        os.environ.update(saved)


def _free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def _module_and_args(spec: ServiceSpec) -> tuple[Any, argparse.Namespace]:
    command = list(spec.command)
    if len(command) < 3 or command[1] != "-m" or not command[2].startswith("services."):
        raise ValueError(f"{spec.name}: not a `python -m services.<name>` command")
    module = importlib.import_module(f"{command[2]}.node")
    parser = argparse.ArgumentParser(prog=spec.name)
    module.add_arguments(parser)
    return module, parser.parse_args(command[3:])


def episode_environment(
    seed: int,
    house: str,
    mission: str,
    placeholders: str,
    vlm_port: int,
    state_dir: Path,
    max_sim_time_s: float,
    strategy: str = "frontier_then_target",
    extra_env: Mapping[str, str] | None = None,
) -> dict[str, str]:
    """The variables ``coexplore up`` would set for the same options, plus ``extra_env``
    (settings overrides such as ``COEXPLORE_WORLD__START`` or ``COEXPLORE_PLANNER__V_G``)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith("COEXPLORE_")}
    env.update(
        {
            "COEXPLORE_SEED": str(seed),
            "COEXPLORE_CLOCK_MODE": "lockstep",
            "COEXPLORE_MAX_SIM_TIME_S": str(max_sim_time_s),
            "COEXPLORE_HOUSE": house,
            "COEXPLORE_STRATEGY": strategy,
            "COEXPLORE_MISSION_FILE": mission,
            "COEXPLORE_PLACEHOLDERS": placeholders,
            "COEXPLORE_VLM_URL": f"http://127.0.0.1:{vlm_port}/v1",
            "COEXPLORE_VLM_HOST": "127.0.0.1",
            "COEXPLORE_VLM_PORT": str(vlm_port),
            "COEXPLORE_ROUTER": "tcp/127.0.0.1:7447",
            "COEXPLORE_STATE_DIR": str(state_dir),
        }
    )
    env.update(extra_env or {})
    return env


async def run_episode(
    seed: int = 0,
    house: str = "two_room",
    mission: str = DEFAULT_MISSION,
    placeholders: str = "",
    compose: Path = DEFAULT_COMPOSE,
    max_sim_time_s: float = 600.0,
    strategy: str = "frontier_then_target",
    extra_env: Mapping[str, str] | None = None,
    record_keys: Sequence[str] = (),
    network: InMemoryNetwork | None = None,
) -> EpisodeResult:
    """Run one lockstep episode in this event loop. Messages on ``record_keys`` (full
    keys, e.g. ``keys.plan(robot)``) are kept, decoded, in ``EpisodeResult.recorded``.
    On ``network``, if given, others on it (a recorder) see the episode's messages."""
    vlm_port = _free_port()
    with tempfile.TemporaryDirectory(prefix="coexplore-episode-") as tmp:
        env = episode_environment(
            seed,
            house,
            mission,
            placeholders,
            vlm_port,
            Path(tmp),
            max_sim_time_s,
            strategy,
            extra_env,
        )
        specs = load_compose(compose, env)
        net = network or InMemoryNetwork()
        stop = asyncio.Event()
        servers: list[asyncio.Task[int]] = []
        runtimes: dict[str, ServiceRuntime] = {}
        for name, spec in specs.items():
            if name == "router" or spec.profiles:
                continue  # the router is zenoh's; optional observers (the viewer) only watch
            module, args = _module_and_args(spec)
            with _environment({**env, **spec.environment}):
                settings = Settings()
            if name in SERVERS:
                servers.append(asyncio.create_task(module.serve(settings, args, stop)))
                continue
            runtimes[name] = ServiceRuntime(
                module.build(settings, args),
                net.bus(),
                settings,
            )
        summaries: list[EpisodeSummary] = []
        listener = net.bus()
        episode_sub = listener.subscribe(keys.episode(next(iter(runtimes.values())).robot))

        async def collect() -> None:
            async for sample in episode_sub:
                summaries.append(codec.decode(sample.payload, EpisodeSummary))

        recorded: dict[str, list[Any]] = {key: [] for key in record_keys}

        async def record(key: str) -> None:
            async for sample in listener.subscribe(key):
                with contextlib.suppress(codec.DecodeError):
                    recorded[key].append(codec.decode_any(sample.payload))

        collector = asyncio.create_task(collect())
        recorders = [asyncio.create_task(record(key)) for key in record_keys]
        try:
            if "vlm_stub" in specs:
                await _wait_http(vlm_port)
            results = await asyncio.gather(*(rt.run() for rt in runtimes.values()))
        finally:
            stop.set()
            for task in servers:
                with contextlib.suppress(Exception):
                    await asyncio.wait_for(task, 10)
            collector.cancel()
            for recorder in recorders:
                recorder.cancel()
            await listener.close()
        return EpisodeResult(
            summary=summaries[-1] if summaries else None,
            results={r.service: r for r in results},
            recorded=recorded,
        )


async def _wait_http(port: int) -> None:
    import httpx

    async with httpx.AsyncClient(timeout=1.0) as client, asyncio.timeout(30):
        while True:
            try:
                if (await client.get(f"http://127.0.0.1:{port}/v1/models")).status_code == 200:
                    return
            except httpx.HTTPError:
                pass
            await asyncio.sleep(0.05)  # polling a server that is starting up


def run_in_process(**kwargs: Any) -> EpisodeResult:
    """:func:`run_episode` in a fresh event loop."""
    return asyncio.run(run_episode(**kwargs))

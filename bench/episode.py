"""The in-process episode: every service of ``deploy/compose.yaml`` in one event loop over
:class:`common.bus.memory.InMemoryBus` (ARCHITECTURE.md §4, §7).

The services are built exactly as their processes build them: the same compose file,
interpolated with the same variables, gives each service's module, arguments and
environment (hence settings). Lockstep then makes the episode identical to the
multi-process run of ``coexplore up`` with the same options, which the integration tests
check by the trajectory digest of the episode summary.

Two paths give the same episode (the same trajectory digest, the same VLM answers):

* ``fast=False``, the full-fidelity path: frames rendered and PNG-encoded, the VLM stub
  served over loopback HTTP (uvicorn), state persisted where ``coexplore up`` puts it;
* ``fast=True`` (the default), the benchmark path: when the VLM is the stub, frames are
  blank images that carry the same depth and ground truth (the stub reads nothing else,
  and its answers do not depend on pixels); the stub's ASGI application is called in
  process through ``httpx.ASGITransport`` (the client's code path and the request and
  answer bytes are those of HTTP); no service keeps a state file (they are for a
  service restarted mid-episode, and an in-process episode restarts none: pickling the
  scene graph under construction at each change cost perception a quarter of its time);
  what does not change between episodes (the stub's room prior and the house
  vocabulary) is loaded once per process; the in-memory bus hands receivers the
  publisher's (immutable) message with its bytes, so they need not decode them; lidar and
  camera rays are marched by the compiled caster (the same hits), the camera traces its
  objects and the mapping service marks its scans in compiled loops (the same pixels and
  cells). A real VLM always gets rendered frames.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import functools
import importlib
import os
import socket
import tempfile
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import httpx

from common import codec, keys
from common.bus.memory import InMemoryNetwork
from common.bus.runtime import RunResult, ServiceRuntime
from common.msgs import EpisodeSummary
from common.scene.cooccurrence import RoomPrior, find_annotations, load_room_prior
from common.scene.params import VlmStubParams
from common.settings import Settings
from services.launcher.compose import ServiceSpec, load_compose
from services.launcher.up import DEFAULT_COMPOSE, DEFAULT_MISSION
from services.perception.node import house_vocabulary
from services.vlm_stub.server import create_app

#: Where the benchmark path keeps state files: memory, when the machine has it.
_MEMORY_DIR = Path("/dev/shm")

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


@functools.lru_cache(maxsize=4)
def _room_prior(annotations_path: str) -> RoomPrior:
    return load_room_prior(find_annotations(annotations_path))


@functools.lru_cache(maxsize=4)
def _vocabulary(annotations_path: str) -> tuple[str, ...]:
    return house_vocabulary(annotations_path)


@functools.lru_cache(maxsize=8)
def _stub_app(params: VlmStubParams) -> Any:
    """The stub's ASGI application (stateless: answers depend on the request and seed)."""
    return create_app(params, _room_prior(params.placement_annotations_path))


def _without_state_files(settings: Settings) -> Settings:
    """``settings`` with no state directory for any service (the benchmark path)."""
    return settings.model_copy(
        update={
            "state_dir": None,
            "grid": settings.grid.model_copy(update={"state_dir": None}),
            "mission": settings.mission.model_copy(update={"state_dir": None}),
        }
    )


def _state_parent(fast: bool) -> str | None:
    if fast and _MEMORY_DIR.is_dir() and os.access(_MEMORY_DIR, os.W_OK):
        return str(_MEMORY_DIR)
    return None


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
    fast: bool = True,
    network: InMemoryNetwork | None = None,
    wrap_vlm_transport: Callable[[httpx.AsyncBaseTransport], httpx.AsyncBaseTransport]
    | None = None,
) -> EpisodeResult:
    """Run one lockstep episode in this event loop. Messages on ``record_keys`` (full
    keys, e.g. ``keys.plan(robot)``) are kept, decoded, in ``EpisodeResult.recorded``.
    ``fast`` picks the benchmark path (see the module docstring), which gives the same
    episode as the full-fidelity one. On ``network``, if given, others on it (a
    recorder) see the episode's messages. ``wrap_vlm_transport`` wraps the transport of
    the in-process stub (fault injection between perception and its VLM)."""
    vlm_port = _free_port()
    with tempfile.TemporaryDirectory(prefix="coexplore-episode-", dir=_state_parent(fast)) as tmp:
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
        # The stub in process only when perception asks the stub (not a real VLM).
        stub_url = f"http://127.0.0.1:{vlm_port}/v1"
        in_process_stub = fast and "vlm_stub" in specs and env["COEXPLORE_VLM_URL"] == stub_url
        if fast:
            env["COEXPLORE_WORLD__RAYCAST"] = "compiled"
            env["COEXPLORE_GRID__COMPILED_SCANS"] = "true"
        if in_process_stub:
            env["COEXPLORE_WORLD__CAMERA__PIXELS"] = "false"
        net = network or InMemoryNetwork(share_messages=fast)
        stop = asyncio.Event()
        servers: list[asyncio.Task[int]] = []
        runtimes: dict[str, ServiceRuntime] = {}
        transport: httpx.AsyncBaseTransport | None = None
        # The stub first: perception's client is built on its transport.
        for name, spec in sorted(specs.items(), key=lambda item: item[0] != "vlm_stub"):
            if name == "router" or spec.profiles:
                continue  # the router is zenoh's; optional observers (the viewer) only watch
            module, args = _module_and_args(spec)
            with _environment({**env, **spec.environment}):
                settings = Settings()
            if fast:
                settings = _without_state_files(settings)
            if name == "vlm_stub" and in_process_stub:
                app = _stub_app(module.build(settings, args))
                transport = httpx.ASGITransport(app=app, raise_app_exceptions=False)
                if wrap_vlm_transport is not None:
                    transport = wrap_vlm_transport(transport)
                continue
            if name in SERVERS:
                servers.append(asyncio.create_task(module.serve(settings, args, stop)))
                continue
            if name == "perception" and in_process_stub:
                service = module.build(
                    settings,
                    args,
                    transport=transport,
                    vocabulary=_vocabulary(settings.perception.vocabulary_path),
                )
            else:
                service = module.build(settings, args)
            runtimes[name] = ServiceRuntime(service, net.bus(), settings)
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
            if "vlm_stub" in specs and not in_process_stub:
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

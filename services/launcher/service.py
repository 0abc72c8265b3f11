"""Run one service in this process: ``python -m services.<name>`` or
``coexplore service NAME [ARGS]``.

A service package's ``node`` module provides ``add_arguments(parser)`` and either
``build(settings, args) -> Service`` (a lockstep participant, run by
:class:`common.bus.runtime.ServiceRuntime` over zenoh) or
``async serve(settings, args, stop: asyncio.Event) -> int`` (a server such as the VLM stub
or the zenoh router); a module with both decides per run with ``serves(args) -> bool``
(sim_bridge serves only when replaying a recording). SIGINT and SIGTERM stop the service
cleanly: the runtime finishes, every zenoh entity and the session are closed, the process
exits; a runtime that cannot finish within ``STOP_GRACE_S`` (the clock master waiting
for the final watermarks of services that are gone) is cancelled, which closes it too.

A service started by ``coexplore up`` (``COEXPLORE_PARENT_PID`` set) also stops when the
launcher is gone, however it died (SIGKILL included, where PR_SET_PDEATHSIG does not
reach: another OS, a reparented process): it checks its parent every
``PARENT_CHECK_S``.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import importlib
import logging
import os
import signal
import sys
from collections.abc import Callable
from pathlib import Path
from types import ModuleType

from common.bus.runtime import ServiceRuntime
from common.bus.zenoh_bus import open_bus
from common.settings import Settings

log = logging.getLogger("coexplore.service")

#: After a stop request, the runtime gets this long [s] to finish by itself.
STOP_GRACE_S = 3.0
#: How often [s] a service started by the launcher checks that the launcher lives.
PARENT_CHECK_S = 0.5

SERVICE_NAMES = (
    "router",
    "sim_bridge",
    "mapping",
    "perception",
    "vlm_stub",
    "mission",
    "planner",
    "viewer",
)


def configure_logging(name: str) -> None:
    logging.basicConfig(
        level=logging.INFO,
        format=f"%(asctime)s {name} %(levelname)s %(name)s: %(message)s",
        datefmt="%H:%M:%S",
        stream=sys.stderr,
    )


def _install_signal_handlers(stop: asyncio.Event, on_stop: list[Callable[[], None]]) -> None:
    loop = asyncio.get_running_loop()

    def handle() -> None:
        stop.set()
        for callback in on_stop:
            callback()

    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, handle)


def _expected_parent() -> int | None:
    text = os.environ.get("COEXPLORE_PARENT_PID", "")
    return int(text) if text.isdigit() else None


async def _watch_parent(
    parent: int, stop: asyncio.Event, on_stop: list[Callable[[], None]]
) -> None:
    """Set ``stop`` once ``parent`` is no longer this process's parent."""
    while not stop.is_set():
        if os.getppid() != parent:
            log.warning("the launcher (pid %d) is gone: stopping", parent)
            stop.set()
            for callback in on_stop:
                callback()
            return
        with contextlib.suppress(TimeoutError):
            await asyncio.wait_for(stop.wait(), PARENT_CHECK_S)


async def run_module(module: ModuleType, settings: Settings, args: argparse.Namespace) -> int:
    stop = asyncio.Event()
    on_stop: list[Callable[[], None]] = []
    _install_signal_handlers(stop, on_stop)
    _health_file_remove()  # a file left by an earlier run of this container
    parent = _expected_parent()
    watcher = (
        asyncio.create_task(_watch_parent(parent, stop, on_stop)) if parent is not None else None
    )
    try:
        return await _run_until_stopped(module, settings, args, stop, on_stop)
    finally:
        if watcher is not None:
            watcher.cancel()


async def _run_until_stopped(
    module: ModuleType,
    settings: Settings,
    args: argparse.Namespace,
    stop: asyncio.Event,
    on_stop: list[Callable[[], None]],
) -> int:
    serves = getattr(module, "serves", None)
    if hasattr(module, "serve") and (serves is None or serves(args)):
        code: int = await module.serve(settings, args, stop)
        return code
    service = module.build(settings, args)
    bus = await open_bus(settings.bus)
    try:
        runtime = ServiceRuntime(service, bus, settings)
        on_stop.append(runtime.stop)
        task = asyncio.create_task(runtime.run())
        marker = asyncio.create_task(_mark_healthy(runtime))
        stopper = asyncio.create_task(stop.wait())
        await asyncio.wait({task, stopper}, return_when=asyncio.FIRST_COMPLETED)
        stopper.cancel()
        marker.cancel()
        if not task.done():
            try:
                await asyncio.wait_for(asyncio.shield(task), STOP_GRACE_S)
            except TimeoutError:
                log.warning(
                    "%s did not finish within %.0f s: cancelled", service.name, STOP_GRACE_S
                )
                task.cancel()
                with contextlib.suppress(asyncio.CancelledError):
                    await task
                return 1
        result = task.result()
        log.info(
            "%s finished after %d ticks; counters %s",
            service.name,
            result.ticks,
            dict(result.counters),
        )
        exit_code = getattr(service, "exit_code", None)
        return int(exit_code()) if callable(exit_code) else 0
    finally:
        _health_file_remove()
        await bus.close()


def _health_file() -> str:
    return os.environ.get("COEXPLORE_HEALTH_FILE", "")


def _health_file_remove() -> None:
    path = _health_file()
    if path:
        with contextlib.suppress(OSError):
            os.unlink(path)


async def _mark_healthy(runtime: ServiceRuntime) -> None:
    """Create ``COEXPLORE_HEALTH_FILE`` once the runtime is up: the container's
    healthcheck is then ``test -f FILE``, which costs no Python process."""
    path = _health_file()
    if not path:
        return
    await runtime.started.wait()
    await asyncio.to_thread(Path(path).write_text, f"{os.getpid()}\n", encoding="utf-8")


def run(name: str, argv: list[str]) -> int:
    """Parse ``argv`` for service ``name`` and run it until done or signalled."""
    if name not in SERVICE_NAMES:
        print(f"unknown service {name!r}; one of {', '.join(SERVICE_NAMES)}", file=sys.stderr)
        return 2
    module = importlib.import_module(f"services.{name}.node")
    parser = argparse.ArgumentParser(
        prog=f"python -m services.{name}",
        description=(module.__doc__ or "").strip().splitlines()[0] if module.__doc__ else None,
        epilog="Settings come from COEXPLORE_* environment variables (see common/settings.py).",
    )
    module.add_arguments(parser)
    args = parser.parse_args(argv)
    configure_logging(name)
    settings = Settings()
    try:
        return asyncio.run(run_module(module, settings, args))
    except KeyboardInterrupt:
        return 130
    except Exception as exc:
        log.exception("%s failed: %s", name, exc)
        return 1


def main(argv: list[str]) -> int:
    """``coexplore service NAME [ARGS]``."""
    if not argv or argv[0] in ("-h", "--help"):
        print(f"usage: coexplore service NAME [ARGS]\n\nservices: {', '.join(SERVICE_NAMES)}")
        return 0 if argv else 2
    return run(argv[0], argv[1:])

"""The runner of one service process: the health file a container's healthcheck tests,
and stopping when the launcher is gone."""

from __future__ import annotations

import asyncio
import os
from pathlib import Path
from typing import Any

import pytest

from services.launcher import service


class _Started:
    def __init__(self) -> None:
        self.started = asyncio.Event()


async def test_the_health_file_appears_once_the_runtime_is_up(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    path = tmp_path / "healthy"
    monkeypatch.setenv("COEXPLORE_HEALTH_FILE", str(path))
    runtime: Any = _Started()
    marker = asyncio.create_task(service._mark_healthy(runtime))
    await asyncio.sleep(0)
    assert not path.exists()
    runtime.started.set()
    await marker
    assert path.read_text() == f"{os.getpid()}\n"
    service._health_file_remove()
    assert not path.exists()


async def test_a_service_stops_when_its_launcher_is_gone() -> None:
    stop = asyncio.Event()
    stopped: list[bool] = []
    # A parent that is not ours: as after the launcher died and we were reparented.
    await asyncio.wait_for(
        service._watch_parent(os.getppid() + 1_000_000, stop, [lambda: stopped.append(True)]), 5
    )
    assert stop.is_set() and stopped == [True]


async def test_a_living_launcher_keeps_the_service_running() -> None:
    stop = asyncio.Event()
    watcher = asyncio.create_task(service._watch_parent(os.getppid(), stop, []))
    with pytest.raises(TimeoutError):
        await asyncio.wait_for(asyncio.shield(watcher), 2 * service.PARENT_CHECK_S)
    assert not stop.is_set()
    stop.set()
    await watcher

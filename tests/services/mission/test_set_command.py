"""`coexplore mission set` reaches a running mission service over zenoh (mission/set)."""

from __future__ import annotations

import asyncio
from pathlib import Path

import pytest

from common.bus.zenoh_bus import open_bus
from common.ltlf.mission_file import load_mission
from common.settings import BusParams, Settings
from services.mission.cli import _send
from services.mission.node import MissionService

MISSIONS = Path(__file__).resolve().parents[3] / "missions"


@pytest.mark.zenoh
async def test_set_switches_the_running_mission(zenoh_router: str) -> None:
    settings = Settings()
    service = MissionService(settings, load_mission(MISSIONS / "find_fridge.yaml"))
    bus = await open_bus(BusParams(connect=(zenoh_router,)))
    try:
        for key, handler in service.queryables().items():
            await bus.serve(key, handler)
        new = load_mission(
            MISSIONS / "family_sequential.yaml", {"a": "fridge", "b": "bed", "c": "toilet"}
        )
        async with asyncio.timeout(20):
            while await _send(new, zenoh_router, settings.robot_id) != 0:
                pass  # until the queryable's declaration has reached the router
        assert service.spec == new
    finally:
        await bus.close()

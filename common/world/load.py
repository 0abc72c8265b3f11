"""Pick a house by name: ``"two_room"``, ``"generated"`` (procedural, seeded) or a path to a
ProcTHOR house JSON (ARCHITECTURE.md §1, sim mode)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

from common.msgs import Pose2D
from common.world.house import House
from common.world.params import GeneratorParams, WorldParams


def load_house(spec: str, seed: int = 0, generator: GeneratorParams | None = None) -> House:
    """The house named by ``spec``; ``seed`` and ``generator`` (default parameters when
    None) drive the procedural generator."""
    if spec == "two_room":
        from common.world.fixtures import two_room_house

        return two_room_house()
    if spec == "generated":
        from common.world.generator import generate_house

        generated: House = generate_house(seed, generator)
        return generated
    path = Path(spec)
    if path.suffix.lower() == ".json" or path.is_file():
        from common.world.procthor import load_procthor

        loaded: House = load_procthor(path)
        return loaded
    raise ValueError(f"unknown house {spec!r}: use 'two_room', 'generated' or a ProcTHOR JSON path")


def episode_house(spec: str, world: WorldParams, seed: int) -> House:
    """The house of an episode as the simulator runs it: a generated house from
    ``world.house_seed`` (the episode ``seed`` when None), the start pose ``world.start``
    when given. The simulator and anything given the ground truth load it here."""
    house = load_house(spec, seed if world.house_seed is None else world.house_seed)
    if world.start is not None:
        x_m, y_m, yaw_rad = world.start
        house = dataclasses.replace(house, start=Pose2D(x_m=x_m, y_m=y_m, yaw_rad=yaw_rad))
    return house

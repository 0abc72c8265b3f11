"""Pick a house by name: ``"two_room"``, ``"generated"`` (procedural, seeded) or a path to a
ProcTHOR house JSON (ARCHITECTURE.md §1, sim mode)."""

from __future__ import annotations

from pathlib import Path

from common.world.house import House
from common.world.params import GeneratorParams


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

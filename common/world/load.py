"""Pick a house by name: ``"two_room"``, ``"generated"`` (procedural, seeded) or a path to a
ProcTHOR house JSON (ARCHITECTURE.md §1, sim mode)."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path
from typing import Any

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


#: A house larger than this [m] on a side is refused (its grids would not fit the map's
#: bound, ``GridParams.max_cells``, and its raster would take gigabytes).
MAX_HOUSE_SIDE_M = 150.0
#: A house JSON file larger than this [bytes] is refused unread.
MAX_HOUSE_FILE_BYTES = 64 * 1024 * 1024


def _points(where: str, polygon: Any) -> list[tuple[float, float]]:
    if not isinstance(polygon, list) or len(polygon) < 3:
        raise ValueError(f"{where}: a polygon needs at least 3 vertices")
    out = []
    for v in polygon:
        if not isinstance(v, dict) or not all(
            isinstance(v.get(k), int | float) and not isinstance(v.get(k), bool) for k in "xz"
        ):
            raise ValueError(f"{where}: a vertex must be {{x: number, z: number}}, got {v!r:.60}")
        x, z = float(v["x"]), float(v["z"])
        if not (math.isfinite(x) and math.isfinite(z)):
            raise ValueError(f"{where}: a vertex is not finite")
        out.append((x, z))
    return out


def check_house_file(path: str | Path) -> House:
    """Load a ProcTHOR house JSON for an episode, or raise :class:`ValueError` with one
    line that says what is wrong: unreadable, not JSON, not the ProcTHOR schema (rooms
    with polygons, walls with polygons), geometry out of bounds (non-finite, larger than
    ``MAX_HOUSE_SIDE_M``), or no free space at the start."""
    p = Path(path)
    try:
        size = p.stat().st_size
        if size > MAX_HOUSE_FILE_BYTES:
            raise ValueError(f"{size} bytes (at most {MAX_HOUSE_FILE_BYTES})")
        data = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ValueError(f"cannot read it: {exc.strerror or exc}") from exc
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ValueError(f"not JSON: {exc}") from exc
    except RecursionError as exc:
        raise ValueError("not JSON: nested too deep") from exc
    if not isinstance(data, dict):
        raise ValueError("not a ProcTHOR house: the top level is not an object")
    for key in ("rooms", "walls"):
        if not isinstance(data.get(key), list) or not data[key]:
            raise ValueError(f"not a ProcTHOR house: no {key!r} list")
    xs: list[float] = []
    zs: list[float] = []
    for i, room in enumerate(data["rooms"]):
        if not isinstance(room, dict) or "id" not in room or "roomType" not in room:
            raise ValueError(f"rooms[{i}]: needs 'id', 'roomType' and 'floorPolygon'")
        for x, z in _points(f"rooms[{i}].floorPolygon", room.get("floorPolygon")):
            xs.append(x)
            zs.append(z)
    for i, wall in enumerate(data["walls"]):
        if (
            not isinstance(wall, dict)
            or "id" not in wall
            or not isinstance(wall.get("polygon"), list)
        ):
            raise ValueError(f"walls[{i}]: needs 'id' and 'polygon'")
    side = max(max(xs) - min(xs), max(zs) - min(zs))
    if side > MAX_HOUSE_SIDE_M:
        raise ValueError(f"the rooms span {side:.0f} m (at most {MAX_HOUSE_SIDE_M:.0f} m)")
    from common.world.procthor import parse_procthor

    try:
        house = parse_procthor(data, name=p.stem)
    except (KeyError, TypeError, ValueError, IndexError, AttributeError) as exc:
        raise ValueError(f"not a valid ProcTHOR house: {type(exc).__name__}: {exc}") from exc
    if not house.is_free(house.start.x_m, house.start.y_m):
        raise ValueError("no free floor at the start pose")
    return house

"""The ProcTHOR loader against the shared house file."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from common.world.house import House, point_in_polygon
from common.world.load import load_house
from common.world.procthor import asset_sizes, load_procthor, parse_procthor
from common.world.reachability import unreachable_rooms

HOUSE_JSON = Path(__file__).parent / "data" / "procthor_train_1.json"


@pytest.fixture(scope="module")
def raw() -> dict:  # type: ignore[type-arg]
    return json.loads(HOUSE_JSON.read_text())


@pytest.fixture(scope="module")
def house() -> House:
    return load_procthor(HOUSE_JSON)


def test_rooms_match_the_file(raw: dict, house: House) -> None:  # type: ignore[type-arg]
    assert len(house.rooms) == len(raw["rooms"]) == 10
    names = {
        "Kitchen": "kitchen",
        "LivingRoom": "living room",
        "Bedroom": "bedroom",
        "Bathroom": "bathroom",
    }
    for room, spec in zip(house.rooms, raw["rooms"], strict=True):
        assert room.room_id == int(spec["id"].split("|")[1])
        assert room.room_type == names[spec["roomType"]]
        assert room.polygon == tuple((v["x"], v["z"]) for v in spec["floorPolygon"])
    # The floor polygons' cells are labelled with their room.
    for index, room in enumerate(house.rooms):
        cx, cy = room.centroid
        if point_in_polygon(cx, cy, room.polygon):
            found = house.room_at(cx, cy)
            assert found is not None and found.room_id == room.room_id, index


def test_doors_and_openings_match_the_file(raw: dict, house: House) -> None:  # type: ignore[type-arg]
    doors = {d.door_id: d for d in house.doors if d.kind == "door"}
    assert set(doors) == {d["id"] for d in raw["doors"]}
    for spec in raw["doors"]:
        door = doors[spec["id"]]
        hole = spec["holePolygon"]
        assert door.width_m == pytest.approx(hole[1]["x"] - hole[0]["x"], abs=1e-6)
        r0, r1 = (int(spec[k].split("|")[1]) for k in ("room0", "room1"))
        if r0 != r1:
            assert {door.room_a, door.room_b} == {r0, r1}
            # The opening is passable: its centre is free and lies on the wall between.
            assert house.is_free(*door.centre), spec["id"]
        else:
            assert door.room_b == -1  # the front door stays closed
            assert not house.is_free(*door.centre)
    openings = [d for d in house.doors if d.kind == "opening"]
    empty = {"|".join(w["id"].split("|")[2:]) for w in raw["walls"] if w.get("empty")}
    assert len(openings) == len(empty) == 2
    for opening in openings:
        assert house.is_free(*opening.centre)


def test_walls_are_blocked_except_at_doors(raw: dict, house: House) -> None:  # type: ignore[type-arg]
    # Midpoints of the exterior walls are walls.
    for wall in raw["walls"]:
        if wall["roomId"] != "exterior":
            continue
        xs = [v["x"] for v in wall["polygon"]]
        zs = [v["z"] for v in wall["polygon"]]
        mx, mz = (min(xs) + max(xs)) / 2, (min(zs) + max(zs)) / 2
        row, col = house.cell_of(mx, mz)
        if any(math.dist((mx, mz), d.centre) < d.width_m / 2 + 0.1 for d in house.doors):
            continue
        assert house.walls[row, col], wall["id"]


def test_objects_match_the_file(raw: dict, house: House) -> None:  # type: ignore[type-arg]
    top = raw["objects"]
    children = [c for o in top for c in o.get("children", [])]
    assert len(house.objects) == len(top) + len(children) == 177
    by_id = {o.instance_id: o for o in house.objects}
    sizes = asset_sizes()
    for spec in top:
        obj = by_id[spec["id"]]
        assert obj.category == obj.category.lower()
        assert (obj.x_m, obj.y_m) == (spec["position"]["x"], spec["position"]["z"])
        _, (w, h, d) = sizes[spec["assetId"]]
        assert obj.height_m == pytest.approx(h)
        xs = [p[0] for p in obj.footprint]
        ys = [p[1] for p in obj.footprint]
        assert (max(xs) - min(xs)) * (max(ys) - min(ys)) >= w * d - 1e-6
        # Every top-level object lies in the room named in its id (FORMAT.md).
        room = house.room(int(spec["id"].split("|")[1]))
        assert obj.room_id == room.room_id
        assert point_in_polygon(obj.x_m, obj.y_m, room.polygon)
    cats = house.categories
    for expected in (
        "fridge",
        "dining table",
        "tv stand",
        "garbage can",
        "washing machine",
        "sofa",
        "bed",
        "toilet",
        "television",
        "painting",
    ):
        assert expected in cats
    assert by_id["Fridge|2|1"].blocks and not by_id["Painting|5|4"].blocks
    assert not by_id["Television|3|1|1"].blocks  # on its stand
    assert by_id["Painting|5|4"].base_m > 1.0


def test_start_pose_and_reachability(house: House) -> None:
    assert (house.start.x_m, house.start.y_m) == (12.5, 2.5)
    assert house.start.yaw_rad == pytest.approx(0.0)  # rotation.y = 90: facing +x
    assert house.is_free(house.start.x_m, house.start.y_m)
    assert unreachable_rooms(house, radius_m=0.18) == []
    graph = house.door_graph()
    seen, todo = {2}, [2]
    while todo:
        for n in graph[todo.pop()]:
            if n not in seen:
                seen.add(n)
                todo.append(n)
    assert seen == {r.room_id for r in house.rooms}


def test_load_house_by_path_and_minimal_file(raw: dict) -> None:  # type: ignore[type-arg]
    assert load_house(str(HOUSE_JSON), 0).name == "procthor_train_1"
    # A house with an unknown asset and no metadata still loads.
    data = {
        "rooms": raw["rooms"][:1],
        "walls": [w for w in raw["walls"] if w["roomId"] == raw["rooms"][0]["id"]],
        "doors": [],
        "objects": [
            {
                "id": "Fridge|2|9",
                "assetId": "Not_An_Asset",
                "position": {"x": 10.0, "y": 0.9, "z": 1.0},
                "rotation": {"x": 0, "y": 0, "z": 0},
            }
        ],
    }
    small = parse_procthor(data)
    assert small.objects[0].category == "fridge" and small.objects[0].height_m > 0.5
    assert np.any(small.free_mask)


def test_start_inside_furniture_is_moved_to_free_space(raw: dict) -> None:  # type: ignore[type-arg]
    data = dict(raw)
    fridge = next(o for o in raw["objects"] if o["id"].startswith("Fridge"))
    data["metadata"] = {
        "agent": {"position": dict(fridge["position"]), "rotation": {"x": 0, "y": 90, "z": 0}}
    }
    house = parse_procthor(data)
    assert house.is_free(house.start.x_m, house.start.y_m)
    moved = math.dist(
        (house.start.x_m, house.start.y_m), (fridge["position"]["x"], fridge["position"]["z"])
    )
    assert 0.2 < moved < 1.5

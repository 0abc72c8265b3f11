"""The procedural house generator: 100 houses are valid; knobs work; seeded."""

from __future__ import annotations

import numpy as np
import pytest

from common.world.generator import generate_house, room_prior
from common.world.house import House, point_in_polygon
from common.world.load import load_house
from common.world.params import GeneratorParams
from common.world.reachability import reachable_mask, unreachable_rooms

ROOM_TYPES = {
    "kitchen",
    "living room",
    "bedroom",
    "bathroom",
    "hallway",
    "laundry",
    "office",
    "dining room",
}
N_HOUSES = 100


@pytest.fixture(scope="module")
def houses() -> list[House]:
    return [generate_house(seed) for seed in range(N_HOUSES)]


def _footprint_samples(obj_footprint: tuple[tuple[float, float], ...]) -> np.ndarray:
    """Points spread over a convex footprint (corners pulled in by 1 mm, and inside)."""
    pts = np.array(obj_footprint)
    centre = pts.mean(axis=0)
    out = [centre]
    for t in (0.999, 0.66, 0.33):
        out.extend(centre + t * (pts - centre))
    for i in range(len(pts)):
        mid = (pts[i] + pts[(i + 1) % len(pts)]) / 2.0
        out.append(centre + 0.999 * (mid - centre))
    return np.array(out)


def test_every_room_reachable_from_every_other(houses: list[House]) -> None:
    for house in houses:
        assert unreachable_rooms(house, radius_m=0.18) == [], house.name
        # One connected component touches every room, so rooms reach each other; and the
        # door graph agrees.
        graph = house.door_graph()
        first = house.rooms[0].room_id
        seen, todo = {first}, [first]
        while todo:
            for n in graph[todo.pop()]:
                if n not in seen:
                    seen.add(n)
                    todo.append(n)
        assert seen == {r.room_id for r in house.rooms}, house.name


def test_houses_have_the_right_sizes_and_rooms(houses: list[House]) -> None:
    areas = []
    for house in houses:
        types = [r.room_type for r in house.rooms]
        assert set(types) <= ROOM_TYPES
        assert {"kitchen", "living room", "bedroom", "bathroom"} <= set(types)
        areas.append(house.floor_area_m2)
        assert 60.0 - 1.0 <= house.floor_area_m2 <= 250.0 + 1.0
        assert house.is_free(house.start.x_m, house.start.y_m)
    assert min(areas) < 90.0 and max(areas) > 200.0
    all_types = {r.room_type for h in houses for r in h.rooms}
    assert all_types == ROOM_TYPES


def test_objects_inside_rooms_and_off_walls(houses: list[House]) -> None:
    for house in houses:
        rooms = {r.room_id: r for r in house.rooms}
        for obj in house.objects:
            room = rooms[obj.room_id]  # type: ignore[index]
            samples = _footprint_samples(obj.footprint)
            for x, y in samples:
                assert point_in_polygon(x, y, room.polygon), (house.name, obj.instance_id)
                row, col = house.cell_of(float(x), float(y))
                assert not house.walls[row, col], (house.name, obj.instance_id)
            assert obj.category == obj.category.lower() and obj.height_m > 0.0


def test_blocking_objects_do_not_overlap(houses: list[House]) -> None:
    from common.world.house import polygons_overlap_area

    for house in houses[:30]:
        blocking = [o for o in house.objects if o.blocks]
        for i, a in enumerate(blocking):
            for b in blocking[i + 1 :]:
                assert polygons_overlap_area(a.footprint, b.footprint) < 1e-9, (
                    house.name,
                    a.instance_id,
                    b.instance_id,
                )


def test_objects_follow_room_priors(houses: list[House]) -> None:
    fridges = [o for h in houses for o in h.objects if o.category == "fridge"]
    toilets = [o for h in houses for o in h.objects if o.category == "toilet"]
    assert len(fridges) > 0.6 * N_HOUSES and len(toilets) > 0.8 * N_HOUSES
    for house in houses:
        types = {r.room_id: r.room_type for r in house.rooms}
        for obj in house.objects:
            if obj.category == "fridge":
                assert types[obj.room_id] == "kitchen"  # type: ignore[index]
            if obj.category in ("toilet", "bed"):
                assert types[obj.room_id] in ("bathroom", "bedroom")  # type: ignore[index]
    assert room_prior("kitchen")["Fridge"] == 2
    assert "Fridge" not in room_prior("bedroom")


def test_some_houses_lack_some_categories(houses: list[House]) -> None:
    with_wm = sum("washing machine" in h.categories for h in houses)
    assert 0 < with_wm < N_HOUSES


def test_seeded_and_knobs() -> None:
    a, b = generate_house(11), generate_house(11)
    assert a.objects == b.objects and a.rooms == b.rooms and a.start == b.start
    assert np.array_equal(a.occupancy, b.occupancy)
    assert generate_house(12).rooms != a.rooms
    excluded = GeneratorParams(exclude_categories=("fridge", "bed"))
    for seed in range(5):
        cats = generate_house(seed, excluded).categories
        assert "fridge" not in cats and "bed" not in cats
    required = GeneratorParams(require_categories=("washing machine", "fridge"))
    for seed in range(5):
        cats = generate_house(seed, required).categories
        assert {"washing machine", "fridge"} <= cats
    small = GeneratorParams(area_min_m2=60.0, area_max_m2=70.0)
    assert generate_house(3, small).floor_area_m2 < 72.0
    assert load_house("generated", 11).objects == a.objects


def test_start_reaches_objects_surroundings() -> None:
    house = generate_house(5)
    reach = reachable_mask(house, 0.18, house.start.x_m, house.start.y_m)
    assert reach.sum() > 0.5 * house.free_mask.sum()

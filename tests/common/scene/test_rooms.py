"""Room clustering: same-type keyframes within 3 m; objects to the room with most samples."""

from __future__ import annotations

import pytest

from common.scene.rooms import RoomCluster, RoomSample, add_sample, room_of


def _cluster(samples: list[RoomSample]) -> tuple[RoomCluster, ...]:
    rooms: tuple[RoomCluster, ...] = ()
    next_id = 0
    for s in samples:
        rooms, next_id = add_sample(rooms, s, 3.0, next_id)
    return rooms


def test_same_type_within_radius_is_one_room() -> None:
    rooms = _cluster([RoomSample("kitchen", x, 0.0) for x in (0.0, 0.5, 1.0, 1.5)])
    (kitchen,) = rooms
    assert kitchen.centre == pytest.approx((0.75, 0.0))
    assert kitchen.extent_m == pytest.approx(0.75)


def test_other_type_or_far_is_another_room() -> None:
    rooms = _cluster(
        [
            RoomSample("kitchen", 0.0, 0.0),
            RoomSample("bedroom", 0.5, 0.0),
            RoomSample("kitchen", 7.0, 0.0),
        ]
    )
    assert [(r.room_id, r.room_type, len(r.samples)) for r in rooms] == [
        (0, "kitchen", 1),
        (1, "bedroom", 1),
        (2, "kitchen", 1),
    ]


def test_clusters_merge_when_their_centres_come_close() -> None:
    rooms = _cluster([RoomSample("kitchen", 0.0, 0.0), RoomSample("kitchen", 3.5, 0.0)])
    assert len(rooms) == 2
    rooms, _ = add_sample(rooms, RoomSample("kitchen", 2.9, 0.0), 3.0, 2)
    rooms, _ = add_sample(rooms, RoomSample("kitchen", 1.0, 0.0), 3.0, 2)
    assert len(rooms) == 1
    assert rooms[0].room_id == 0 and len(rooms[0].samples) == 4


def test_object_goes_to_room_with_most_samples_nearby() -> None:
    rooms = _cluster(
        [
            RoomSample("kitchen", 0.0, 0.0),
            RoomSample("kitchen", 0.3, 0.0),
            RoomSample("living room", 2.0, 0.0),
            RoomSample("living room", 2.2, 0.0),
            RoomSample("living room", 2.4, 0.0),
        ]
    )
    assert room_of(rooms, 0.0, 0.0, 2.5) == 1  # 2 kitchen vs 3 living-room samples in range
    assert room_of(rooms, -1.0, 0.0, 2.5) == 0  # only kitchen samples in range
    assert room_of(rooms, 50.0, 0.0, 2.5) is None


def _scalar_count(room: RoomCluster, x: float, y: float, radius: float) -> int:
    import math

    return sum(1 for s in room.samples if math.hypot(s.x_m - x, s.y_m - y) <= radius)


def _scalar_room_of(rooms, x, y, radius):  # type: ignore[no-untyped-def]
    """The room choice one sample at a time (the reference)."""
    import math

    best = best_id = None
    for room in rooms:
        count = _scalar_count(room, x, y, radius)
        if count == 0:
            continue
        cx, cy = room.centre
        key = (-count, math.hypot(cx - x, cy - y), room.room_id)
        if best is None or key < best:
            best, best_id = key, room.room_id
    return best_id


def test_sample_counts_are_the_scalar_count_also_on_the_radius() -> None:
    import math
    import random

    from common.scene.rooms import sample_counts

    rng = random.Random(4)
    samples = tuple(
        RoomSample("kitchen", rng.uniform(-4, 4), rng.uniform(-4, 4)) for _ in range(300)
    )
    room = RoomCluster(0, "kitchen", samples)
    # Points at random, and points exactly 2.5 m (as math.hypot measures) from a sample.
    points = [(rng.uniform(-9, 9), rng.uniform(-9, 9)) for _ in range(200)]
    for s in samples[:50]:
        a = rng.uniform(0, 2 * math.pi)
        points.append((s.x_m + 2.5 * math.cos(a), s.y_m + 2.5 * math.sin(a)))
    for radius in (2.5, 3.0):
        counts = sample_counts([room], points, radius)[:, 0].tolist()
        assert counts == [_scalar_count(room, x, y, radius) for x, y in points]


def test_rooms_of_is_the_scalar_choice_for_each_point() -> None:
    import math
    import random

    from common.scene.rooms import rooms_of

    rng = random.Random(9)
    types = ("kitchen", "bedroom", "bathroom")
    rooms = _cluster(
        [RoomSample(rng.choice(types), rng.uniform(-8, 8), rng.uniform(-8, 8)) for _ in range(200)]
    )
    points = [(rng.uniform(-10, 10), rng.uniform(-10, 10)) for _ in range(150)]
    for room in rooms[:20]:
        s = room.samples[0]
        a = rng.uniform(0, 2 * math.pi)
        points.append((s.x_m + 2.5 * math.cos(a), s.y_m + 2.5 * math.sin(a)))
    assert len(rooms) > 3
    assert rooms_of(rooms, points, 2.5) == [_scalar_room_of(rooms, x, y, 2.5) for x, y in points]
    assert [room_of(rooms, x, y, 2.5) for x, y in points[:20]] == rooms_of(rooms, points[:20], 2.5)
    assert rooms_of((), points[:3], 2.5) == [None, None, None]
    assert rooms_of(rooms, [], 2.5) == []


def test_sample_counts_of_many_rooms() -> None:
    import random

    from common.scene.rooms import sample_counts

    rng = random.Random(5)
    rooms = _cluster(
        [RoomSample(rng.choice(("kitchen", "hallway")), rng.uniform(-6, 6), 0.0) for _ in range(80)]
    )
    points = [r.centre for r in rooms] + [
        (rng.uniform(-7, 7), rng.uniform(-1, 1)) for _ in range(30)
    ]
    counts = sample_counts(rooms, points, 3.0)
    assert counts.shape == (len(points), len(rooms))
    for (x, y), row in zip(points, counts.tolist(), strict=True):
        assert row == [_scalar_count(r, x, y, 3.0) for r in rooms]

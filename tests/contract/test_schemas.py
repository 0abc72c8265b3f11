"""The wire contract: JSON Schema snapshots, round trips, garbage never crashes a decoder.

A model whose schema differs from its snapshot must have bumped ``schema_version``;
regenerate the snapshots with ``COEXPLORE_UPDATE_SCHEMAS=1 pytest tests/contract``.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common import codec
from common.codec import DecodeError
from common.msgs import (
    MESSAGE_TYPES,
    Ack,
    AtomSpec,
    CameraFrame,
    CameraIntrinsics,
    ClockTick,
    Detection2D,
    DfaEdge,
    DfaMsg,
    DfaTransition,
    EpisodeSummary,
    Frontier,
    FrontierList,
    GridDelta,
    GridInfo,
    GridSnapshot,
    GridTile,
    Header,
    Health,
    KeyframeDetections,
    LaserScan,
    Message,
    MissionSpec,
    MissionState,
    NavGoal,
    NDArray,
    ObjectNode,
    Plan,
    PlanWaypoint,
    Pose2D,
    PoseStamped,
    RoomNode,
    SceneGraph,
    SetMissionRequest,
    SnapshotRequest,
    Watermark,
)

SNAPSHOTS = Path(__file__).parent / "schemas"
H = Header(robot_id="robot1", stamp_s=1.5, seq=3, tick=15)
P = Pose2D(x_m=1.0, y_m=-2.0, yaw_rad=0.5)
INFO = GridInfo(resolution_m=0.05, origin_x_m=-1.0, origin_y_m=-2.0, rows=4, cols=6)
OBJ = ObjectNode(object_id=1, category="fridge", x_m=3, y_m=1, confidence=0.9, times_seen=2)


def _examples() -> list[Message]:
    cells = NDArray.from_array(np.full((4, 6), -1, np.int8))
    return [
        PoseStamped(header=H, pose=P, linear_mps=0.3, distance_m=4.0),
        LaserScan(
            header=H,
            pose=P,
            angle_min_rad=-0.96,
            angle_increment_rad=0.01,
            range_max_m=4.0,
            ranges_m=NDArray.from_array(np.array([1.0, np.inf], np.float32)),
        ),
        CameraFrame(
            header=H,
            pose=P,
            rgb=b"\x89PNG....",
            depth_m=NDArray.from_array(np.ones((2, 3), np.float32)),
            intrinsics=CameraIntrinsics(
                width_px=3, height_px=2, fx_px=2.0, fy_px=2.0, cx_px=1.5, cy_px=1.0
            ),
        ),
        GridSnapshot(header=H, info=INFO, cells=cells),
        GridDelta(
            header=H,
            info=INFO,
            base_seq=2,
            tiles=(GridTile(row0=0, col0=2, cells=NDArray.from_array(np.zeros((2, 2), np.int8))),),
        ),
        FrontierList(
            header=H,
            frontiers=(
                Frontier(
                    frontier_id=0, x_m=1, y_m=2, centroid_x_m=1.1, centroid_y_m=2.1, size_cells=12
                ),
            ),
            known_free_m2=10.0,
            known_m2=12.0,
        ),
        OBJ,
        RoomNode(room_id=0, room_type="kitchen", x_m=1, y_m=1, extent_m=2.0, n_keyframes=4),
        SceneGraph(
            header=H,
            objects=(OBJ,),
            rooms=(),
            related={"fridge": ("microwave", "kitchen")},
        ),
        KeyframeDetections(
            header=H,
            frame_seq=4,
            frame_stamp_s=1.2,
            room_type="kitchen",
            detections=(
                Detection2D(label="fridge", x0_px=10, y0_px=5, x1_px=60, y1_px=90, confidence=0.8),
            ),
        ),
        MissionSpec(
            name="laundry",
            formula="F(wash & F bed) & G !sofa",
            atoms={
                "wash": AtomSpec(object="washing machine", dwell_s=10),
                "sofa": AtomSpec(object="sofa"),
            },
        ),
        DfaMsg(
            header=H,
            mission_name="m",
            atoms=("a",),
            n_states=2,
            initial=0,
            accepting=(1,),
            edges=(DfaEdge(source=0, target=1, cubes=((1,),)),),
        ),
        MissionState(
            header=H,
            mission_name="m",
            dfa_state=1,
            status="running",
            dwell_progress_s={"a": 1.0},
            history=(DfaTransition(stamp_s=1.0, source=0, target=1, true_atoms=("a",)),),
        ),
        Plan(
            header=H,
            dfa_state=0,
            waypoints=(PlanWaypoint(kind="frontier", x_m=1, y_m=1, value=0.1, cost=2.0),),
        ),
        NavGoal(
            header=H, goal_id=4, goal=P, path_xy_m=NDArray.from_array(np.zeros((3, 2))), dwell_s=5.0
        ),
        ClockTick(header=H, tick=15, dt_s=0.1, published={"a": 3}),
        Watermark(header=H, service="mapping", tick=15, published={"a": 3}),
        Health(header=H, service="mapping", status="ok", counters={"malformed": 0}),
        EpisodeSummary(
            header=H, outcome="accepted", sim_time_s=30, wall_time_s=3, distance_m=12, coverage=0.4
        ),
        SetMissionRequest(
            spec=MissionSpec(name="x", formula="F a", atoms={"a": AtomSpec(object="bed")})
        ),
        Ack(ok=True),
        SnapshotRequest(robot_id="robot1"),
    ]


EXAMPLES = _examples()


def test_every_message_type_has_an_example() -> None:
    assert {type(m).__name__ for m in EXAMPLES} == set(MESSAGE_TYPES)


@pytest.mark.parametrize("message", EXAMPLES, ids=lambda m: type(m).__name__)
def test_round_trip(message: Message) -> None:
    decoded = codec.decode(codec.encode(message), type(message))
    assert decoded == message
    assert codec.decode_any(codec.encode(message)) == message


def _schema(cls: type[Message]) -> dict[str, Any]:
    return cls.model_json_schema(mode="validation")


@pytest.mark.parametrize("name", sorted(MESSAGE_TYPES))
def test_schema_matches_snapshot_or_version_bumped(name: str) -> None:
    cls = MESSAGE_TYPES[name]
    version = cls.model_fields["schema_version"].default
    path = SNAPSHOTS / f"{name}.v{version}.json"
    current = json.dumps(_schema(cls), indent=1, sort_keys=True)
    if os.environ.get("COEXPLORE_UPDATE_SCHEMAS") == "1" and not path.exists():
        path.write_text(current + "\n")
    assert path.exists(), (
        f"{name} v{version} has no schema snapshot: a new message or a version bump; "
        "run with COEXPLORE_UPDATE_SCHEMAS=1 to record it"
    )
    assert json.loads(path.read_text()) == json.loads(current), (
        f"{name} changed without a schema_version bump (snapshot {path.name})"
    )


def test_scene_graph_reusing_its_nodes_encodes_the_same_bytes() -> None:
    """The scene graph's nodes are packed once while they are the same objects
    (``codec._encode_reusing``): the bytes are those of packing the whole dump, whichever
    nodes were kept, replaced, added or dropped since the last encoding."""
    import msgpack

    def node(i: int, x: float) -> ObjectNode:
        return ObjectNode(
            object_id=i,
            category="chair" if i % 2 else "dining table",
            x_m=x,
            y_m=-x,
            confidence=0.8,
            times_seen=i + 1,
            room_id=None if i % 3 else 2,
            footprint_xy_m=((x, 0.0), (x + 0.5, 0.25), (x, 0.5)),
            other_footprints_xy_m=(((x, 1.0), (x + 1.0, 1.0), (x, 2.0)),) if i % 2 else (),
            existence=0.5,
        )

    room = RoomNode(room_id=2, room_type="kitchen", x_m=1.0, y_m=2.0, extent_m=3.0, n_keyframes=4)
    nodes = [node(i, 0.1 * i) for i in range(6)]
    graphs = [
        (tuple(nodes), ()),
        (tuple(nodes), (room,)),  # the same nodes again
        ((*nodes[:2], node(2, 9.0), *nodes[3:]), (room,)),  # one replaced
        ((*nodes[1:], node(7, 1.5)), (room,)),  # one dropped, one added
        ((), ()),
        (tuple(nodes), (room,)),
    ]
    for seq, (objects, rooms) in enumerate(graphs):
        msg = SceneGraph(
            header=H.model_copy(update={"seq": seq}),
            objects=objects,
            rooms=rooms,
            related={"fridge": ("microwave", "kitchen")},
        )
        whole = msgpack.packb(["SceneGraph", msg.model_dump(mode="python")], use_bin_type=True)
        assert codec.encode(msg) == whole
        assert codec.decode(codec.encode(msg), SceneGraph) == msg


def test_wrong_type_is_a_decode_error() -> None:
    with pytest.raises(DecodeError):
        codec.decode(codec.encode(EXAMPLES[0]), LaserScan)


def test_unknown_field_is_rejected() -> None:
    import msgpack

    body = EXAMPLES[0].model_dump(mode="python")
    body["surprise"] = 1
    with pytest.raises(DecodeError):
        codec.decode(msgpack.packb(["PoseStamped", body], use_bin_type=True), PoseStamped)


def test_ndarray_size_mismatch_is_rejected() -> None:
    with pytest.raises(ValueError):
        NDArray(data=b"\x00" * 3, shape=(2, 2), dtype="int8")


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=256))
def test_random_bytes_only_raise_decode_error(payload: bytes) -> None:
    for cls in (PoseStamped, LaserScan, GridDelta, SceneGraph):
        try:
            codec.decode(payload, cls)
        except DecodeError:
            pass


_leaf = (
    st.none()
    | st.booleans()
    | st.integers(-(2**63), 2**63 - 1)
    | st.floats()
    | st.text(max_size=8)
    | st.binary(max_size=8)
)
_garbage = st.recursive(
    _leaf,
    lambda inner: (
        st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
    ),
    max_leaves=20,
)


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(sorted(MESSAGE_TYPES)), _garbage)
def test_well_framed_garbage_only_raises_decode_error(name: str, body: Any) -> None:
    import msgpack

    payload = msgpack.packb([name, body], use_bin_type=True)
    try:
        codec.decode(payload, MESSAGE_TYPES[name])
    except DecodeError:
        pass


@settings(max_examples=200, deadline=None)
@given(st.sampled_from(EXAMPLES), st.data())
def test_mutated_messages_only_raise_decode_error(message: Message, data: st.DataObject) -> None:
    raw = bytearray(codec.encode(message))
    for _ in range(data.draw(st.integers(1, 4))):
        index = data.draw(st.integers(0, len(raw) - 1))
        raw[index] = data.draw(st.integers(0, 255))
    try:
        codec.decode(bytes(raw), type(message))
    except DecodeError:
        pass

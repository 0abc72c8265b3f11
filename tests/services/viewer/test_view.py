"""RobotView: bus messages become Foxglove messages that decode against their schemas and
say what the robot thinks (grid layout, scan geometry, trajectory, boxes on the frame,
scene graph, plan, mission story, forbidden regions, ground truth)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from foxglove.messages import Grid, LaserScan, SceneUpdate

from common import codec, keys
from common.ltlf.compiler import compile_ltlf
from common.ltlf.dfa import dfa_to_msg
from common.ltlf.parser import parse
from common.msgs import (
    AtomSpec,
    Detection2D,
    DfaTransition,
    Frontier,
    FrontierList,
    GridInfo,
    GridSnapshot,
    Header,
    KeyframeDetections,
    Message,
    MissionState,
    NavGoal,
    NDArray,
    ObjectNode,
    Plan,
    PlanWaypoint,
    Pose2D,
    PoseStamped,
    SceneGraph,
)
from common.msgs import LaserScan as ScanMsg
from common.settings import Settings
from common.world.fixtures import two_room_house
from services.viewer import topics
from services.viewer.readback import json_decoder, protobuf_decoder
from services.viewer.view import Output, RobotView

ROBOT = "robot1"
SETTINGS = Settings()


def header(seq: int, stamp_s: float = 1.0) -> Header:
    return Header(robot_id=ROBOT, stamp_s=stamp_s, seq=seq, tick=seq)


def decode(output: Output) -> Any:
    """The output as Foxglove decodes it: protobuf against the channel schema, or JSON
    against the mission schema."""
    topic, message = output
    if isinstance(message, dict):
        import json

        return json_decoder(json.dumps(topics.MISSION_SCHEMA))(json.dumps(message).encode())
    schema = type(message).get_schema()
    assert schema.name == topic.schema
    return protobuf_decoder(schema.name, bytes(schema.data))(message.encode())


def feed(view: RobotView, key: str, message: Message) -> dict[str, Any]:
    return {topic.name: decode((topic, m)) for topic, m in view.feed(key, codec.encode(message))}


def test_grid_keeps_rows_along_y_and_the_inflation_band_around_walls() -> None:
    view = RobotView(SETTINGS)
    cells = np.zeros((20, 30), np.int8)
    cells[:, 15] = 100
    cells[0, 0] = -1
    info = GridInfo(resolution_m=0.05, origin_x_m=-1.0, origin_y_m=2.0, rows=20, cols=30)
    snap = GridSnapshot(header=header(0), info=info, cells=NDArray.from_array(cells))
    out = feed(view, keys.grid(ROBOT), snap)
    grid = out[topics.GRID.name]
    assert grid.column_count == 30 and grid.row_stride == 60 and grid.cell_stride == 2
    assert [(f.name, f.offset) for f in grid.fields] == [("occupancy", 0), ("shade", 1)]
    assert grid.cell_size.x == pytest.approx(0.05)
    assert (grid.pose.position.x, grid.pose.position.y) == (-1.0, 2.0)
    back = np.frombuffer(grid.data, np.int8).reshape(20, 30, 2)
    assert np.array_equal(back[..., 0], cells)
    shade = back[..., 1].view(np.uint8)
    assert (shade[0, 0], shade[0, 1], shade[0, 15]) == (128, 255, 0)
    band = np.frombuffer(out[topics.INFLATED.name].data, np.uint8).reshape(20, 30)
    radius_cells = (SETTINGS.grid.robot_radius_m + SETTINGS.planner.clearance_margin_m) / 0.05
    assert band[:, 15].sum() == 0  # the wall itself is not the band
    assert band[5, 14] == 1 and band[5, 16] == 1
    assert band[5, 15 - math.ceil(radius_cells) - 1] == 0  # beyond the radius


def test_scan_is_drawn_from_the_robot_pose_with_the_beam_angles() -> None:
    view = RobotView(SETTINGS)
    ranges = np.array([1.0, 2.0, np.inf], np.float32)
    scan = ScanMsg(
        header=header(0),
        pose=Pose2D(x_m=1.0, y_m=2.0, yaw_rad=math.pi / 2),
        angle_min_rad=-0.5,
        angle_increment_rad=0.5,
        range_max_m=4.0,
        ranges_m=NDArray.from_array(ranges),
    )
    msg = feed(view, keys.scan(ROBOT), scan)[topics.SCAN.name]
    assert (msg.start_angle, msg.end_angle) == (-0.5, 0.5)
    assert list(msg.ranges[:2]) == [1.0, 2.0] and math.isinf(msg.ranges[2])
    q = msg.pose.orientation
    assert 2 * math.atan2(q.z, q.w) == pytest.approx(math.pi / 2)
    assert msg.frame_id == "map"


def test_trajectory_grows_with_the_poses_and_duplicates_are_dropped() -> None:
    view = RobotView(SETTINGS)
    for i in range(5):
        pose = PoseStamped(
            header=header(i, 0.1 * i), pose=Pose2D(x_m=0.1 * i, y_m=0.0, yaw_rad=0.0)
        )
        out = feed(view, keys.pose(ROBOT), pose)
        assert out[topics.POSE.name].pose.position.x == pytest.approx(0.1 * i)
        assert len(out[topics.TRAJECTORY.name].poses) == i + 1
    again = PoseStamped(header=header(4, 0.4), pose=Pose2D(x_m=0.4, y_m=0.0, yaw_rad=0.0))
    assert view.feed(keys.pose(ROBOT), codec.encode(again)) == []
    assert view.counters["duplicates"] == 1
    assert view.feed(keys.pose(ROBOT), b"\x92\xa5bogus\x01") == []
    assert view.counters["malformed"] == 1


def test_boxes_carry_the_frame_stamp_and_their_labels() -> None:
    view = RobotView(SETTINGS)
    det = KeyframeDetections(
        header=header(0, 3.0),
        frame_seq=7,
        frame_stamp_s=2.7,
        room_type="kitchen",
        detections=(
            Detection2D(label="fridge", x0_px=10, y0_px=20, x1_px=50, y1_px=80, confidence=0.9),
        ),
    )
    ann = feed(view, keys.detections(ROBOT), det)[topics.DETECTIONS.name]
    assert ann.points[0].timestamp.seconds == 2 and ann.points[0].timestamp.nanos == 700_000_000
    corners = [(p.x, p.y) for p in ann.points[0].points]
    assert corners == [(10, 20), (50, 20), (50, 80), (10, 80)]
    assert [t.text for t in ann.texts] == ["room: kitchen", "fridge 0.90"]


def test_path_plan_and_clusters() -> None:
    view = RobotView(SETTINGS)
    path = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0]])
    goal = NavGoal(
        header=header(0),
        goal_id=1,
        goal=Pose2D(x_m=1, y_m=1, yaw_rad=0),
        path_xy_m=NDArray.from_array(path),
    )
    poses = feed(view, keys.nav_goal(ROBOT), goal)[topics.PATH.name].poses
    assert [(p.position.x, p.position.y) for p in poses] == [(0, 0), (1, 0), (1, 1)]
    assert 2 * math.atan2(poses[2].orientation.z, poses[2].orientation.w) == pytest.approx(
        math.pi / 2
    )
    plan = Plan(
        header=header(0),
        dfa_state=0,
        waypoints=(
            PlanWaypoint(kind="semantic_object", x_m=2, y_m=1, value=0.8, cost=3.5, label="fridge"),
            PlanWaypoint(kind="frontier", x_m=-1, y_m=0, value=0.1, cost=1.0),
        ),
    )
    out = feed(view, keys.plan(ROBOT), plan)
    waypoints = [e for e in out[topics.PLAN.name].entities if e.id.startswith("waypoint/")]
    assert [e.texts[0].text for e in waypoints] == [
        "1. semantic_object fridge v=0.80 c=3.5  <- next",
        "2. frontier v=0.10 c=1.0",
    ]
    first, second = (e.spheres[0].size.x for e in waypoints)
    assert first > second  # the chosen waypoint stands out
    clusters = out[topics.CLUSTERS.name].entities
    assert len(clusters) == 1 and clusters[0].cylinders[0].size.x == pytest.approx(
        2 * SETTINGS.planner.cluster_radius_m
    )


def _mission(formula: str, atoms: dict[str, AtomSpec]) -> Any:
    dfa = compile_ltlf(parse(formula), tuple(atoms))
    return dfa_to_msg(dfa, header(0), "laundry", atoms)


def test_mission_state_story_and_forbidden_regions() -> None:
    atoms = {
        "wash": AtomSpec(object="washing machine", dwell_s=10.0),
        "sofa": AtomSpec(object="sofa", dwell_s=0.0),
    }
    view = RobotView(SETTINGS, formula="F wash & G !sofa")
    assert feed(view, keys.mission_dfa(ROBOT), _mission("F wash & G !sofa", atoms)) == {}
    sofa = ObjectNode(
        object_id=3,
        category="sofa",
        x_m=2.0,
        y_m=1.0,
        confidence=0.9,
        times_seen=2,
        footprint_xy_m=((1.5, 0.8), (2.5, 0.8), (2.5, 1.2), (1.5, 1.2)),
    )
    wash = ObjectNode(
        object_id=4, category="washing machine", x_m=-2.0, y_m=1.0, confidence=0.7, times_seen=1
    )
    running = MissionState(header=header(0), mission_name="laundry", dfa_state=0, status="running")
    out = feed(view, keys.mission_state(ROBOT), running)
    state = out[topics.MISSION.name]
    assert state["formula"] == "F wash & G !sofa" and state["status"] == "running"
    assert state["atoms"]["wash"] == {"object": "washing machine", "dwell_s": 10.0}
    assert [line.message for line in [out[topics.MISSION_LOG.name]]] == [
        "mission laundry: RUNNING in q0"
    ]
    graph = SceneGraph(header=header(1), objects=(sofa, wash), rooms=())
    out = feed(view, keys.scene_graph(ROBOT), graph)
    (region,) = out[topics.FORBIDDEN.name].entities
    assert region.cylinders[0].size.x == pytest.approx(2 * SETTINGS.mission.r_visit_m)
    assert (region.cylinders[0].pose.position.x, region.cylinders[0].pose.position.y) == (2.0, 1.0)
    labels = sorted(e.texts[0].text for e in out[topics.OBJECTS.name].entities)
    assert labels == ["sofa #3 c=0.90 n=2", "washing machine #4 c=0.70 n=1"]
    outlines = {
        e.id: [(p.x, p.y) for p in e.lines[0].points]
        for e in out[topics.OBJECTS.name].entities
        if e.lines
    }
    assert outlines == {"object/3": [(1.5, 0.8), (2.5, 0.8), (2.5, 1.2), (1.5, 1.2)]}
    # the scene graph unchanged: nothing new to draw
    assert feed(view, keys.scene_graph(ROBOT), graph.model_copy(update={"header": header(2)})) == {}
    step = DfaTransition(stamp_s=5.0, source=0, target=1, true_atoms=("wash",))
    done = MissionState(
        header=header(1, 5.0),
        mission_name="laundry",
        dfa_state=1,
        status="accepted",
        true_atoms=("wash",),
        history=(step,),
    )
    lines = [
        m
        for t, m in view.feed(keys.mission_state(ROBOT), codec.encode(done))
        if t == topics.MISSION_LOG
    ]
    assert [decode((topics.MISSION_LOG, m)).message for m in lines] == [
        "q0 -> q1 on {wash}",
        "mission laundry: ACCEPTED in q1",
    ]
    again = done.model_copy(update={"header": header(2, 5.1)})
    lines = [
        m
        for t, m in view.feed(keys.mission_state(ROBOT), codec.encode(again))
        if t == topics.MISSION_LOG
    ]
    assert lines == []  # each transition once


def test_truth_objects_and_frontiers() -> None:
    house = two_room_house()
    view = RobotView(SETTINGS, truth=house.objects)
    ((topic, update),) = view.initial()
    assert topic == topics.TRUTH and isinstance(update, SceneUpdate)
    truth = decode((topic, update))
    assert sorted(e.texts[0].text for e in truth.entities) == sorted(
        f"true {o.category}" for o in house.objects
    )
    assert all(len(e.lines[0].points) >= 3 for e in truth.entities)
    frontiers = FrontierList(
        header=header(0),
        frontiers=(
            Frontier(
                frontier_id=2, x_m=1, y_m=2, centroid_x_m=1.1, centroid_y_m=2.1, size_cells=14
            ),
        ),
    )
    (entity,) = feed(view, keys.frontiers(ROBOT), frontiers)[topics.FRONTIERS.name].entities
    assert entity.id == "frontier/2" and entity.texts[0].text == "frontier 14"


def test_every_channel_kind_has_a_foxglove_schema() -> None:
    from services.viewer.sink import _TYPED

    assert {t.schema for t in topics.TOPICS} - {"json"} <= set(_TYPED)
    assert len({t.name for t in topics.TOPICS}) == len(topics.TOPICS)
    assert all(t.name.startswith("/") for t in topics.TOPICS)
    for cls in (Grid, LaserScan, SceneUpdate):
        assert cls.get_schema().encoding == "protobuf"

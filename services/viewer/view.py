"""What the robot thinks, as Foxglove messages: :class:`RobotView` turns the bus messages of
one robot (decoded through :mod:`common.msgs`) into the messages of the channels in
:mod:`services.viewer.topics`. The live viewer (``node.py``) and ``coexplore record`` both
feed it; it never publishes on the bus.

It keeps what a view needs across messages: the grid assembled from snapshots and deltas
(:class:`common.grid.occupancy.GridAssembler`), the trajectory, the newest scene graph,
automaton, mission state and plan. Images of the grid are produced at most every
``grid_period_s`` of message time (the planner's period, paper §V: 2 Hz), so that a long
run stays light to stream and to record.
"""

from __future__ import annotations

import logging
from collections import Counter
from collections.abc import Callable
from typing import Any

import numpy as np
from foxglove.messages import (
    CompressedImage,
    Grid,
    ImageAnnotations,
    LaserScan,
    Log,
    PoseInFrame,
    PosesInFrame,
    SceneUpdate,
)

from common import codec, keys
from common.codec import DecodeError
from common.grid.occupancy import GridAssembler
from common.ltlf.analysis import forbidden_atoms
from common.ltlf.dfa import dfa_from_msg
from common.msgs import (
    CameraFrame,
    DfaMsg,
    EpisodeSummary,
    FrontierList,
    GridDelta,
    GridSnapshot,
    KeyframeDetections,
    Message,
    MissionState,
    NavGoal,
    Plan,
    Pose2D,
    PoseStamped,
    SceneGraph,
)
from common.msgs import LaserScan as ScanMsg
from common.settings import Settings
from common.world.house import WorldObject
from services.viewer import map_view, mission_view, plan_view, robot_view, scene_view, topics
from services.viewer.topics import Topic

log = logging.getLogger(__name__)

FoxgloveMessage = (
    Grid
    | SceneUpdate
    | PoseInFrame
    | PosesInFrame
    | LaserScan
    | CompressedImage
    | ImageAnnotations
    | Log
)
#: One message for one channel: a Foxglove message, or a dict for the JSON channel.
Output = tuple[Topic, FoxgloveMessage | dict[str, Any]]


class RobotView:
    """The view of robot ``settings.robot_id`` (see the module docstring)."""

    def __init__(
        self,
        settings: Settings,
        *,
        formula: str = "",
        truth: tuple[WorldObject, ...] | None = None,
        grid_period_s: float = 0.5,
    ) -> None:
        self.settings = settings
        self.robot = settings.robot_id
        self.formula = formula
        self.truth = truth
        self.grid_period_s = grid_period_s
        self.counters: Counter[str] = Counter()
        self.grid = GridAssembler()
        self.trajectory = robot_view.Trajectory()
        self.pose: Pose2D | None = None
        self.scene: SceneGraph | None = None
        self.dfa: DfaMsg | None = None
        self.state: MissionState | None = None
        self.mission_log = mission_view.MissionLog()
        self._grid_shown_s: float | None = None
        self._grid_dirty = False
        self._last_seq: dict[str, int] = {}
        self._forbidden: dict[int, dict[str, str]] = {}
        self._shown: dict[str, object] = {}
        r = self.robot
        self._handlers: dict[str, tuple[Any, Callable[[Any], list[Output]]]] = {
            keys.pose(r): (PoseStamped, self._on_pose),
            keys.scan(r): (ScanMsg, self._on_scan),
            keys.camera(r): (CameraFrame, self._on_camera),
            keys.grid(r): ((GridSnapshot, GridDelta), self._on_grid),
            keys.frontiers(r): (FrontierList, self._on_frontiers),
            keys.scene_graph(r): (SceneGraph, self._on_scene),
            keys.detections(r): (KeyframeDetections, self._on_detections),
            keys.mission_dfa(r): (DfaMsg, self._on_dfa),
            keys.mission_state(r): (MissionState, self._on_state),
            keys.plan(r): (Plan, self._on_plan),
            keys.nav_goal(r): (NavGoal, self._on_goal),
            keys.episode(r): (EpisodeSummary, self._on_episode),
        }

    @property
    def keys(self) -> tuple[str, ...]:
        """The bus keys the view reads."""
        return tuple(self._handlers)

    def initial(self) -> list[Output]:
        """What is known before any message: the true objects, in simulation."""
        if self.truth is None:
            return []
        return [(topics.TRUTH, scene_view.truth_update(0.0, self.truth))]

    def feed(self, key: str, payload: bytes) -> list[Output]:
        """The channel messages that one bus sample produces (none for keys the view does
        not read, duplicates, and payloads that do not decode, which are counted)."""
        handler = self._handlers.get(key)
        if handler is None:
            return []
        expected, on_message = handler
        try:
            msg = codec.decode(payload, expected)
        except DecodeError as exc:
            self.counters["malformed"] += 1
            log.debug("dropped a malformed message on %s: %s", key, exc)
            return []
        if self._duplicate(key, msg):
            self.counters["duplicates"] += 1
            return []
        self.counters["messages"] += 1
        return on_message(msg)

    def _duplicate(self, key: str, msg: Message) -> bool:
        """A message already seen: the lockstep resends a stalled tick's messages with their
        sequence numbers. Sequence 0 is always news (a restarted producer starts again);
        the grid assembler judges grid messages itself."""
        header = getattr(msg, "header", None)
        if header is None or key == keys.grid(self.robot):
            return False
        last = self._last_seq.get(key)
        if last is not None and 0 < header.seq <= last:
            return True
        self._last_seq[key] = header.seq
        return False

    def _changed(self, topic: Topic, content: object) -> bool:
        """Whether ``content`` differs from what ``topic`` shows (scene updates replace
        the whole topic, so an unchanged one need not be sent again)."""
        if self._shown.get(topic.name) == content:
            return False
        self._shown[topic.name] = content
        return True

    # ------------------------------------------------------------------ robot
    def _on_pose(self, msg: PoseStamped) -> list[Output]:
        stamp = msg.header.stamp_s
        self.pose = msg.pose
        out: list[Output] = [(topics.POSE, robot_view.robot_pose(stamp, msg.pose))]
        if self.trajectory.add(msg.pose):
            out.append((topics.TRAJECTORY, robot_view.poses_in_frame(stamp, self.trajectory.poses)))
        return out

    def _on_scan(self, msg: ScanMsg) -> list[Output]:
        return [(topics.SCAN, robot_view.laser_scan(msg))]

    def _on_camera(self, msg: CameraFrame) -> list[Output]:
        return [(topics.IMAGE, robot_view.camera_image(msg))]

    def _on_detections(self, msg: KeyframeDetections) -> list[Output]:
        annotations = robot_view.box_annotations(msg.frame_stamp_s, msg.room_type, msg.detections)
        return [(topics.DETECTIONS, annotations)]

    def _on_goal(self, msg: NavGoal) -> list[Output]:
        path = np.asarray(msg.path_xy_m.to_array(), dtype=np.float64)
        poses = [] if msg.stop or path.size == 0 else robot_view.path_poses(path)
        return [(topics.PATH, robot_view.poses_in_frame(msg.header.stamp_s, poses))]

    # -------------------------------------------------------------------- map
    def _on_grid(self, msg: GridSnapshot | GridDelta) -> list[Output]:
        if not self.grid.apply(msg):
            self.counters["grid_rejected"] = self.grid.rejected
            return []
        self._grid_dirty = True
        stamp = msg.header.stamp_s
        due = self._grid_shown_s is None or stamp - self._grid_shown_s >= self.grid_period_s
        if not due and isinstance(msg, GridDelta):
            return []
        return self._grid_images(stamp)

    def _grid_images(self, stamp_s: float) -> list[Output]:
        info, cells = self.grid.info, self.grid.cells
        if info is None or cells is None or not self._grid_dirty:
            return []
        self._grid_shown_s = stamp_s
        self._grid_dirty = False
        radius = self.settings.grid.robot_radius_m + self.settings.planner.clearance_margin_m
        band = map_view.inflation_band(cells, info.resolution_m, radius)
        return [
            (topics.GRID, map_view.occupancy_grid(stamp_s, info, cells)),
            (topics.INFLATED, map_view.inflated_grid(stamp_s, info, band)),
        ]

    def _on_frontiers(self, msg: FrontierList) -> list[Output]:
        if not self._changed(topics.FRONTIERS, msg.frontiers):
            return []
        return [(topics.FRONTIERS, map_view.frontier_update(msg.header.stamp_s, msg.frontiers))]

    # ------------------------------------------------------------------ scene
    def _on_scene(self, msg: SceneGraph) -> list[Output]:
        self.scene = msg
        stamp = msg.header.stamp_s
        out: list[Output] = []
        if self._changed(topics.OBJECTS, msg.objects):
            out.append((topics.OBJECTS, scene_view.object_update(stamp, msg.objects)))
        if self._changed(topics.ROOMS, msg.rooms):
            out.append((topics.ROOMS, scene_view.room_update(stamp, msg.rooms)))
        return out + self._forbidden_update(stamp)

    def _forbidden_categories(self) -> dict[str, str]:
        """category -> atom, for the atoms forbidden in the current DFA state."""
        if self.dfa is None or self.state is None:
            return {}
        q = self.state.dfa_state
        cached = self._forbidden.get(q)
        if cached is None:
            try:
                atoms = forbidden_atoms(dfa_from_msg(self.dfa), q)
            except (ValueError, IndexError) as exc:
                self.counters["bad_dfa"] += 1
                log.debug("cannot analyse the DFA: %s", exc)
                atoms = frozenset()
            specs = self.dfa.atom_specs
            cached = {specs[a].object: a for a in sorted(atoms) if a in specs}
            self._forbidden[q] = cached
        return cached

    def _forbidden_update(self, stamp_s: float) -> list[Output]:
        objects = self.scene.objects if self.scene is not None else ()
        regions = map_view.forbidden_regions(
            objects, self._forbidden_categories(), self.settings.mission.r_visit_m
        )
        if not self._changed(topics.FORBIDDEN, regions):
            return []
        return [(topics.FORBIDDEN, map_view.forbidden_update(stamp_s, regions))]

    # ---------------------------------------------------------------- mission
    def _on_dfa(self, msg: DfaMsg) -> list[Output]:
        self.dfa = msg
        self._forbidden.clear()
        return []

    def _on_state(self, msg: MissionState) -> list[Output]:
        previous = self.state.dfa_state if self.state is not None else None
        self.state = msg
        out: list[Output] = [
            (topics.MISSION, mission_view.mission_json(msg, self.dfa, self.formula))
        ]
        out += [(topics.MISSION_LOG, line) for line in self.mission_log.lines(msg)]
        if msg.dfa_state != previous:
            out += self._forbidden_update(msg.header.stamp_s)
        return out

    def _on_episode(self, msg: EpisodeSummary) -> list[Output]:
        out: list[Output] = [(topics.MISSION_LOG, mission_view.episode_line(msg))]
        return out + self._grid_images(msg.header.stamp_s)

    # ------------------------------------------------------------------- plan
    def _on_plan(self, msg: Plan) -> list[Output]:
        stamp = msg.header.stamp_s
        radius = self.settings.planner.cluster_radius_m
        return [
            (topics.PLAN, plan_view.plan_update(stamp, msg.waypoints, self.pose)),
            (topics.CLUSTERS, plan_view.cluster_update(stamp, msg.waypoints, radius)),
        ]

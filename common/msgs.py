"""The wire contract: every message that crosses the bus (ARCHITECTURE.md §1, §3).

Models are pydantic v2, frozen, ``extra="forbid"``; each top-level message carries a
``schema_version`` literal that is bumped on every incompatible change (the JSON Schema
snapshots in ``tests/contract/schemas/`` enforce it). Arrays travel as :class:`NDArray`
(bytes + shape + dtype), never as lists. Units are in the field names: ``_m`` metres,
``_rad`` radians, ``_s`` seconds (sim time in lockstep, wall time in real time).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
import numpy.typing as npt
from pydantic import BaseModel, ConfigDict, Field, model_validator

_ALLOWED_DTYPES = frozenset(
    {"bool", "int8", "uint8", "int16", "uint16", "int32", "uint32", "int64", "float32", "float64"}
)


class Model(BaseModel):
    """Base of every wire model: immutable, unknown fields rejected."""

    model_config = ConfigDict(frozen=True, extra="forbid")


class Message(Model):
    """A top-level message: has a header and a schema version."""

    SCHEMA_VERSION: ClassVar[int] = 1


class NDArray(Model):
    """A numpy array as raw little-endian bytes with its shape and dtype."""

    data: bytes
    shape: tuple[int, ...]
    dtype: str

    @model_validator(mode="after")
    def _check_size(self) -> NDArray:
        if self.dtype not in _ALLOWED_DTYPES:
            raise ValueError(f"dtype {self.dtype!r} not allowed")
        if any(s < 0 for s in self.shape):
            raise ValueError("negative dimension")
        expected = int(np.prod(self.shape, dtype=np.int64)) * np.dtype(self.dtype).itemsize
        if expected != len(self.data):
            raise ValueError(f"{len(self.data)} bytes for shape {self.shape} {self.dtype}")
        return self

    @classmethod
    def from_array(cls, array: npt.ArrayLike) -> NDArray:
        arr = np.ascontiguousarray(array)
        if arr.dtype.byteorder == ">":
            arr = arr.astype(arr.dtype.newbyteorder("<"))
        return cls(data=arr.tobytes(), shape=tuple(int(s) for s in arr.shape), dtype=arr.dtype.name)

    def to_array(self) -> npt.NDArray[Any]:
        """A read-only view of the bytes as an array (copy it to modify)."""
        return np.frombuffer(self.data, dtype=np.dtype(self.dtype).newbyteorder("<")).reshape(
            self.shape
        )


class Header(Model):
    """Who sent it, when, and its place in the sender's sequence on this topic.

    ``tick`` is the lockstep tick the message belongs to (-1 in real time); ``stamp_s`` is
    sim time in lockstep and wall time in real time.
    """

    robot_id: str
    stamp_s: float
    seq: int = Field(ge=0)
    tick: int = -1


class Pose2D(Model):
    """A planar pose in the map frame."""

    x_m: float
    y_m: float
    yaw_rad: float


class PoseStamped(Message):
    """The robot's pose (odometry/localization), ``sensors/pose``."""

    schema_version: Literal[1] = 1
    header: Header
    pose: Pose2D
    linear_mps: float = 0.0
    angular_radps: float = 0.0
    distance_m: float = 0.0
    collided: bool = False


class LaserScan(Message):
    """A 2D lidar scan, ``sensors/scan``. Beam i points at ``angle_min_rad + i*increment``
    relative to the robot heading; ``ranges_m`` is float32, ``inf`` where nothing was hit."""

    schema_version: Literal[1] = 1
    header: Header
    pose: Pose2D
    angle_min_rad: float
    angle_increment_rad: float
    range_max_m: float
    ranges_m: NDArray


class CameraIntrinsics(Model):
    """Pinhole intrinsics in pixels of the transmitted image."""

    width_px: int = Field(gt=0)
    height_px: int = Field(gt=0)
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float


class CameraFrame(Message):
    """An RGB-D keyframe candidate, ``sensors/camera``.

    ``rgb`` is an encoded image (``rgb_encoding``); ``depth_m`` is float32 of shape (H, W)
    or (W,) (a depth row at the optical axis); ``pose`` is the robot pose at capture and
    the camera sits at ``camera_height_m`` looking along the heading.
    """

    schema_version: Literal[1] = 1
    header: Header
    pose: Pose2D
    rgb: bytes
    rgb_encoding: Literal["png", "jpeg"] = "png"
    depth_m: NDArray
    intrinsics: CameraIntrinsics
    camera_height_m: float = 0.9


class GridInfo(Model):
    """Geometry of an occupancy grid: cell (row, col) covers
    x in [origin_x_m + col*res, +res), y in [origin_y_m + row*res, +res)."""

    resolution_m: float = Field(gt=0)
    origin_x_m: float
    origin_y_m: float
    rows: int = Field(ge=0)
    cols: int = Field(ge=0)


class GridSnapshot(Message):
    """A whole occupancy grid, ``map/grid``. ``cells`` is int8: -1 unknown, 0 free, 100
    occupied (row-major, shape (rows, cols))."""

    schema_version: Literal[1] = 1
    kind: Literal["snapshot"] = "snapshot"
    header: Header
    info: GridInfo
    cells: NDArray


class GridTile(Model):
    """A changed rectangle of the grid starting at (row0, col0)."""

    row0: int = Field(ge=0)
    col0: int = Field(ge=0)
    cells: NDArray


class GridDelta(Message):
    """The tiles that changed since the message with ``base_seq``, ``map/grid``."""

    schema_version: Literal[1] = 1
    kind: Literal["delta"] = "delta"
    header: Header
    info: GridInfo
    base_seq: int = Field(ge=0)
    tiles: tuple[GridTile, ...]


GridUpdate = Annotated[GridSnapshot | GridDelta, Field(discriminator="kind")]


class Frontier(Model):
    """A frontier cluster (paper §IV-C "Geometric exploration") with its waypoint."""

    frontier_id: int
    x_m: float
    y_m: float
    centroid_x_m: float
    centroid_y_m: float
    size_cells: int = Field(ge=0)


class FrontierList(Message):
    """Frontiers and map statistics, ``map/frontiers``."""

    schema_version: Literal[1] = 1
    header: Header
    frontiers: tuple[Frontier, ...]
    known_free_m2: float = 0.0
    known_m2: float = 0.0


class ObjectNode(Message):
    """An object prototype o = (λ, x, c, n, h) (paper eq. 4)."""

    schema_version: Literal[3] = 3
    object_id: int
    category: str
    x_m: float
    y_m: float
    confidence: float = Field(ge=0.0, le=1.0)
    times_seen: int = Field(ge=1)
    room_id: int | None = None
    #: The estimated footprint [m]: the convex hull of the object's surface points seen
    #: with depth (a point or a segment after one view); empty when unknown.
    footprint_xy_m: tuple[tuple[float, float], ...] = ()
    #: Beyond the paper: the belief that the object is really there
    #: (``common/scene/existence.py``); 1 when perception keeps no belief.
    existence: float = Field(default=1.0, ge=0.0, le=1.0)
    #: Retired: the belief fell below the floor (kept to show what was doubted).
    retired: bool = False


class RoomNode(Message):
    """A room of the room layer H_k (paper §IV-A): a cluster of same-type keyframes."""

    schema_version: Literal[1] = 1
    room_id: int
    room_type: str
    x_m: float
    y_m: float
    extent_m: float = Field(ge=0.0)
    n_keyframes: int = Field(ge=0)


class SceneGraph(Message):
    """Objects and rooms of S_k plus the related categories L_rel per mission category,
    ``scene/graph``."""

    schema_version: Literal[3] = 3
    header: Header
    objects: tuple[ObjectNode, ...]
    rooms: tuple[RoomNode, ...]
    related: dict[str, tuple[str, ...]] = Field(default_factory=dict)


class AtomSpec(Model):
    """A proposition ℓ^λ_τ: stay within r_visit of an object of category λ for τ seconds."""

    object: str
    dwell_s: float | None = Field(default=None, ge=0.0)


class MissionSpec(Message):
    """A mission (ARCHITECTURE.md §5): an LTLf formula over named atoms."""

    schema_version: Literal[1] = 1
    name: str
    description: str = ""
    formula: str
    atoms: dict[str, AtomSpec]


class DfaEdge(Model):
    """A transition guarded by a DNF over the DFA's atoms: each cube has one entry per
    atom (1 true, 0 false, -1 either)."""

    source: int
    target: int
    cubes: tuple[tuple[int, ...], ...]


class DfaMsg(Message):
    """A mission automaton A_φ = (Q, q0, Σ, δ, Q_F) (paper eq. 6), ``mission/dfa``.

    ``atom_specs`` gives each atom's object category and its effective dwell τ (the
    default τ_visit filled in, 0 for atoms that only occur negated), so that consumers
    need not read the mission file."""

    schema_version: Literal[3] = 3
    header: Header
    mission_name: str
    #: The mission's formula text (placeholders filled), for consumers that judge it.
    formula: str = ""
    atoms: tuple[str, ...]
    atom_specs: dict[str, AtomSpec] = Field(default_factory=dict)
    n_states: int = Field(ge=1)
    initial: int
    accepting: tuple[int, ...]
    edges: tuple[DfaEdge, ...]


class DfaTransition(Model):
    """One recorded step of the monitor that changed the DFA state."""

    stamp_s: float
    source: int
    target: int
    true_atoms: tuple[str, ...]


MissionStatus = Literal["running", "accepted", "violated", "infeasible"]


class AtomCredit(Model):
    """Why an atom is (or is not yet) true: the object in range, its existence belief and
    whether the monitor credits it (beyond the paper: a doubted object is not credited)."""

    atom: str
    object_id: int
    belief: float = Field(ge=0.0, le=1.0)
    credited: bool


class MissionState(Message):
    """The monitor's state q_k and verdict, ``mission/state``."""

    schema_version: Literal[3] = 3
    header: Header
    mission_name: str
    dfa_state: int
    status: MissionStatus
    #: Why the status is final (empty while running), for people.
    reason: str = ""
    true_atoms: tuple[str, ...] = ()
    dwell_progress_s: dict[str, float] = Field(default_factory=dict)
    history: tuple[DfaTransition, ...] = ()
    #: Per atom in range now: the object that makes it (or would make it) true.
    credits: tuple[AtomCredit, ...] = ()


#: ``look``: beyond the paper, a viewpoint from which an uncertain target is seen again.
WaypointKind = Literal["frontier", "semantic_object", "semantic_room", "mission", "look"]


class PlanWaypoint(Model):
    """One waypoint of the plan with its value v(w) and greedy cost (paper eqs. 5-10)."""

    kind: WaypointKind
    x_m: float
    y_m: float
    value: float
    cost: float
    label: str = ""


class Plan(Message):
    """The ordered high-level plan π_k (paper eq. 10), ``planner/plan``.

    ``exploration_done``: no frontier is left that the robot can reach and learn from
    (the mission service then judges feasibility on what is mapped, paper §V)."""

    schema_version: Literal[4] = 4
    header: Header
    dfa_state: int
    waypoints: tuple[PlanWaypoint, ...]
    exploration_done: bool = False
    #: Why the planner has nothing to do, for people ("gave up: no progress since ...").
    note: str = ""


class NavGoal(Message):
    """Where the base goes next, ``nav/goal``: first turn in place by ``turn_rad``
    (counter-clockwise positive; a look-around), then the path (float64 (N, 2) in metres,
    map frame) to the goal, then stay ``dwell_s`` there. ``stop`` halts the base."""

    schema_version: Literal[2] = 2
    header: Header
    goal_id: int
    goal: Pose2D
    path_xy_m: NDArray
    dwell_s: float = Field(default=0.0, ge=0.0)
    stop: bool = False
    turn_rad: float = Field(default=0.0, ge=-4 * math.pi, le=4 * math.pi)


class ClockTick(Message):
    """Lockstep tick t (ARCHITECTURE.md §4), ``sim/clock``. Doubles as the simulator's
    watermark: ``published`` holds, per topic, the sequence number of the last message the
    simulator published for this tick (-1: none yet)."""

    schema_version: Literal[1] = 1
    header: Header
    tick: int = Field(ge=0)
    dt_s: float = Field(gt=0)
    published: dict[str, int] = Field(default_factory=dict)
    final: bool = False


class Watermark(Message):
    """A service finished tick t, ``<service>/watermark``: ``published`` holds, per topic,
    the sequence number of the last message it has published up to this tick (-1: none)."""

    schema_version: Literal[1] = 1
    header: Header
    service: str
    tick: int = Field(ge=0)
    published: dict[str, int] = Field(default_factory=dict)


HealthStatus = Literal["starting", "ok", "degraded", "failed", "stopped"]


class Health(Message):
    """A service's health and counters, ``<service>/health``."""

    schema_version: Literal[1] = 1
    header: Header
    service: str
    status: HealthStatus
    detail: str = ""
    counters: dict[str, int] = Field(default_factory=dict)


EpisodeOutcome = Literal["accepted", "violated", "infeasible", "timeout", "aborted"]


class EpisodeSummary(Message):
    """The end of an episode, ``sim/episode``: what ``coexplore up`` prints.

    ``trajectory_sha256`` digests the true pose (tick, x, y, yaw as little-endian
    int64 + 3 float64) of every tick: equal digests mean identical trajectories."""

    schema_version: Literal[3] = 3
    header: Header
    outcome: EpisodeOutcome
    sim_time_s: float
    wall_time_s: float
    distance_m: float
    coverage: float = Field(ge=0.0, le=1.0)
    collisions: int = 0
    mission_name: str = ""
    trajectory_sha256: str = ""
    #: Why the episode ended, for people (the mission's reason and the judge's view).
    end_reason: str = ""
    #: Ground truth (``common.world.judge``), when the world is simulated: whether the
    #: true trace satisfies the formula; None when there is no ground truth (replay).
    gt_satisfied: bool | None = None
    #: Failure causes by the judge: expl, seq, avoid, false_accept, missed,
    #: false_infeasible, stuck.
    causes: tuple[str, ...] = ()
    #: Time to satisfaction [s] from the first motion (ground truth), None if never.
    tts_s: float | None = None
    #: Longest stand-still [s] that was not a dwell.
    stuck_s: float = 0.0
    #: Categories the mission needed, present in the house, never detected.
    undetected: tuple[str, ...] = ()
    #: The formula that was judged (placeholders filled).
    formula: str = ""


class Detection2D(Model):
    """One object the VLM named on a keyframe: box ``(x0, y0, x1, y1)`` in pixels of the
    transmitted image (origin top-left) and its confidence (paper §IV-A)."""

    label: str
    x0_px: float
    y0_px: float
    x1_px: float
    y1_px: float
    confidence: float = Field(ge=0.0, le=1.0)


class KeyframeDetections(Message):
    """The VLM's answer for one keyframe, ``perception/detections``: the room type and the
    boxes, for the camera frame ``frame_seq`` (stamped ``frame_stamp_s``) on ``sensors/camera``.
    For people and tools that show what the robot saw; no service consumes it."""

    schema_version: Literal[1] = 1
    header: Header
    frame_seq: int = Field(ge=0)
    frame_stamp_s: float
    room_type: str
    detections: tuple[Detection2D, ...]


class SetMissionRequest(Message):
    """Request of the ``mission/set`` queryable."""

    schema_version: Literal[1] = 1
    spec: MissionSpec


class Ack(Message):
    """Reply of a queryable: ok or a reason."""

    schema_version: Literal[1] = 1
    ok: bool
    detail: str = ""


class SnapshotRequest(Message):
    """Request of ``map/snapshot`` and ``scene/snapshot``."""

    schema_version: Literal[1] = 1
    robot_id: str


#: Every top-level wire message, by name (codec tags and schema snapshots use it).
MESSAGE_TYPES: dict[str, type[Message]] = {
    cls.__name__: cls
    for cls in (
        PoseStamped,
        LaserScan,
        CameraFrame,
        GridSnapshot,
        GridDelta,
        FrontierList,
        ObjectNode,
        RoomNode,
        SceneGraph,
        MissionSpec,
        DfaMsg,
        MissionState,
        Plan,
        NavGoal,
        ClockTick,
        Watermark,
        Health,
        EpisodeSummary,
        KeyframeDetections,
        SetMissionRequest,
        Ack,
        SnapshotRequest,
    )
}

"""The wire contract: every message that crosses the bus (ARCHITECTURE.md §1, §3).

Models are pydantic v2, frozen, ``extra="forbid"``; each top-level message carries a
``schema_version`` literal that is bumped on every incompatible change (the JSON Schema
snapshots in ``tests/contract/schemas/`` enforce it). Arrays travel as :class:`NDArray`
(bytes + shape + dtype), never as lists. Units are in the field names: ``_m`` metres,
``_rad`` radians, ``_s`` seconds (sim time in lockstep, wall time in real time).

Every message comes from the network, so a model accepts only what a receiver can hold:
no NaN or infinity in any float field (arrays may hold ``inf``: a beam that hit nothing),
and the sizes below (arrays, scans, grids, paths, images, mission texts) are bounded, so
one message can neither exhaust a receiver's memory nor stall it.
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


#: Bounds of what one message may claim (receivers allocate from these).
MAX_ARRAY_DIMS = 4
#: Any one dimension of an array [elements].
MAX_ARRAY_DIM = 1 << 24
#: Beams of one scan (the simulated lidar has a few hundred).
MAX_SCAN_BEAMS = 16_384
#: Range of a lidar or depth camera [m]: far beyond any room, short of a grid that
#: would cover a town.
MAX_RANGE_M = 100.0
#: Cells of an occupancy grid (4096 x 4096: 205 m x 205 m at 0.05 m).
MAX_GRID_CELLS = 4096 * 4096
#: Points of a navigation path.
MAX_PATH_POINTS = 100_000
#: Bytes of an encoded camera image, and pixels of a depth image.
MAX_IMAGE_BYTES = 32 * 1024 * 1024
MAX_IMAGE_PIXELS = 4096 * 4096
#: Characters of a mission formula and atoms of a mission (the compiler has its own
#: bounds of time and memory: :class:`common.ltlf.params.CompileLimits`).
MAX_FORMULA_CHARS = 20_000
MAX_MISSION_ATOMS = 64


class Model(BaseModel):
    """Base of every wire model: immutable, unknown fields rejected, floats finite."""

    model_config = ConfigDict(frozen=True, extra="forbid", allow_inf_nan=False)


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
        if len(self.shape) > MAX_ARRAY_DIMS:
            raise ValueError(f"{len(self.shape)} dimensions (at most {MAX_ARRAY_DIMS})")
        if any(s < 0 or s > MAX_ARRAY_DIM for s in self.shape):
            raise ValueError(f"dimension out of [0, {MAX_ARRAY_DIM}] in {self.shape}")
        # Python integers: a numpy product would wrap around (2**32 x 2**32 -> 0).
        expected = math.prod(self.shape) * np.dtype(self.dtype).itemsize
        if expected != len(self.data):
            raise ValueError(f"{len(self.data)} bytes for shape {self.shape} {self.dtype}")
        return self

    @property
    def size(self) -> int:
        """Number of elements."""
        return math.prod(self.shape)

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
    #: The episode this message belongs to (``Settings.episode_id``; empty: unknown).
    #: Receivers drop messages of another (non-empty) episode, so an orphaned process of
    #: an earlier run cannot feed this one.
    episode: str = ""
    #: The publishing session (a random id per process): sequence numbers are checked
    #: per publisher, so a restarted producer or a stranger starts its own count.
    publisher: str = ""


class Pose2D(Model):
    """A planar pose in the map frame."""

    x_m: float
    y_m: float
    yaw_rad: float


class PoseStamped(Message):
    """The robot's pose (odometry/localization), ``sensors/pose``."""

    schema_version: Literal[2] = 2
    header: Header
    pose: Pose2D
    linear_mps: float = 0.0
    angular_radps: float = 0.0
    distance_m: float = 0.0
    collided: bool = False


class LaserScan(Message):
    """A 2D lidar scan, ``sensors/scan``. Beam i points at ``angle_min_rad + i*increment``
    relative to the robot heading; ``ranges_m`` is float32, ``inf`` where nothing was hit."""

    schema_version: Literal[2] = 2
    header: Header
    pose: Pose2D
    angle_min_rad: float
    angle_increment_rad: float
    range_max_m: float = Field(gt=0.0, le=MAX_RANGE_M)
    ranges_m: NDArray

    @model_validator(mode="after")
    def _check_beams(self) -> LaserScan:
        r = self.ranges_m
        if r.dtype not in ("float32", "float64") or len(r.shape) != 1:
            raise ValueError(f"ranges_m must be 1-D float, got {r.shape} {r.dtype}")
        if r.shape[0] > MAX_SCAN_BEAMS:
            raise ValueError(f"{r.shape[0]} beams (at most {MAX_SCAN_BEAMS})")
        return self


class CameraIntrinsics(Model):
    """Pinhole intrinsics in pixels of the transmitted image."""

    width_px: int = Field(gt=0, le=MAX_ARRAY_DIM)
    height_px: int = Field(gt=0, le=MAX_ARRAY_DIM)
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

    schema_version: Literal[2] = 2
    header: Header
    pose: Pose2D
    rgb: bytes
    rgb_encoding: Literal["png", "jpeg"] = "png"
    depth_m: NDArray
    intrinsics: CameraIntrinsics
    camera_height_m: float = 0.9

    @model_validator(mode="after")
    def _check_image(self) -> CameraFrame:
        if len(self.rgb) > MAX_IMAGE_BYTES:
            raise ValueError(f"{len(self.rgb)} image bytes (at most {MAX_IMAGE_BYTES})")
        d = self.depth_m
        if d.dtype not in ("float32", "float64") or len(d.shape) not in (1, 2):
            raise ValueError(f"depth_m must be (H, W) or (W,) float, got {d.shape} {d.dtype}")
        if d.size > MAX_IMAGE_PIXELS:
            raise ValueError(f"{d.size} depth pixels (at most {MAX_IMAGE_PIXELS})")
        i = self.intrinsics
        if i.width_px * i.height_px > MAX_IMAGE_PIXELS:
            raise ValueError(f"{i.width_px} x {i.height_px} pixels (at most {MAX_IMAGE_PIXELS})")
        return self


class GridInfo(Model):
    """Geometry of an occupancy grid: cell (row, col) covers
    x in [origin_x_m + col*res, +res), y in [origin_y_m + row*res, +res)."""

    resolution_m: float = Field(gt=0)
    origin_x_m: float
    origin_y_m: float
    rows: int = Field(ge=0)
    cols: int = Field(ge=0)

    @model_validator(mode="after")
    def _check_cells(self) -> GridInfo:
        if self.rows * self.cols > MAX_GRID_CELLS:
            raise ValueError(f"{self.rows} x {self.cols} cells (at most {MAX_GRID_CELLS})")
        return self


class GridSnapshot(Message):
    """A whole occupancy grid, ``map/grid``. ``cells`` is int8: -1 unknown, 0 free, 100
    occupied (row-major, shape (rows, cols))."""

    schema_version: Literal[2] = 2
    kind: Literal["snapshot"] = "snapshot"
    header: Header
    info: GridInfo
    cells: NDArray

    @model_validator(mode="after")
    def _check_shape(self) -> GridSnapshot:
        if self.cells.dtype != "int8" or self.cells.shape != (self.info.rows, self.info.cols):
            raise ValueError(
                f"cells {self.cells.shape} {self.cells.dtype} for a "
                f"{self.info.rows} x {self.info.cols} int8 grid"
            )
        return self


class GridTile(Model):
    """A changed rectangle of the grid starting at (row0, col0)."""

    row0: int = Field(ge=0)
    col0: int = Field(ge=0)
    cells: NDArray


class GridDelta(Message):
    """The tiles that changed since the message with ``base_seq``, ``map/grid``."""

    schema_version: Literal[2] = 2
    kind: Literal["delta"] = "delta"
    header: Header
    info: GridInfo
    base_seq: int = Field(ge=0)
    tiles: tuple[GridTile, ...]

    @model_validator(mode="after")
    def _check_tiles(self) -> GridDelta:
        for t in self.tiles:
            c = t.cells
            if c.dtype != "int8" or len(c.shape) != 2:
                raise ValueError(f"tile cells {c.shape} {c.dtype}: want 2-D int8")
            if t.row0 + c.shape[0] > self.info.rows or t.col0 + c.shape[1] > self.info.cols:
                raise ValueError(f"tile at ({t.row0}, {t.col0}) {c.shape} outside the grid")
        return self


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

    schema_version: Literal[2] = 2
    header: Header
    frontiers: tuple[Frontier, ...]
    known_free_m2: float = 0.0
    known_m2: float = 0.0


class ObjectNode(Message):
    """An object prototype o = (λ, x, c, n, h) (paper eq. 4)."""

    schema_version: Literal[5] = 5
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
    #: Footprints [m] of the other places this prototype's detections came from (eq. 4
    #: merges detections up to 2.5 m apart: another instance, or a misplaced detection;
    #: ``common/scene/fusion.py`` ``other_footprints``). The planner keeps a forbidden
    #: category's range from them too; nothing else uses them.
    other_footprints_xy_m: tuple[tuple[tuple[float, float], ...], ...] = ()
    #: The footprint grown behind the faces seen by what the category's typical size
    #: leaves unseen [m] (``common/scene/sizes.py``); empty when not estimated. The
    #: planner keeps a forbidden category's range from it; nothing else uses it.
    behind_xy_m: tuple[tuple[float, float], ...] = ()
    #: Beyond the paper: the belief that the object is really there
    #: (``common/scene/existence.py``); 1 when perception keeps no belief.
    existence: float = Field(default=1.0, ge=0.0, le=1.0)
    #: Retired: the belief fell below the floor (kept to show what was doubted).
    retired: bool = False
    #: Where the camera stood [m] for some of the views its footprint is made of (at most
    #: ``fusion.MAX_SEEN_FROM``, spread apart): the sides it was seen from
    #: (``common/grid/approach.py``); empty when unknown.
    seen_from_xy_m: tuple[tuple[float, float], ...] = ()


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

    schema_version: Literal[6] = 6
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

    @model_validator(mode="after")
    def _check_size(self) -> MissionSpec:
        # Checked here rather than in the schema: a mission that fits keeps its v1 form.
        texts = (self.name, self.description, self.formula, *self.atoms)
        if any(len(t) > MAX_FORMULA_CHARS for t in texts):
            raise ValueError(f"a mission text longer than {MAX_FORMULA_CHARS} characters")
        if len(self.atoms) > MAX_MISSION_ATOMS:
            raise ValueError(f"{len(self.atoms)} atoms (at most {MAX_MISSION_ATOMS})")
        return self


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

    schema_version: Literal[4] = 4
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

    schema_version: Literal[4] = 4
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

    schema_version: Literal[5] = 5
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

    schema_version: Literal[3] = 3
    header: Header
    goal_id: int
    goal: Pose2D
    path_xy_m: NDArray
    dwell_s: float = Field(default=0.0, ge=0.0)
    stop: bool = False
    turn_rad: float = Field(default=0.0, ge=-4 * math.pi, le=4 * math.pi)

    @model_validator(mode="after")
    def _check_path(self) -> NavGoal:
        p = self.path_xy_m
        if p.dtype not in ("float32", "float64") or len(p.shape) != 2 or p.shape[1] != 2:
            raise ValueError(f"path_xy_m must be (N, 2) float, got {p.shape} {p.dtype}")
        if p.shape[0] > MAX_PATH_POINTS:
            raise ValueError(f"{p.shape[0]} path points (at most {MAX_PATH_POINTS})")
        if not np.isfinite(p.to_array()).all():
            raise ValueError("path_xy_m holds NaN or infinity")
        return self


class ClockTick(Message):
    """Lockstep tick t (ARCHITECTURE.md §4), ``sim/clock``. Doubles as the simulator's
    watermark: ``published`` holds, per topic, the sequence number of the last message the
    simulator published for this tick (-1: none yet); ``since`` the same before this tick,
    so that a participant joining mid-episode takes exactly this tick's messages."""

    schema_version: Literal[3] = 3
    header: Header
    tick: int = Field(ge=0)
    dt_s: float = Field(gt=0)
    published: dict[str, int] = Field(default_factory=dict)
    since: dict[str, int] = Field(default_factory=dict)
    final: bool = False


class Watermark(Message):
    """A service finished tick t, ``<service>/watermark``: ``published`` holds, per topic,
    the sequence number of the last message it has published up to this tick (-1: none);
    ``since`` the same before this tick (what a consumer joining at this tick takes)."""

    schema_version: Literal[3] = 3
    header: Header
    service: str
    tick: int = Field(ge=0)
    published: dict[str, int] = Field(default_factory=dict)
    since: dict[str, int] = Field(default_factory=dict)


HealthStatus = Literal["starting", "ok", "degraded", "failed", "stopped"]


class Health(Message):
    """A service's health and counters, ``<service>/health``."""

    schema_version: Literal[2] = 2
    header: Header
    service: str
    status: HealthStatus
    detail: str = ""
    counters: dict[str, int] = Field(default_factory=dict)


EpisodeOutcome = Literal["accepted", "violated", "infeasible", "timeout", "aborted"]

#: The exit code of an episode's outcome (``coexplore up``, and the sim_bridge process,
#: so that ``docker compose up --exit-code-from sim_bridge`` reports it): 0 mission
#: accomplished, 1 violated / infeasible / timeout, 3 the run broke.
OUTCOME_EXIT_CODES: dict[str, int] = {
    "accepted": 0,
    "violated": 1,
    "infeasible": 1,
    "timeout": 1,
    "aborted": 3,
}


class EpisodeSummary(Message):
    """The end of an episode, ``sim/episode``: what ``coexplore up`` prints.

    ``trajectory_sha256`` digests the true pose (tick, x, y, yaw as little-endian
    int64 + 3 float64) of every tick: equal digests mean identical trajectories."""

    schema_version: Literal[4] = 4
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

    schema_version: Literal[2] = 2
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

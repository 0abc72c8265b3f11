"""Perception: camera keyframes -> VLM -> scene graph (paper §IV-A, §V "Semantic layers").

Each tick: the newest camera frame is a keyframe if the robot moved 0.15 m or turned 10°
since the last one (at most every 0.3 s); a keyframe goes to the VLM and the call is
awaited within the tick (lockstep waits for it, so a run is reproducible whatever the
server's speed); the answer is fused into the scene graph, which is published every tick
on ``scene/graph`` and answered on ``scene/snapshot``. Before the first keyframe the VLM
is asked for the related categories L_rel of each mission category. With
``settings.verified`` (beyond the paper) the graph keeps an existence belief per
prototype and a still robot takes a keyframe every ``still_keyframe_period_s``. A failing VLM
degrades perception (frames dropped and counted, health ``degraded``), never the mission.

**Persistence.** With ``settings.state_dir`` set, the scene graph under construction (the
prototypes, L_rel, the last keyframe) is saved every ``STATE_PERIOD_S`` of sim time
(``common/statefile.py``); a perception service restarted in the same episode resumes from
it and loses at most the keyframes of that period. A saved graph later than the first tick
it sees is another episode's (the clock started again): it is dropped.
"""

from __future__ import annotations

import argparse
import asyncio
import logging
import time
from collections import Counter
from collections.abc import Iterable, Sequence
from typing import get_args

import httpx

from common import codec, keys
from common.bus.service import Input, RequestHandler, TickContext
from common.codec import DecodeError
from common.msgs import (
    CameraFrame,
    Detection2D,
    Header,
    KeyframeDetections,
    PoseStamped,
    SceneGraph,
    SnapshotRequest,
)
from common.scene.cooccurrence import find_annotations, load_room_prior
from common.scene.detections import FrameAnalysis
from common.scene.keyframes import Viewpoint, is_keyframe
from common.scene.labels import ROOM_TYPES
from common.scene.params import BoxMode, ServerKind, VlmParams
from common.scene.scene_graph import SceneGraphBuilder
from common.settings import Settings
from common.statefile import PendingResume, Resumed, StateFile
from services.perception.vlm_client import VlmClient

log = logging.getLogger(__name__)

#: How often [s of sim time] the scene graph under construction is saved for a restart.
STATE_PERIOD_S = 2.0

#: Client counters mirrored into the service's health counters.
_MIRRORED = (
    "frames_sent",
    "frames_dropped",
    "vlm_errors",
    "connection_errors",
    "malformed",
    "repaired",
    "timeouts",
    "retries",
    "breaker_rejected",
    "related_failed",
    "items_dropped",
)


def house_vocabulary(annotations_path: str = "") -> tuple[str, ...]:
    """The canonical categories of the houses (ProcTHOR's object types), if available."""
    try:
        prior = load_room_prior(find_annotations(annotations_path))
    except (FileNotFoundError, OSError, ValueError, KeyError) as exc:
        log.warning("no house vocabulary (%s): labels matched by synonyms only", exc)
        return ()
    return prior.categories


class PerceptionService:
    """The perception service (see the module docstring)."""

    name = "perception"
    period_ticks = 1

    def __init__(
        self,
        settings: Settings,
        mission_categories: Sequence[str],
        vlm_client: VlmClient,
        vocabulary: Iterable[str] | None = None,
    ) -> None:
        self.settings = settings
        self.robot = settings.robot_id
        self.mission_categories = tuple(
            dict.fromkeys(c.strip().lower() for c in mission_categories)
        )
        self.client = vlm_client
        if settings.clock.mode == "lockstep":
            # the breaker's clock: simulation time keeps a run with a failing server
            # reproducible
            self.client.clock = lambda: self._stamp_s
        words = (
            house_vocabulary(settings.perception.vocabulary_path)
            if vocabulary is None
            else tuple(vocabulary)
        )
        #: Beyond the paper: the existence belief of each prototype (``settings.verified``).
        self.verification = settings.verification if settings.verified else None
        self.builder = SceneGraphBuilder(
            settings.perception,
            [*words, *self.mission_categories, *ROOM_TYPES],
            self.verification,
        )
        self.inputs: Sequence[Input] = (
            Input(keys.camera(self.robot), CameraFrame, producer="sim_bridge", keep_last=1),
            Input(keys.pose(self.robot), PoseStamped, producer="sim_bridge", keep_last=1),
        )
        self.counters: Counter[str] = Counter()
        self._stamp_s = 0.0
        self._tick = -1
        self._last_keyframe: Viewpoint | None = None
        self._related_tries: Counter[str] = Counter()
        self._snapshot_seq = 0
        self.last_pose: PoseStamped | None = None
        self.state_file = (
            StateFile(settings.state_dir, self.name, self.robot, settings.episode_id)
            if settings.state_dir
            else None
        )
        #: Sim time [s] of the last save (None: not saved yet).
        self._saved_s: float | None = None
        self._pending = PendingResume(self._load_memory(), "scene graph")

    # -- persistence ---------------------------------------------------------------------
    def _load_memory(self) -> Resumed | None:
        resumed = self.state_file.load() if self.state_file is not None else None
        if resumed is None:
            return None
        memory = resumed.state
        if not isinstance(memory, dict) or not isinstance(memory.get("builder"), SceneGraphBuilder):
            log.warning("%s is not a scene graph's state; starting afresh", self.state_file)
            return None
        return resumed

    def _resume(self, stamp_s: float) -> None:
        """At the first tick: take the saved graph if it is of this episode's past."""
        saved_s = self._pending.stamp_s
        memory = self._pending.take(stamp_s)
        if memory is None:
            return
        self.builder = memory["builder"]
        tries, last, counters = (
            memory.get(k) for k in ("related_tries", "last_keyframe", "counters")
        )
        self._related_tries = Counter(tries if isinstance(tries, dict) else {})
        self._last_keyframe = last if isinstance(last, Viewpoint) else None
        self.counters.update(counters if isinstance(counters, dict) else {})
        self._saved_s = saved_s
        log.info(
            "resumed the scene graph of %.1f s (%d prototypes)",
            saved_s,
            len(self.builder.to_message(Header(robot_id=self.robot, stamp_s=0, seq=0)).objects),
        )

    def _save(self, stamp_s: float) -> None:
        if self.state_file is None:
            return
        if self._saved_s is not None and stamp_s - self._saved_s < STATE_PERIOD_S - 1e-9:
            return
        memory = {
            "builder": self.builder,
            "related_tries": dict(self._related_tries),
            "last_keyframe": self._last_keyframe,
            "counters": dict(self.counters),
        }
        self.state_file.save(memory, stamp_s)
        self._saved_s = stamp_s

    # -- Service protocol ----------------------------------------------------------------
    def queryables(self) -> dict[str, RequestHandler]:
        return {keys.scene_snapshot(self.robot): self._snapshot}

    async def aclose(self) -> None:
        """Release the VLM client's connections (the runtime calls it on the way out)."""
        await self.client.aclose()

    def health_detail(self) -> tuple[str, str]:
        status, detail = self.client.health()
        missing = [c for c in self.mission_categories if c not in self.builder.related]
        gave_up = [
            c
            for c in missing
            if self._related_tries[c] >= self.settings.perception.related_attempts
        ]
        if gave_up:
            extra = "no L_rel for " + ", ".join(gave_up)
            return "degraded", f"{detail}; {extra}" if detail else extra
        return status, detail

    async def on_tick(self, ctx: TickContext) -> None:
        if self._pending.saved is not None:
            self._resume(ctx.stamp_s)
        self._stamp_s = ctx.stamp_s
        self._tick = ctx.tick
        pose = ctx.latest(keys.pose(self.robot))
        if isinstance(pose, PoseStamped):
            self.last_pose = pose
        frame = ctx.latest(keys.camera(self.robot))
        keyframe = isinstance(frame, CameraFrame) and (
            is_keyframe(self._last_keyframe, self._viewpoint(frame), self.settings.perception)
            or self._still_keyframe(frame)
        )
        analysis: FrameAnalysis | None = None
        try:
            # One deadline for every question of the tick (frame_deadline_s, below the
            # lockstep watermark timeout): a hanging VLM answering the L_rel question
            # and then the keyframe's one after the other must not stall the clock.
            async with asyncio.timeout(self.settings.vlm.frame_deadline_s):
                if self._last_keyframe is None or keyframe:
                    await self._ask_related()
                if keyframe and isinstance(frame, CameraFrame):
                    analysis = await self._handle_keyframe(frame)
        except TimeoutError:
            self.counters["vlm_tick_deadline"] += 1
            log.warning("the VLM questions of tick %d ran out of time", ctx.tick)
        if analysis is not None and isinstance(frame, CameraFrame):
            key = keys.detections(self.robot)
            ctx.publish(key, detections_message(ctx.header(key), frame, analysis))
        self._mirror_counters(ctx)
        key = keys.scene_graph(self.robot)
        ctx.publish(key, self.builder.to_message(ctx.header(key)))
        self._save(ctx.stamp_s)

    # -- steps ---------------------------------------------------------------------------
    @staticmethod
    def _viewpoint(frame: CameraFrame) -> Viewpoint:
        return Viewpoint(frame.pose.x_m, frame.pose.y_m, frame.pose.yaw_rad, frame.header.stamp_s)

    def _still_keyframe(self, frame: CameraFrame) -> bool:
        """With the existence belief, a robot standing still (dwelling at a target) takes a
        keyframe every ``still_keyframe_period_s``: the target is looked at again."""
        v, last = self.verification, self._last_keyframe
        if v is None or v.still_keyframe_period_s <= 0 or last is None:
            return False
        return frame.header.stamp_s - last.stamp_s >= v.still_keyframe_period_s - 1e-9

    async def _ask_related(self) -> None:
        limit = self.settings.perception.related_attempts
        pending = [
            c
            for c in self.mission_categories
            if c not in self.builder.related and self._related_tries[c] < limit
        ]
        if not pending:
            return
        for category in pending:
            self._related_tries[category] += 1
        answers = await asyncio.gather(*(self.client.related_categories(c) for c in pending))
        for category, related in zip(pending, answers, strict=True):
            if related is not None:
                self.builder.set_related(category, related)
            elif self._related_tries[category] >= limit:
                log.warning("no related categories for %r after %d tries", category, limit)

    async def _handle_keyframe(self, frame: CameraFrame) -> FrameAnalysis | None:
        k = frame.intrinsics
        media_type = "image/png" if frame.rgb_encoding == "png" else "image/jpeg"
        analysis = await self.client.analyze_frame(frame.rgb, k.width_px, k.height_px, media_type)
        if analysis is None:
            self.counters["keyframes_failed"] += 1
            return None
        self._last_keyframe = self._viewpoint(frame)
        self.counters["keyframes"] += 1
        outcome = self.builder.add_keyframe(
            frame.pose, analysis, frame.depth_m.to_array(), k, frame.camera_height_m
        )
        self.counters["detections_fused"] += outcome.fused
        if self.verification is not None:
            self.counters["prototype_misses"] += outcome.missed
            self.counters["prototypes_retired"] += outcome.retired
        self.counters["detections_low_confidence"] += outcome.low_confidence
        self.counters["detections_no_depth"] += outcome.no_depth
        return analysis

    def _mirror_counters(self, ctx: TickContext) -> None:
        for name in _MIRRORED:
            ctx.counters[name] = self.client.counters[name]
        for name, value in self.client.breaker.outage_counters(self.client.clock()).items():
            ctx.counters[name] = value  # set, not added: ctx.counters is a Counter
        for name, value in self.counters.items():
            ctx.counters[name] = value

    def snapshot(self) -> SceneGraph:
        """The scene graph now (the ``scene/snapshot`` answer)."""
        header = Header(
            robot_id=self.robot, stamp_s=self._stamp_s, seq=self._snapshot_seq, tick=self._tick
        )
        self._snapshot_seq += 1
        return self.builder.to_message(header)

    async def _snapshot(self, payload: bytes) -> bytes:
        try:
            codec.decode(payload, SnapshotRequest)
        except DecodeError as exc:
            log.info("scene snapshot request not understood (%s): answering anyway", exc)
        return codec.encode(self.snapshot())


def detections_message(
    header: Header, frame: CameraFrame, analysis: FrameAnalysis
) -> KeyframeDetections:
    """The VLM's boxes on ``frame`` as a wire message (confidences clamped to [0, 1])."""
    boxes = tuple(
        Detection2D(
            label=d.label,
            x0_px=d.box_px[0],
            y0_px=d.box_px[1],
            x1_px=d.box_px[2],
            y1_px=d.box_px[3],
            confidence=min(1.0, max(0.0, d.confidence)),
        )
        for d in analysis.detections
    )
    return KeyframeDetections(
        header=header,
        frame_seq=frame.header.seq,
        frame_stamp_s=frame.header.stamp_s,
        room_type=analysis.room_type,
        detections=boxes,
    )


# -- process entry (the lead's __main__ calls these) ------------------------------------------
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of the perception process."""
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--mission", help="mission file: its atoms' objects are the categories")
    group.add_argument("--categories", help="comma-separated mission categories (fridge,bed)")
    parser.add_argument("--placeholders", help="a family file's categories: a=fridge,b=bed")
    parser.add_argument("--vlm-url", help="OpenAI-compatible base URL, up to /v1")
    parser.add_argument("--vlm-model", help="model name to request")
    add_model_arguments(parser)


def add_model_arguments(parser: argparse.ArgumentParser) -> None:
    """``--box-mode`` and ``--server`` (also used by ``coexplore vlm probe``)."""
    parser.add_argument(
        "--box-mode",
        choices=get_args(BoxMode),
        help="box convention of the model (Qwen2.5-VL pixels, Qwen3-VL 0-1000; "
        "default from settings)",
    )
    parser.add_argument(
        "--server",
        choices=get_args(ServerKind),
        help="structured-output dialect of the server (default from settings)",
    )


def mission_categories(args: argparse.Namespace) -> tuple[str, ...]:
    """The object categories of ``--mission`` (placeholders must be filled) or ``--categories``."""
    path = getattr(args, "mission", None)
    if path:
        from common.ltlf.mission_file import load_mission, parse_placeholders

        filled = getattr(args, "placeholders", None)
        spec = load_mission(path, parse_placeholders(filled) if filled else None)
        return tuple(dict.fromkeys(atom.object for atom in spec.atoms.values()))
    text = getattr(args, "categories", None) or ""
    return tuple(dict.fromkeys(c.strip() for c in text.split(",") if c.strip()))


def vlm_params(settings: Settings, args: argparse.Namespace) -> VlmParams:
    """``settings.vlm`` with the command-line overrides."""
    overrides = {
        "url": getattr(args, "vlm_url", None),
        "model": getattr(args, "vlm_model", None),
        "box_mode": getattr(args, "box_mode", None),
        "server": getattr(args, "server", None),
    }
    base = settings.vlm.model_dump()
    base.update({k: v for k, v in overrides.items() if v is not None})
    return VlmParams.model_validate(base)


def build(
    settings: Settings,
    args: argparse.Namespace,
    *,
    transport: httpx.AsyncBaseTransport | None = None,
    vocabulary: Iterable[str] | None = None,
) -> PerceptionService:
    """The perception service for ``python -m services.perception``. ``transport``
    replaces the network under the HTTP client (an in-process server: the requests and
    answers are the same bytes); ``vocabulary`` the house vocabulary read from the
    annotations."""
    # one INFO line per request from httpx would drown the service's own log
    logging.getLogger("httpx").setLevel(logging.WARNING)
    client = VlmClient(vlm_params(settings, args), clock=time.monotonic, transport=transport)
    return PerceptionService(settings, mission_categories(args), client, vocabulary)

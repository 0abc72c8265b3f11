"""sim_bridge: the simulated robot and its house on the bus, and the lockstep clock master.

Each tick it applies the newest navigation goal (the planner's output of the previous
tick), advances the base by one tick, and publishes the pose, a lidar scan, and every
``CameraParams.period_s`` a camera frame. It ends the episode when the mission state is
final (accepted / violated / infeasible) or the simulated time runs out, and publishes
the :class:`common.msgs.EpisodeSummary` (outcome, sim time, distance, coverage).
"""

from __future__ import annotations

import argparse
import asyncio
import hashlib
import logging
import struct
import time
from collections.abc import Sequence

import numpy as np

from common import keys
from common.bus.service import Input, RequestHandler, TickContext
from common.bus.zenoh_bus import open_bus
from common.ltlf.parser import LtlfSyntaxError, parse
from common.msgs import (
    OUTCOME_EXIT_CODES,
    CameraFrame,
    DfaMsg,
    EpisodeOutcome,
    EpisodeSummary,
    LaserScan,
    MissionState,
    NavGoal,
    NDArray,
    PoseStamped,
    SceneGraph,
)
from common.settings import Settings
from common.world.house import House
from common.world.judge import EstimatedObject, JudgeParams, TrueObject, causes, judge
from common.world.load import episode_house
from services.sim_bridge.base import BaseGoal
from services.sim_bridge.recording import is_sensor_key, replay
from services.sim_bridge.simulator import Simulator, goal_from_msg

log = logging.getLogger(__name__)

_FINAL_STATUSES: dict[str, EpisodeOutcome] = {
    "accepted": "accepted",
    "violated": "violated",
    "infeasible": "infeasible",
}


class SimBridgeService:
    """The clock master of a simulated episode (see :mod:`common.bus.runtime`)."""

    name = "sim_bridge"
    period_ticks = 1

    def __init__(self, settings: Settings, house: House, mission_name: str = "") -> None:
        self.settings = settings
        self.robot = settings.robot_id
        self.sim = Simulator(house, settings.world, settings.seed)
        self.mission_name = mission_name
        dt_s = settings.clock.dt_s
        self.camera_every = max(1, round(settings.world.camera.period_s / dt_s))
        self.inputs: Sequence[Input] = (
            Input(keys.nav_goal(self.robot), NavGoal, producer="planner", lag=1),
            Input(keys.mission_state(self.robot), MissionState, producer="mission", lag=1),
            # For the ground-truth judge at the end (never for the simulation itself).
            Input(keys.mission_dfa(self.robot), DfaMsg, producer="mission", lag=1, keep_last=1),
            Input(
                keys.scene_graph(self.robot),
                SceneGraph,
                producer="perception",
                lag=1,
                keep_last=1,
            ),
        )
        self._true_xy: list[tuple[float, float]] = []
        self._dfa: DfaMsg | None = None
        self._scene: SceneGraph | None = None
        self._state: MissionState | None = None
        self._goal: BaseGoal | None = None
        self._wall_start = time.monotonic()
        self.outcome: EpisodeOutcome | None = None
        self._trajectory = hashlib.sha256()

    def queryables(self) -> dict[str, RequestHandler]:
        return {}

    def exit_code(self) -> int:
        """The process's exit code: the episode's outcome (3 when none was reached)."""
        return OUTCOME_EXIT_CODES.get(self.outcome or "aborted", 3)

    def health_detail(self) -> tuple[str, str]:
        if self.sim.collisions:
            return ("degraded", f"{self.sim.collisions} collisions")
        return ("ok", "")

    async def on_tick(self, ctx: TickContext) -> None:
        goals = ctx.inbox.get(keys.nav_goal(self.robot), [])
        if goals:
            latest = goals[-1]
            assert isinstance(latest, NavGoal)
            self._goal = goal_from_msg(latest)
        if ctx.tick == 0:
            self._wall_start = time.monotonic()
        else:
            self.sim.step(ctx.dt_s, self._goal)
        pose = self.sim.reported_pose()
        true_pose = self.sim.pose
        self._trajectory.update(
            struct.pack("<qddd", ctx.tick, true_pose.x_m, true_pose.y_m, true_pose.yaw_rad)
        )
        self._true_xy.append((true_pose.x_m, true_pose.y_m))
        v, w = self.sim.velocity
        key = keys.pose(self.robot)
        ctx.publish(
            key,
            PoseStamped(
                header=ctx.header(key),
                pose=pose,
                linear_mps=v,
                angular_radps=w,
                distance_m=self.sim.distance_m,
                collided=self.sim.collided,
            ),
        )
        angle_min, increment, range_max, ranges = self.sim.scan()
        key = keys.scan(self.robot)
        ctx.publish(
            key,
            LaserScan(
                header=ctx.header(key),
                pose=pose,
                angle_min_rad=angle_min,
                angle_increment_rad=increment,
                range_max_m=range_max,
                ranges_m=NDArray.from_array(ranges),
            ),
        )
        if ctx.tick % self.camera_every == 0:
            png, depth, intrinsics = self.sim.camera()
            key = keys.camera(self.robot)
            ctx.publish(
                key,
                CameraFrame(
                    header=ctx.header(key),
                    pose=pose,
                    rgb=png,
                    depth_m=NDArray.from_array(depth),
                    intrinsics=intrinsics,
                    camera_height_m=self.settings.world.camera.height_m,
                ),
            )
        self._check_end(ctx)

    def _check_end(self, ctx: TickContext) -> None:
        dfa = ctx.latest(keys.mission_dfa(self.robot))
        if isinstance(dfa, DfaMsg):
            self._dfa = dfa
        scene = ctx.latest(keys.scene_graph(self.robot))
        if isinstance(scene, SceneGraph):
            self._scene = scene
        for state in ctx.inbox.get(keys.mission_state(self.robot), []):
            assert isinstance(state, MissionState)
            self.mission_name = state.mission_name
            self._state = state
            if state.status in _FINAL_STATUSES and self.outcome is None:
                self.outcome = _FINAL_STATUSES[state.status]
        if self.outcome is None and ctx.stamp_s >= self.settings.clock.max_sim_time_s:
            self.outcome = "timeout"
        if self.outcome is None:
            return
        ctx.final = True
        key = keys.episode(self.robot)
        summary = EpisodeSummary(
            header=ctx.header(key),
            outcome=self.outcome,
            sim_time_s=ctx.stamp_s,
            wall_time_s=time.monotonic() - self._wall_start,
            distance_m=self.sim.distance_m,
            coverage=min(1.0, self.sim.observed_free_fraction()),
            collisions=self.sim.collisions,
            mission_name=self.mission_name,
            trajectory_sha256=self._trajectory.hexdigest(),
        )
        judged = self._judged(summary, ctx.dt_s)
        # What a container's log shows (no launcher prints a summary there).
        log.info(
            "episode %s at %.1f s sim time (mission %r, trajectory %s): %s",
            judged.outcome.upper(),
            judged.sim_time_s,
            judged.mission_name,
            judged.trajectory_sha256,
            judged.end_reason or "-",
        )
        ctx.publish(key, judged)

    def _judged(self, summary: EpisodeSummary, dt_s: float) -> EpisodeSummary:
        """The summary with the ground truth's verdict (:mod:`common.world.judge`)."""
        robot_reason = self._state.reason if self._state is not None else ""
        if summary.outcome == "timeout":
            robot_reason = f"the simulated time ran out ({summary.sim_time_s:.0f} s)"
        dfa = self._dfa
        if dfa is None or not dfa.formula:
            return summary.model_copy(update={"end_reason": robot_reason})
        try:
            formula = parse(dfa.formula)
        except LtlfSyntaxError:
            return summary.model_copy(update={"end_reason": robot_reason})
        params = JudgeParams(r_visit_m=self.settings.mission.r_visit_m)
        house = self.sim.house
        objects = [TrueObject(o.category, o.footprint, house.sight_point(o)) for o in house.objects]
        estimated = [
            EstimatedObject(o.category, o.x_m, o.y_m)
            for o in (self._scene.objects if self._scene is not None else ())
        ]
        believed = self._state.history if self._state is not None else ()
        j = judge(
            formula,
            dfa.atom_specs,
            objects,
            np.asarray(self._true_xy, dtype=np.float64),
            dt_s,
            believed=believed,
            estimated=estimated,
            params=params,
            walls=house.wall_cells(),
        )
        found = causes(summary.outcome, j, params)
        tts = None
        if j.satisfied_tick is not None and j.satisfied:
            tts = (j.satisfied_tick - (j.first_motion_tick or 0)) * dt_s
        truth = "satisfied" if j.satisfied else "not satisfied"
        if j.satisfied and j.satisfied_tick is not None:
            truth += f" at {j.satisfied_tick * dt_s:.1f} s"
        details = []
        if j.undetected:
            details.append("never detected: " + ", ".join(j.undetected))
        if j.uncredited:
            t = j.uncredited[0]
            details.append(
                f"believed {'+'.join(t.true_atoms) or 'step'} at {t.stamp_s:.1f} s "
                "without the true object"
            )
        if j.violated:
            details.append("entered a forbidden object's range")
        if "stuck" in found and j.stuck_since_tick is not None:
            details.append(f"no progress since {j.stuck_since_tick * dt_s:.1f} s")
        reason = robot_reason or summary.outcome
        reason += f"; ground truth: {truth}"
        if details:
            reason += " (" + "; ".join(details) + ")"
        return summary.model_copy(
            update={
                "end_reason": reason,
                "gt_satisfied": j.satisfied,
                "causes": found,
                "tts_s": tts,
                "stuck_s": j.stuck_s,
                "undetected": j.undetected,
                "formula": dfa.formula,
            }
        )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--house",
        default="two_room",
        help="two_room, generated (seeded by COEXPLORE_SEED) or a ProcTHOR house JSON",
    )
    parser.add_argument(
        "--replay",
        metavar="FILE",
        default=None,
        help="instead of simulating, play the sensor messages and clock ticks of a "
        "recording (coexplore record) open loop",
    )
    parser.add_argument(
        "--rate", type=float, default=1.0, help="replay speed factor (<= 0: as fast as possible)"
    )


def build(settings: Settings, args: argparse.Namespace) -> SimBridgeService:
    return SimBridgeService(settings, episode_house(args.house, settings.world, settings.seed))


def serves(args: argparse.Namespace) -> bool:
    """Replay runs as a plain publisher (:func:`serve`), not as the lockstep master."""
    return args.replay is not None


def is_replayed(key: str) -> bool:
    """What a replay publishes: the sensors and the clock (so that lockstep consumers run
    on the recorded ticks); never what other services published."""
    return is_sensor_key(key) or key.endswith("/sim/clock")


async def serve(settings: Settings, args: argparse.Namespace, stop: asyncio.Event) -> int:
    """Play ``args.replay`` on the bus (open loop) until it ends or ``stop`` is set."""
    bus = await open_bus(settings.bus)
    try:
        player = asyncio.create_task(replay(args.replay, bus, args.rate, select=is_replayed))
        stopper = asyncio.create_task(stop.wait())
        done, _ = await asyncio.wait({player, stopper}, return_when=asyncio.FIRST_COMPLETED)
        for task in (player, stopper):
            task.cancel()
        if player in done and not player.cancelled():
            log.info("replayed %d messages from %s", player.result(), args.replay)
        return 0
    finally:
        await bus.close()

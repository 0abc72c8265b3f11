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

from common import keys
from common.bus.service import Input, RequestHandler, TickContext
from common.bus.zenoh_bus import open_bus
from common.msgs import (
    CameraFrame,
    EpisodeOutcome,
    EpisodeSummary,
    LaserScan,
    MissionState,
    NavGoal,
    NDArray,
    PoseStamped,
)
from common.settings import Settings
from common.world.house import House
from common.world.load import load_house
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
        )
        self._goal: BaseGoal | None = None
        self._wall_start = time.monotonic()
        self.outcome: EpisodeOutcome | None = None
        self._trajectory = hashlib.sha256()

    def queryables(self) -> dict[str, RequestHandler]:
        return {}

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
        for state in ctx.inbox.get(keys.mission_state(self.robot), []):
            assert isinstance(state, MissionState)
            self.mission_name = state.mission_name
            if state.status in _FINAL_STATUSES and self.outcome is None:
                self.outcome = _FINAL_STATUSES[state.status]
        if self.outcome is None and ctx.stamp_s >= self.settings.clock.max_sim_time_s:
            self.outcome = "timeout"
        if self.outcome is None:
            return
        ctx.final = True
        key = keys.episode(self.robot)
        ctx.publish(
            key,
            EpisodeSummary(
                header=ctx.header(key),
                outcome=self.outcome,
                sim_time_s=ctx.stamp_s,
                wall_time_s=time.monotonic() - self._wall_start,
                distance_m=self.sim.distance_m,
                coverage=min(1.0, self.sim.observed_free_fraction()),
                collisions=self.sim.collisions,
                mission_name=self.mission_name,
                trajectory_sha256=self._trajectory.hexdigest(),
            ),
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
    return SimBridgeService(settings, load_house(args.house, settings.seed))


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

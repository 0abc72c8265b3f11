"""planner: at 2 Hz (paper §V "Planning") turns the map, the scene graph and the mission
state into a plan (``planner/plan``) and the next navigation goal (``nav/goal``).

The shell keeps the latest inputs (the grid rebuilt from snapshots and deltas), hands
them to a strategy (``services/planner/strategies``) and publishes its decision with the
path to the first waypoint. A goal that stays the same keeps its id, so the base keeps
its progress along it.

**Persistence.** With ``settings.state_dir`` set, what the planner remembers beyond its
inputs (the strategy's memory, e.g. used-up frontiers and visited clusters; the
supervisor's; the current goal and its id) is saved after every planning cycle
(``common/statefile.py``). A planner restarted in the same episode resumes from it; its
inputs come again from the bus (a grid snapshot every ``grid.snapshot_period_s``, the
DFA every ``DFA_REPEAT_TICKS``). A saved memory later than the first tick it sees is
another episode's (the clock started again): it is dropped.
"""

from __future__ import annotations

import argparse
import logging
import math
from collections.abc import Callable, Sequence
from functools import partial

import numpy as np

from common import keys
from common.bus.service import Input, RequestHandler, TickContext
from common.grid.occupancy import GridAssembler
from common.grid.trail import Trail
from common.ltlf.dfa import Dfa, dfa_from_msg
from common.msgs import (
    DfaMsg,
    FrontierList,
    GridDelta,
    GridSnapshot,
    MissionState,
    NavGoal,
    NDArray,
    Plan,
    PlanWaypoint,
    Pose2D,
    PoseStamped,
    SceneGraph,
)
from common.settings import Settings
from common.statefile import PendingResume, Resumed, StateFile
from common.world.load import episode_house
from services.planner.geometry import GeometryCache, PlanningGeometry
from services.planner.strategies.base import Circle, Strategy, Waypoint
from services.planner.strategies.coexplore import CoExplore
from services.planner.strategies.frontier_then_target import FrontierThenTarget, narrowed
from services.planner.strategies.fuel import FuelP
from services.planner.strategies.greedy_st import GreedySt
from services.planner.strategies.known_map import KnownMap, Oracle
from services.planner.strategies.percep_ltl import PercepLtl
from services.planner.strategies.verified import CoExploreVerified
from services.planner.strategies.vlfm import VlfmP
from services.planner.supervisor import Supervisor
from services.planner.world_model import MissionView, PlanningInputs

log = logging.getLogger(__name__)

#: The strategies (paper §VI "Baselines"); a factory with ``needs_oracle`` is given the
#: ground-truth house (:class:`Oracle`), and no other is.
STRATEGIES: dict[str, Callable[..., Strategy]] = {
    "frontier_then_target": FrontierThenTarget,
    "coexplore": CoExplore,
    "coexplore_no_hints": partial(CoExplore, hints=False),
    "coexplore_verified": CoExploreVerified,
    "known_map": KnownMap,
    "fuel": FuelP,
    "vlfm": VlfmP,
    "greedy_st": GreedySt,
    "percep_ltl": PercepLtl,
}
#: A new goal within this distance [m] of the current one is the same goal.
SAME_GOAL_M = 0.3
#: Within this distance [m] of a waypoint with a target to face, the robot turns to it.
FACE_RADIUS_M = 0.25


class PlannerService:
    name = "planner"

    def __init__(self, settings: Settings, strategy: Strategy) -> None:
        self.settings = settings
        self.robot = r = settings.robot_id
        self.strategy = strategy
        self.period_ticks = max(1, round(1.0 / (settings.planner.rate_hz * settings.clock.dt_s)))
        self.inputs: Sequence[Input] = (
            # Every pose since the last stage, for the trail (at 10 Hz, 5 per stage).
            Input(keys.pose(r), PoseStamped, producer="sim_bridge", keep_last=16),
            Input(keys.grid(r), (GridSnapshot, GridDelta), producer="mapping"),
            Input(keys.frontiers(r), FrontierList, producer="mapping", keep_last=1),
            Input(keys.scene_graph(r), SceneGraph, producer="perception", keep_last=1),
            Input(keys.mission_dfa(r), DfaMsg, producer="mission", keep_last=1),
            Input(keys.mission_state(r), MissionState, producer="mission", keep_last=1),
        )
        self.grid = GridAssembler()
        self.geometry_cache = GeometryCache()
        self.pose: Pose2D | None = None
        #: Where the robot has been: navigable whatever the map has drawn since.
        self.trail = Trail()
        self.frontiers = np.zeros((0, 2))
        self.scene: SceneGraph | None = None
        self.dfa_msg: DfaMsg | None = None
        self.dfa: Dfa | None = None
        self.state: MissionState | None = None
        self.goal_id = 0
        self.goal_xy: tuple[float, float] | None = None
        self.goal_dwell_s = 0.0
        #: The turn in place [rad] when the current goal is one, else None.
        self.goal_turn_rad: float | None = None
        self.last_detail = ""
        self.supervisor = Supervisor(settings.planner.supervisor)
        #: Turn [rad] of the look-around or recovery under way (0: none).
        self.turning_rad = 0.0
        #: The frontier waypoint the robot is heading for (it looks around on arrival).
        self.frontier_goal: tuple[float, float] | None = None
        #: The goal that turns the robot to face its target (re-sent unchanged while the
        #: waypoint stays the same), and the waypoint it was for.
        self.facing: tuple[tuple[float, float], NavGoal] | None = None
        #: The path of the goal being followed [m] (a recovery blocks the way ahead on it).
        self.path_xy_m: np.ndarray = np.zeros((0, 2))
        self._oracle: Oracle | None = getattr(self.strategy, "oracle", None)
        #: Whether mapping's frontiers have arrived: until then no plan says that
        #: exploration is done (a mapping service that starts late, in real time, must
        #: not make an empty frontier list look like a house explored).
        self.frontiers_seen = False
        self.state_file = (
            StateFile(settings.state_dir, self.name, r, settings.episode_id)
            if settings.state_dir
            else None
        )
        self._pending = PendingResume(self._load_memory(), "planner memory")
        #: The sim time [s] of the memory resumed or held for the first tick (None: none).
        self.resumed_stamp_s = self._pending.stamp_s

    # -- persistence ---------------------------------------------------------------
    #: What is saved: the memory a restarted planner cannot get again from its inputs.
    MEMORY = (
        "strategy",
        "supervisor",
        "goal_id",
        "goal_xy",
        "goal_dwell_s",
        "goal_turn_rad",
        "turning_rad",
        "frontier_goal",
        "facing",
        "path_xy_m",
        "frontiers_seen",
        "trail",
    )

    def _load_memory(self) -> Resumed | None:
        resumed = self.state_file.load() if self.state_file is not None else None
        if resumed is None:
            return None
        memory = resumed.state
        if not isinstance(memory, dict) or type(memory.get("strategy")) is not type(self.strategy):
            log.warning("%s holds another strategy's memory; starting afresh", self.state_file)
            return None
        return resumed

    def _resume(self, stamp_s: float) -> None:
        """At the first tick: take the saved memory if it is of this episode's past."""
        memory = self._pending.take(stamp_s)
        if memory is None:
            self.resumed_stamp_s = None
            return
        for name in self.MEMORY:
            if name in memory:
                setattr(self, name, memory[name])
        self._oracle = getattr(self.strategy, "oracle", None)
        log.info(
            "resumed the planner's memory of %.1f s (goal %d)", self.resumed_stamp_s, self.goal_id
        )

    def _save(self, stamp_s: float) -> None:
        if self.state_file is not None:
            self.state_file.save({name: getattr(self, name) for name in self.MEMORY}, stamp_s)

    def queryables(self) -> dict[str, RequestHandler]:
        return {}

    def health_detail(self) -> tuple[str, str]:
        return ("ok", self.last_detail)

    def _absorb(self, ctx: TickContext) -> None:
        r = self.robot
        if rejected := self.grid.absorb(ctx.inbox.get(keys.grid(r), [])):
            ctx.counters["grid_deltas_rejected"] += rejected
        for pose in ctx.inbox.get(keys.pose(r), []):
            if isinstance(pose, PoseStamped):
                self.pose = pose.pose
                self.trail.add(pose.pose.x_m, pose.pose.y_m)
        frontiers = ctx.latest(keys.frontiers(r))
        if isinstance(frontiers, FrontierList):
            self.frontiers_seen = True
            self.frontiers = np.array(
                [[f.x_m, f.y_m] for f in frontiers.frontiers], dtype=np.float64
            ).reshape(-1, 2)
        scene = ctx.latest(keys.scene_graph(r))
        if isinstance(scene, SceneGraph):
            self.scene = scene
        dfa = ctx.latest(keys.mission_dfa(r))
        if isinstance(dfa, DfaMsg):
            try:
                self.dfa_msg, self.dfa = dfa, dfa_from_msg(dfa)
            except ValueError:
                ctx.counters["malformed_dfa"] += 1
        state = ctx.latest(keys.mission_state(r))
        if isinstance(state, MissionState):
            self.state = state

    def _mission_view(self) -> MissionView | None:
        if self.dfa is None or self.dfa_msg is None:
            return None
        q = self.state.dfa_state if self.state is not None else self.dfa.initial
        return MissionView(self.dfa, q, dict(self.dfa_msg.atom_specs))

    async def on_tick(self, ctx: TickContext) -> None:
        if self._pending.saved is not None:
            self._resume(ctx.stamp_s)
        await self._plan(ctx)
        self._save(ctx.stamp_s)

    async def _plan(self, ctx: TickContext) -> None:
        self._absorb(ctx)
        cells = self.grid.cells
        if self.pose is None or cells is None or self.grid.info is None:
            return
        if self.state is not None and self.state.status != "running":
            self._publish_goal(ctx, None, stop=True)
            return
        now = ctx.stamp_s
        sup = self.supervisor
        mission = self._mission_view()
        if sup.looking_around(self.pose.yaw_rad, now):
            self._publish_plan(ctx, mission, (), exploration_done=False, note="looking around")
            self._publish_turn(ctx, sup.params.lookaround_rad)
            if not sup.looked_at:
                sup.looked_at.append((self.pose.x_m, self.pose.y_m))
            return
        inputs = PlanningInputs(
            pose=self.pose,
            cells=cells,
            info=self.grid.info,
            frontiers_xy_m=self.frontiers,
            objects=self.scene.objects if self.scene else (),
            rooms=self.scene.rooms if self.scene else (),
            related=dict(self.scene.related) if self.scene else {},
            mission=mission,
        )
        robot_xy = (self.pose.x_m, self.pose.y_m)
        # An oracle strategy knows the house: it plans and navigates on the true map, and
        # it has explored everything it needs only when it has nothing left to do.
        oracle = self._oracle
        known = (oracle.cells, oracle.info) if oracle is not None else (cells, self.grid.info)
        walls = oracle.walls if oracle is not None else None
        traversed = self.trail.mask(self.grid.info) if oracle is None else None
        geometry = PlanningGeometry(
            *known,
            robot_xy,
            self.settings,
            self.geometry_cache,
            walls=walls,
            traversed=traversed,
            walk_up=self.settings.credit_walk_up,
        )
        decision = self.strategy.decide(inputs, geometry, self.settings)
        notes = list(decision.notes)
        exploration_done = (
            not decision.waypoints
            if oracle is not None
            else self.frontiers_seen and not any(w.kind == "frontier" for w in decision.waypoints)
        )
        if sup.gave_up:
            self.last_detail = f"gave up: {sup.gave_up}"
            self._publish_plan(ctx, mission, (), exploration_done=True, note=self.last_detail)
            self._publish_goal(ctx, None, stop=True)
            return
        self._publish_plan(ctx, mission, decision.waypoints, exploration_done)
        if now < sup.recovering_until_s:
            self._publish_turn(ctx, self.turning_rad)
            return
        if sup.look_at_frontier(robot_xy, self.frontier_goal):
            ctx.counters["frontier_looks"] += 1
            self.frontier_goal = None
            self._start_turn(ctx, now, sup.params.frontier_look_rad, slack_s=1.0)
            return
        chosen: tuple[Waypoint, np.ndarray] | None = None
        avoid = (*decision.forbidden, *sup.blocked_discs(now))
        committed = sup.commitment(robot_xy, now)
        if committed is not None:
            chosen = self._committed_waypoint(decision.waypoints, committed, geometry, avoid)
            if chosen is None:
                sup.committed = None  # the waypoint left the plan or cannot be reached
            else:
                ctx.counters["committed_cycles"] += 1
        if chosen is None:
            chosen = self._first_reachable(decision.waypoints, geometry, avoid, now, ctx)
        if chosen is None and decision.forbidden:
            # Every way to every waypoint closed by the forbidden objects' full margin:
            # pass them at the narrow one (still outside r_visit of their estimates).
            narrow = (*narrowed(decision.forbidden), *sup.blocked_discs(now))
            chosen = self._first_reachable(decision.waypoints, geometry, narrow, now)
            if chosen is not None:
                ctx.counters["narrow_margin_paths"] += 1
        goal_xy = (chosen[0].x_m, chosen[0].y_m) if chosen else None
        sup.note_goal(goal_xy, now)
        dwell = chosen[0].dwell_s if chosen else 0.0
        dfa_state = mission.state if mission is not None else None
        if sup.watch(robot_xy, now, dfa_state, goal_xy, dwell):
            ctx.counters["recoveries"] += 1
            notes.append(f"no progress: banned {chosen[0].label if chosen else 'nothing'}")
            if sup.block_ahead(robot_xy, [tuple(p) for p in self.path_xy_m], now) is not None:
                ctx.counters["blocked_spots"] += 1
            self._start_turn(ctx, now, 2 * np.pi, slack_s=2.0)
        elif chosen is not None:
            if not self._face(ctx, chosen[0]):
                self._publish_goal(ctx, chosen[0], path=chosen[1])
            kind = chosen[0].kind
            self.frontier_goal = (chosen[0].x_m, chosen[0].y_m) if kind == "frontier" else None
        else:
            self._publish_goal(ctx, None, stop=True)
        self.last_detail = "; ".join(notes)

    def _first_reachable(
        self,
        waypoints: Sequence[Waypoint],
        geometry: PlanningGeometry,
        avoid: Sequence[Circle],
        now: float,
        ctx: TickContext | None = None,
    ) -> tuple[Waypoint, np.ndarray] | None:
        """The plan's first waypoint not banned by the supervisor that a path outside
        ``avoid`` reaches, with the path; with ``ctx``, banned and unreachable ones are
        counted."""
        for waypoint in waypoints:
            if self.supervisor.is_banned(waypoint.x_m, waypoint.y_m, now):
                if ctx is not None:
                    ctx.counters["banned_waypoints"] += 1
                continue
            path = geometry.path_to(waypoint.x_m, waypoint.y_m, avoid)
            if path is not None:
                return waypoint, path
            if ctx is not None:
                ctx.counters["unreachable_waypoints"] += 1
        return None

    @staticmethod
    def _committed_waypoint(
        waypoints: Sequence[Waypoint],
        goal_xy: tuple[float, float],
        geometry: PlanningGeometry,
        avoid: Sequence[Circle],
    ) -> tuple[Waypoint, np.ndarray] | None:
        """The plan's waypoint at the committed goal (within SAME_GOAL_M) with its path,
        if it is still planned and reachable."""
        for waypoint in waypoints:
            if math.dist((waypoint.x_m, waypoint.y_m), goal_xy) <= SAME_GOAL_M:
                path = geometry.path_to(waypoint.x_m, waypoint.y_m, avoid)
                return None if path is None else (waypoint, path)
        return None

    def _face(self, ctx: TickContext, waypoint: Waypoint) -> bool:
        """At a waypoint with a target to face, turn the camera to it before dwelling:
        with the existence belief's ``belief_values`` (the dwell then verifies the
        target), and for an oracle strategy (it stands at a true object perception has
        not seen yet, so the camera must look at it for the monitor to credit the visit).
        True when the facing goal went out (this cycle's goal)."""
        v = self.settings.verification
        faces = (self.settings.verified and v.belief_values) or self._oracle is not None
        if not faces or waypoint.face_xy_m is None:
            self.facing = None
            return False
        assert self.pose is not None
        spot = (waypoint.x_m, waypoint.y_m)
        if self.facing is not None and math.dist(self.facing[0], spot) <= SAME_GOAL_M:
            key = keys.nav_goal(self.robot)
            ctx.publish(key, self.facing[1].model_copy(update={"header": ctx.header(key)}))
            return True  # the same goal again: the base keeps turning or dwelling
        self.facing = None
        robot = (self.pose.x_m, self.pose.y_m)
        if math.dist(robot, spot) > FACE_RADIUS_M:
            return False
        fx, fy = waypoint.face_xy_m
        bearing = math.atan2(fy - robot[1], fx - robot[0])
        error = (bearing - self.pose.yaw_rad + math.pi) % (2 * math.pi) - math.pi
        if abs(error) <= math.radians(v.face_tolerance_deg):
            return False
        self.goal_id += 1
        self.goal_xy, self.goal_dwell_s, self.goal_turn_rad = spot, waypoint.dwell_s, error
        key = keys.nav_goal(self.robot)
        goal = NavGoal(
            header=ctx.header(key),
            goal_id=self.goal_id,
            goal=Pose2D(x_m=spot[0], y_m=spot[1], yaw_rad=bearing),
            path_xy_m=NDArray.from_array(np.array([spot], dtype=np.float64)),
            dwell_s=waypoint.dwell_s,
            turn_rad=error,
        )
        ctx.publish(key, goal)
        ctx.counters["facing_turns"] += 1
        self.facing = (spot, goal)
        return True

    def _publish_plan(
        self,
        ctx: TickContext,
        mission: MissionView | None,
        waypoints: Sequence[Waypoint],
        exploration_done: bool,
        note: str = "",
    ) -> None:
        key = keys.plan(self.robot)
        ctx.publish(
            key,
            Plan(
                header=ctx.header(key),
                dfa_state=mission.state if mission else -1,
                waypoints=tuple(
                    PlanWaypoint(
                        kind=w.kind,
                        x_m=w.x_m,
                        y_m=w.y_m,
                        value=w.value,
                        cost=w.cost,
                        label=w.label,
                    )
                    for w in waypoints
                ),
                exploration_done=exploration_done,
                note=note,
            ),
        )

    def _start_turn(self, ctx: TickContext, now_s: float, turn_rad: float, slack_s: float) -> None:
        """A turn in place (recovery, look at a frontier) that planning waits for: the
        turn at full angular speed plus ``slack_s`` [s]."""
        self.turning_rad = turn_rad
        w_max = self.settings.world.base.w_max_radps
        self.supervisor.recovering_until_s = now_s + turn_rad / w_max + slack_s
        self._publish_turn(ctx, turn_rad, new=True)

    def _publish_turn(self, ctx: TickContext, turn_rad: float, new: bool = False) -> None:
        """Turn in place at the current spot (look-around, recovery)."""
        assert self.pose is not None
        xy = (self.pose.x_m, self.pose.y_m)
        if new or self.goal_xy is None or self.goal_turn_rad != turn_rad:
            self.goal_id += 1
        self.goal_xy, self.goal_dwell_s, self.goal_turn_rad = xy, 0.0, turn_rad
        self.facing = None
        key = keys.nav_goal(self.robot)
        ctx.publish(
            key,
            NavGoal(
                header=ctx.header(key),
                goal_id=self.goal_id,
                goal=Pose2D(x_m=xy[0], y_m=xy[1], yaw_rad=0.0),
                path_xy_m=NDArray.from_array(np.zeros((0, 2))),
                turn_rad=turn_rad,
            ),
        )

    def _publish_goal(
        self,
        ctx: TickContext,
        waypoint: Waypoint | None,
        path: np.ndarray | None = None,
        stop: bool = False,
    ) -> None:
        if waypoint is None:
            xy = (self.pose.x_m, self.pose.y_m) if self.pose else (0.0, 0.0)
        else:
            xy = (waypoint.x_m, waypoint.y_m)
        if (
            self.goal_xy is None
            or stop
            or self.goal_turn_rad is not None
            or np.hypot(xy[0] - self.goal_xy[0], xy[1] - self.goal_xy[1]) > SAME_GOAL_M
        ):
            self.goal_id += 1
        self.goal_xy = None if stop else xy
        self.goal_dwell_s = waypoint.dwell_s if waypoint is not None else 0.0
        self.goal_turn_rad = None
        self.facing = None
        self.path_xy_m = np.zeros((0, 2)) if path is None else np.asarray(path).reshape(-1, 2)
        key = keys.nav_goal(self.robot)
        ctx.publish(
            key,
            NavGoal(
                header=ctx.header(key),
                goal_id=self.goal_id,
                goal=Pose2D(x_m=xy[0], y_m=xy[1], yaw_rad=0.0),
                path_xy_m=NDArray.from_array(
                    np.zeros((0, 2)) if path is None else np.asarray(path, dtype=np.float64)
                ),
                dwell_s=waypoint.dwell_s if waypoint is not None else 0.0,
                stop=stop,
            ),
        )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--strategy",
        choices=sorted(STRATEGIES),
        default="frontier_then_target",
        help="planning strategy",
    )
    parser.add_argument(
        "--house",
        default="two_room",
        help="the house the simulator runs (read only by a strategy given the ground truth)",
    )


def build(settings: Settings, args: argparse.Namespace) -> PlannerService:
    factory = STRATEGIES[args.strategy]
    if getattr(factory, "needs_oracle", False):
        house = episode_house(getattr(args, "house", "two_room"), settings.world, settings.seed)
        return PlannerService(
            settings, factory(Oracle.from_house(house, settings.mission.r_visit_m))
        )
    return PlannerService(settings, factory())

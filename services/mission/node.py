"""mission: monitors the LTLf mission, publishes its automaton and state.

Paper §IV-B and §V "Mission monitoring": the monitor runs on the robot's belief (the
estimated scene graph); ``mission/dfa`` and ``mission/state`` go out, ``mission/set``
loads another mission at run time.

Each tick the monitor (:mod:`services.mission.monitor`) steps once with the latest pose
and the latest scene graph; ``mission/state`` goes out every tick, ``mission/dfa`` on the
first tick, after every change of mission and every 2 s (for late joiners). With credit
on a walk-up (``settings.credit_walk_up``, beyond the paper) it also rebuilds the map from
``map/grid`` and credits a needed atom only from an object the robot could walk up to on
it (``common/grid/approach.py``).

**Persistence.** With ``settings.mission.state_dir`` set, the mission and the monitor
state are written to ``<state_dir>/mission_<robot>.json`` (atomically) after every tick
that changed them and after ``mission/set``. On start the service resumes from that
file when it was written by a service started with the same mission, so a restarted
process continues where it was, with its history (a mission set at run time included).
If the first tick is earlier than the last one persisted, the clock was restarted: it
is a new episode, and the service starts afresh.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from common import keys
from common.bus.service import Input, RequestHandler, TickContext
from common.codec import DecodeError, decode, encode
from common.grid.approach import walks_up
from common.grid.occupancy import GridAssembler
from common.ltlf.dfa import dfa_to_msg
from common.ltlf.mission_file import effective_atoms, load_mission, parse_placeholders
from common.ltlf.parser import LtlfSyntaxError
from common.msgs import (
    Ack,
    GridDelta,
    GridSnapshot,
    MissionSpec,
    ObjectNode,
    Plan,
    Pose2D,
    PoseStamped,
    SceneGraph,
    SetMissionRequest,
)
from common.settings import Settings
from services.mission.monitor import (
    MissionModel,
    MissionMonitor,
    MonitorState,
    SceneObject,
    WalkUpTest,
)

log = logging.getLogger("coexplore.mission")

DEFAULT_MISSION = Path(__file__).resolve().parents[2] / "missions" / "find_fridge.yaml"
_STATE_FORMAT = 1
#: The automaton is re-sent this often [ticks] besides on every change of mission.
DFA_REPEAT_TICKS = 20


def _same_nodes(a: tuple[ObjectNode, ...], b: tuple[ObjectNode, ...] | None) -> bool:
    """Whether two tuples hold the same node objects (identity: nodes are immutable)."""
    return b is not None and len(a) == len(b) and all(x is y for x, y in zip(a, b, strict=True))


class MissionService:
    """The mission process: a thin shell around :class:`MissionMonitor`."""

    name = "mission"
    period_ticks = 1

    def __init__(self, settings: Settings, spec: MissionSpec) -> None:
        self.settings = settings
        self.robot = r = settings.robot_id
        self.inputs: Sequence[Input] = (
            Input(keys.pose(r), PoseStamped, producer="sim_bridge"),
            Input(keys.scene_graph(r), SceneGraph, producer="perception", keep_last=1),
            # The planner's view of exploration, from the previous tick (it reads ours).
            Input(keys.plan(r), Plan, producer="planner", lag=1, keep_last=1),
        )
        #: The map, for credit on a walk-up only (the paper's monitor measures distance).
        self.grid: GridAssembler | None = None
        if settings.credit_walk_up:
            self.grid = GridAssembler()
            grid = Input(keys.grid(r), (GridSnapshot, GridDelta), producer="mapping")
            self.inputs = (*self.inputs, grid)
        #: Whether frontiers worth exploring remain (None until the planner has said).
        self.frontiers_remain: bool | None = None
        #: Consecutive plans with nothing to do (no frontier, no reachable target).
        self.idle_plans = 0
        self.plan_note = ""
        self.initial_spec = spec
        state_dir = settings.mission.state_dir
        self.state_path = Path(state_dir) / f"mission_{r}.json" if state_dir else None
        self.spec = spec
        self.monitor = self._new_monitor(spec)
        self.resumed = False
        self._resume()
        self.pose: Pose2D | None = None
        self.objects: list[SceneObject] = []
        self._objects_of: tuple[ObjectNode, ...] | None = None
        self._publish_dfa = True
        self._first_tick = True
        self._persisted: dict[str, Any] | None = None

    def _confirm_at(self) -> float | None:
        """Verify before credit (beyond the paper): the belief an object needs."""
        v = self.settings.verification
        return v.confirm_at if self.settings.verified and v.verify_credit else None

    def _new_monitor(self, spec: MissionSpec) -> MissionMonitor:
        return MissionMonitor.from_spec(
            spec, self.settings.mission, self._confirm_at(), self.settings.credit_radius_m
        )

    def scene_objects(self, scene: SceneGraph) -> list[SceneObject]:
        """The objects the monitor sees: all prototypes (the paper), or with the existence
        belief the prototypes not retired, each with its belief."""
        verified = self.settings.verified
        return [
            SceneObject(
                o.category,
                o.x_m,
                o.y_m,
                o.footprint_xy_m,
                o.object_id,
                o.existence if verified else 1.0,
                o.seen_from_xy_m,
            )
            for o in scene.objects
            if not (verified and o.retired)
        ]

    # -- persistence ---------------------------------------------------------------

    def _resume(self) -> None:
        if self.state_path is None or not self.state_path.exists():
            return
        try:
            data = json.loads(self.state_path.read_text(encoding="utf-8"))
            if data.get("format") != _STATE_FORMAT:
                raise ValueError(f"format {data.get('format')!r}")
            initial = MissionSpec.model_validate(data["initial_spec"])
            if initial != self.initial_spec:
                log.info("%s holds another mission; starting afresh", self.state_path)
                return
            spec = MissionSpec.model_validate(data["spec"])
            monitor = MissionMonitor(
                MissionModel.from_spec(
                    spec, self.settings.mission, self._confirm_at(), self.settings.credit_radius_m
                ),
                MonitorState.from_dict(data["monitor"]),
            )
        except (OSError, ValueError, KeyError, TypeError) as exc:
            log.warning("cannot resume from %s (%s); starting afresh", self.state_path, exc)
            return
        self.spec, self.monitor, self.resumed = spec, monitor, True
        log.info(
            "resumed mission %r in state %d (%s) after %d steps",
            spec.name,
            monitor.state.dfa_state,
            monitor.state.status,
            monitor.state.steps,
        )

    def _snapshot(self) -> dict[str, Any]:
        return {
            "format": _STATE_FORMAT,
            "robot_id": self.robot,
            "initial_spec": self.initial_spec.model_dump(mode="json"),
            "spec": self.spec.model_dump(mode="json"),
            "monitor": self.monitor.state.to_dict(),
        }

    def _persist(self) -> None:
        if self.state_path is None:
            return
        snapshot = self._snapshot()
        if snapshot == self._persisted:
            return
        self.state_path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.state_path.with_name(self.state_path.name + ".tmp")
        tmp.write_text(json.dumps(snapshot), encoding="utf-8")
        os.replace(tmp, self.state_path)
        self._persisted = snapshot

    # -- mission/set ---------------------------------------------------------------

    def queryables(self) -> dict[str, RequestHandler]:
        return {keys.mission_set(self.robot): self._handle_set}

    async def _handle_set(self, payload: bytes) -> bytes:
        try:
            request = decode(payload, SetMissionRequest)
        except DecodeError as exc:
            return encode(Ack(ok=False, detail=f"bad request: {exc}"))
        return encode(self.set_mission(request.spec))

    def set_mission(self, spec: MissionSpec) -> Ack:
        """Replace the mission; the monitor restarts from the new automaton's q0."""
        try:
            monitor = self._new_monitor(spec)
        except (LtlfSyntaxError, ValueError) as exc:
            log.warning("mission/set %r rejected: %s", spec.name, exc)
            return Ack(ok=False, detail=f"mission {spec.name!r} rejected: {exc}")
        log.info("mission set: %r -> %r (%s)", self.spec.name, spec.name, spec.formula)
        self.spec, self.monitor = spec, monitor
        self._publish_dfa = True
        self._persist()
        dfa = monitor.model.dfa
        return Ack(ok=True, detail=f"mission {spec.name!r}: {dfa.n_states} states")

    # -- ticks -----------------------------------------------------------------------

    async def on_tick(self, ctx: TickContext) -> None:
        if self._first_tick:
            self._first_tick = False
            last = self.monitor.state.stamp_s
            if self.resumed and last is not None and ctx.stamp_s < last:
                log.info("clock restarted (%.2f s < %.2f s): new episode", ctx.stamp_s, last)
                self.spec = self.initial_spec
                self.monitor = self._new_monitor(self.spec)
                self.resumed = False
        poses = ctx.inbox.get(keys.pose(self.robot), [])
        if poses:
            latest = poses[-1]
            assert isinstance(latest, PoseStamped)
            self.pose = latest.pose
        scene = ctx.latest(keys.scene_graph(self.robot))
        if isinstance(scene, SceneGraph) and not _same_nodes(scene.objects, self._objects_of):
            # The in-memory bus hands on the publisher's message, whose nodes are the same
            # objects while no prototype changed: the list made from them stays valid.
            self.objects = self.scene_objects(scene)
            self._objects_of = scene.objects
        plan = ctx.latest(keys.plan(self.robot))
        if isinstance(plan, Plan):
            self.frontiers_remain = not plan.exploration_done
            idle = plan.exploration_done and not plan.waypoints
            self.idle_plans = self.idle_plans + 1 if idle else 0
            self.plan_note = plan.note
        if self.grid is not None and (
            rejected := self.grid.absorb(ctx.inbox.get(keys.grid(self.robot), []))
        ):
            ctx.counters["grid_deltas_rejected"] += rejected
        if self.pose is not None:
            self.monitor.step(
                self.pose.x_m, self.pose.y_m, self.objects, ctx.dt_s, ctx.stamp_s, self._walk_up()
            )
        if self.frontiers_remain is not None and self.monitor.check_infeasible(
            (o.category for o in self.objects), self.frontiers_remain
        ):
            log.info("mission infeasible: no frontier left and no way to finish it")
        reason = (
            f"the planner {self.plan_note}"
            if self.plan_note.startswith("gave up")
            else "explored everything; the objects it still needs are mapped but cannot be reached"
        )
        if self.idle_plans >= self.settings.mission.stuck_plans and self.monitor.declare_infeasible(
            reason
        ):
            log.info("mission infeasible: explored, and what it needs cannot be reached")
        model = self.monitor.model
        # Again every DFA_REPEAT_TICKS, for services that join late or restart (real time).
        if self._publish_dfa or ctx.tick % DFA_REPEAT_TICKS == 0:
            key = keys.mission_dfa(self.robot)
            atoms = effective_atoms(self.spec, self.settings.mission.tau_visit_s)
            msg = dfa_to_msg(model.dfa, ctx.header(key), self.spec.name, atoms)
            ctx.publish(key, msg.model_copy(update={"formula": self.spec.formula}))
            self._publish_dfa = False
        key = keys.mission_state(self.robot)
        ctx.publish(key, model.to_msg(self.monitor.state, ctx.header(key)))
        self._persist()

    def _walk_up(self) -> WalkUpTest | None:
        """Credit on a walk-up, on the latest map (None: by distance alone, also before
        the first map)."""
        grid = self.grid
        if grid is None or grid.cells is None or grid.info is None:
            return None
        cells, info = grid.cells, grid.info

        def walk_up(x_m: float, y_m: float, obj: SceneObject) -> bool:
            footprint = obj.footprint or ((obj.x_m, obj.y_m),)
            return walks_up(cells, info, (x_m, y_m), footprint, obj.seen_from)

        return walk_up

    def health_detail(self) -> tuple[str, str]:
        s = self.monitor.state
        return ("ok", f"{self.spec.name}: q={s.dfa_state} {s.status} after {s.steps} steps")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--mission",
        default=str(DEFAULT_MISSION),
        help="mission file (YAML, see missions/); default missions/find_fridge.yaml",
    )
    parser.add_argument(
        "--placeholders",
        default="",
        help="values of a mission family's placeholders, e.g. a=fridge,b=bed",
    )


def build(settings: Settings, args: argparse.Namespace) -> MissionService:
    """The service for ``--mission`` (errors: MissionFileError with the file position)."""
    spec = load_mission(args.mission, parse_placeholders(args.placeholders or ""))
    return MissionService(settings, spec)

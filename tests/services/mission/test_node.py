"""MissionService driven tick by tick with hand-built TickContexts."""

from __future__ import annotations

import argparse
from collections import Counter
from pathlib import Path

import pytest

from common import keys
from common.bus.service import TickContext
from common.codec import decode, encode
from common.ltlf.dfa import accepts, dfa_from_msg
from common.ltlf.mission_file import load_mission
from common.ltlf.params import MissionParams
from common.msgs import (
    Ack,
    AtomSpec,
    DfaMsg,
    Header,
    Message,
    MissionSpec,
    MissionState,
    ObjectNode,
    Pose2D,
    PoseStamped,
    SceneGraph,
    SetMissionRequest,
)
from common.settings import Settings
from services.mission.node import MissionService, add_arguments, build

ROBOT = "robot1"
DT = 0.1
MISSIONS = Path(__file__).resolve().parents[3] / "missions"
AVOID = MissionSpec(
    name="avoid",
    formula="F(f & F b) & G !s",
    atoms={
        "f": AtomSpec(object="fridge", dwell_s=0.3),
        "b": AtomSpec(object="bed", dwell_s=0.3),
        "s": AtomSpec(object="sofa"),
    },
)


def scene(stamp: float) -> SceneGraph:
    objs = [("fridge", 0.0, 0.0), ("bed", 6.0, 0.0), ("sofa", 3.0, 3.0)]
    return SceneGraph(
        header=Header(robot_id=ROBOT, stamp_s=stamp, seq=0),
        objects=tuple(
            ObjectNode(object_id=i, category=c, x_m=x, y_m=y, confidence=0.9, times_seen=1)
            for i, (c, x, y) in enumerate(objs)
        ),
        rooms=(),
    )


class Driver:
    """Runs ticks against a service the way the runtime would."""

    def __init__(self, service: MissionService, tick: int = 0) -> None:
        self.service = service
        self.tick = tick
        self.seq: dict[str, int] = {}

    async def run(self, x: float, y: float, with_scene: bool = True) -> list[tuple[str, Message]]:
        self.tick += 1
        stamp = self.tick * DT
        pose = PoseStamped(
            header=Header(robot_id=ROBOT, stamp_s=stamp, seq=self.tick, tick=self.tick),
            pose=Pose2D(x_m=x, y_m=y, yaw_rad=0.0),
        )
        inbox: dict[str, list[Message]] = {keys.pose(ROBOT): [pose]}
        if with_scene:
            inbox[keys.scene_graph(ROBOT)] = [scene(stamp)]
        ctx = TickContext(
            robot_id=ROBOT,
            tick=self.tick,
            stamp_s=stamp,
            dt_s=DT,
            inbox=inbox,
            counters=Counter(),
            _next_seq=self.seq,
        )
        await self.service.on_tick(ctx)
        return ctx.outbox


def states(out: list[tuple[str, Message]]) -> list[MissionState]:
    return [m for k, m in out if k == keys.mission_state(ROBOT) and isinstance(m, MissionState)]


def dfas(out: list[tuple[str, Message]]) -> list[DfaMsg]:
    return [m for k, m in out if k == keys.mission_dfa(ROBOT) and isinstance(m, DfaMsg)]


def settings(tmp_path: Path | None = None) -> Settings:
    state_dir = str(tmp_path) if tmp_path is not None else None
    # The paper's dwell exactly (no margin): these tests pin the atoms' timing.
    return Settings(robot_id=ROBOT, mission=MissionParams(state_dir=state_dir, dwell_margin_s=0.0))


async def test_publishes_dfa_once_and_state_every_tick() -> None:
    svc = MissionService(settings(), AVOID)
    assert svc.name == "mission"
    assert {i.key for i in svc.inputs} == {
        keys.pose(ROBOT),
        keys.scene_graph(ROBOT),
        keys.plan(ROBOT),
    }
    drv = Driver(svc)
    first = await drv.run(0.0, 0.0)
    assert len(dfas(first)) == 1 and len(states(first)) == 1
    dfa_msg = dfas(first)[0]
    assert dfa_msg.atom_specs["s"].dwell_s == 0.0
    assert dfa_msg.atom_specs["f"].dwell_s == 0.3
    dfa = dfa_from_msg(dfa_msg)
    assert accepts(dfa, [{"f"}, {"b"}])
    second = await drv.run(0.0, 0.0)
    assert dfas(second) == [] and len(states(second)) == 1
    assert states(second)[0].header.seq == 1


async def test_runs_the_mission_to_acceptance() -> None:
    drv = Driver(MissionService(settings(), AVOID))
    for _ in range(4):
        out = await drv.run(0.2, 0.0)
    assert states(out)[0].true_atoms == ("f",)
    for _ in range(3):
        out = await drv.run(4.0, 0.0, with_scene=False)  # keeps the latest scene graph
    for _ in range(4):
        out = await drv.run(6.0, 0.5)
    final = states(out)[0]
    assert final.status == "accepted"
    assert [t.true_atoms for t in final.history] == [("f",), ("b",)]


async def test_violation() -> None:
    drv = Driver(MissionService(settings(), AVOID))
    out = await drv.run(3.0, 2.5)
    assert states(out)[0].status == "violated"


async def test_no_pose_no_step() -> None:
    svc = MissionService(settings(), AVOID)
    ctx = TickContext(ROBOT, 1, 0.1, DT, {}, Counter(), {})
    await svc.on_tick(ctx)
    assert states(ctx.outbox)[0].status == "running"
    assert svc.monitor.state.steps == 0


async def test_mission_set_queryable() -> None:
    svc = MissionService(settings(), AVOID)
    drv = Driver(svc)
    await drv.run(0.0, 0.0)
    handler = svc.queryables()[keys.mission_set(ROBOT)]
    new = load_mission(MISSIONS / "find_fridge.yaml")
    reply = decode(await handler(encode(SetMissionRequest(spec=new))), Ack)
    assert reply.ok, reply.detail
    out = await drv.run(5.0, 5.0)
    assert dfas(out)[0].mission_name == "find fridge"
    assert states(out)[0].mission_name == "find fridge"
    bad = MissionSpec(name="bad", formula="F(x &", atoms={"x": AtomSpec(object="bed")})
    reply = decode(await handler(encode(SetMissionRequest(spec=bad))), Ack)
    assert not reply.ok and "column" in reply.detail
    undeclared = MissionSpec(name="u", formula="F y", atoms={"x": AtomSpec(object="bed")})
    assert not decode(await handler(encode(SetMissionRequest(spec=undeclared))), Ack).ok
    assert not decode(await handler(b"garbage"), Ack).ok
    assert svc.spec.name == "find fridge"


async def test_restarted_service_resumes(tmp_path: Path) -> None:
    svc = MissionService(settings(tmp_path), AVOID)
    drv = Driver(svc)
    for _ in range(5):
        await drv.run(0.0, 0.0)  # the fridge is done
    before = svc.monitor.state
    assert before.history and before.status == "running"
    assert (tmp_path / f"mission_{ROBOT}.json").exists()

    again = MissionService(settings(tmp_path), AVOID)
    assert again.resumed
    assert again.monitor.state == before
    drv2 = Driver(again, tick=drv.tick)
    out = await drv2.run(6.0, 0.0)
    assert len(dfas(out)) == 1  # a restarted service announces its automaton again
    for _ in range(3):
        out = await drv2.run(6.0, 0.0)
    final = states(out)[0]
    assert final.status == "accepted"
    assert final.history[0] == before.history[0]  # no transition lost


async def test_resume_keeps_a_mission_set_at_run_time(tmp_path: Path) -> None:
    svc = MissionService(settings(tmp_path), AVOID)
    await Driver(svc).run(0.0, 0.0)
    svc.set_mission(load_mission(MISSIONS / "find_fridge.yaml"))
    again = MissionService(settings(tmp_path), AVOID)
    assert again.spec.name == "find fridge"


async def test_new_episode_or_other_mission_starts_afresh(tmp_path: Path) -> None:
    svc = MissionService(settings(tmp_path), AVOID)
    drv = Driver(svc, tick=100)
    for _ in range(5):
        await drv.run(0.0, 0.0)
    # Same mission, but the clock starts again from tick 0: a new episode.
    fresh = MissionService(settings(tmp_path), AVOID)
    assert fresh.resumed
    out = await Driver(fresh).run(10.0, 10.0)
    assert states(out)[0].history == ()
    # Another mission: the file is not used.
    other = MissionService(settings(tmp_path), load_mission(MISSIONS / "find_fridge.yaml"))
    assert not other.resumed
    # A corrupt file is reported and ignored.
    (tmp_path / f"mission_{ROBOT}.json").write_text("{not json", encoding="utf-8")
    assert not MissionService(settings(tmp_path), AVOID).resumed


def test_build_from_arguments() -> None:
    parser = argparse.ArgumentParser()
    add_arguments(parser)
    args = parser.parse_args(
        [
            "--mission",
            str(MISSIONS / "family_avoidance.yaml"),
            "--placeholders",
            "a=fridge,b=bed,c=sofa",
        ]
    )
    svc = build(settings(), args)
    assert svc.spec.atoms["c"].object == "sofa"
    default = build(settings(), parser.parse_args([]))
    assert default.spec.formula == "F fridge"
    status, detail = default.health_detail()
    assert status == "ok" and "find fridge" in detail


def _frontier_ctx(tick: int, objects: tuple[str, ...], frontiers: int) -> TickContext:
    from common.msgs import Plan, PlanWaypoint

    header = Header(robot_id=ROBOT, stamp_s=tick * DT, seq=tick, tick=tick)
    graph = SceneGraph(
        header=header,
        objects=tuple(
            ObjectNode(object_id=i, category=c, x_m=9.0, y_m=9.0, confidence=0.9, times_seen=1)
            for i, c in enumerate(objects)
        ),
        rooms=(),
    )
    plan = Plan(
        header=header,
        dfa_state=0,
        waypoints=tuple(
            PlanWaypoint(kind="frontier", x_m=1, y_m=1, value=0.1, cost=1.0)
            for _ in range(frontiers)
        ),
        exploration_done=frontiers == 0,
    )
    pose = PoseStamped(header=header, pose=Pose2D(x_m=0.0, y_m=0.0, yaw_rad=0.0))
    return TickContext(
        robot_id=ROBOT,
        tick=tick,
        stamp_s=tick * DT,
        dt_s=DT,
        inbox={
            keys.pose(ROBOT): [pose],
            keys.scene_graph(ROBOT): [graph],
            keys.plan(ROBOT): [plan],
        },
        counters=Counter(),
        _next_seq={},
    )


async def test_infeasible_once_explored_without_the_needed_object() -> None:
    svc = MissionService(settings(), AVOID)
    # The bed is missing but frontiers remain: keep searching.
    await svc.on_tick(_frontier_ctx(1, ("fridge", "sofa"), frontiers=2))
    assert svc.monitor.state.status == "running"
    # Nothing left to explore and still no bed: no way to finish.
    await svc.on_tick(_frontier_ctx(2, ("fridge", "sofa"), frontiers=0))
    assert svc.monitor.state.status == "infeasible"


async def test_not_infeasible_when_every_needed_object_is_mapped() -> None:
    svc = MissionService(settings(), AVOID)
    # The sofa is absent, which only helps G !s; fridge and bed are mapped.
    await svc.on_tick(_frontier_ctx(1, ("fridge", "bed"), frontiers=0))
    assert svc.monitor.state.status == "running"


async def test_infeasible_when_the_planner_has_nothing_left_to_do() -> None:
    svc = MissionService(settings(), AVOID)
    stuck = svc.settings.mission.stuck_plans
    # Everything is mapped (so feasible on paper) but no plan has anything to do: the
    # objects cannot be reached. One plan with a waypoint resets the count.
    for tick in range(1, stuck):
        await svc.on_tick(_frontier_ctx(tick, ("fridge", "bed"), frontiers=0))
    await svc.on_tick(_frontier_ctx(stuck, ("fridge", "bed"), frontiers=1))
    for tick in range(stuck + 1, 2 * stuck):
        await svc.on_tick(_frontier_ctx(tick, ("fridge", "bed"), frontiers=0))
    assert svc.monitor.state.status == "running"
    await svc.on_tick(_frontier_ctx(2 * stuck, ("fridge", "bed"), frontiers=0))
    assert svc.monitor.state.status == "infeasible"


async def test_oversized_mission_is_rejected_not_compiled() -> None:
    # 2^16 states: refused by the compiler's bounds (settings.mission.compile_limits).
    svc = MissionService(settings(), AVOID)
    handler = svc.queryables()[keys.mission_set(ROBOT)]
    atoms = {f"a{i}": AtomSpec(object=f"thing {i}") for i in range(16)}
    big = MissionSpec(name="big", formula=" & ".join(f"F {a}" for a in atoms), atoms=atoms)
    reply = decode(await handler(encode(SetMissionRequest(spec=big))), Ack)
    assert not reply.ok
    assert "formula too large" in reply.detail
    assert svc.spec.name == AVOID.name


async def test_a_mission_set_too_large_to_compile_is_refused_and_logged(
    caplog: pytest.LogCaptureFixture,
) -> None:
    svc = MissionService(settings(), AVOID)
    handler = svc.queryables()[keys.mission_set(ROBOT)]
    atoms = {f"a{i}": AtomSpec(object="sofa") for i in range(16)}
    # Visit 16 places in any order: 2^16 DFA states, beyond the compile bounds.
    huge = MissionSpec(name="huge", formula=" & ".join(f"F a{i}" for i in range(16)), atoms=atoms)
    reply = decode(await handler(encode(SetMissionRequest(spec=huge))), Ack)
    assert not reply.ok and "rejected" in reply.detail
    assert svc.spec.name == "avoid"
    caplog.set_level("INFO", logger="coexplore.mission")
    new = load_mission(MISSIONS / "find_fridge.yaml")
    assert decode(await handler(encode(SetMissionRequest(spec=new))), Ack).ok
    assert any("'avoid' -> 'find fridge'" in r.getMessage() for r in caplog.records)

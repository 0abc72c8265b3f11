"""Verify before credit: a doubted object neither satisfies nor violates the mission."""

from __future__ import annotations

import pytest

from common.ltlf.params import MissionParams
from common.msgs import AtomSpec, Header, MissionSpec, ObjectNode, SceneGraph
from common.settings import Settings
from services.mission.monitor import MissionMonitor, SceneObject
from services.mission.node import MissionService

DT = 0.1
PARAMS = MissionParams(dwell_margin_s=0.0)
CONFIRM = 0.85


def _spec(formula: str, **atoms: AtomSpec) -> MissionSpec:
    return MissionSpec(name="m", formula=formula, atoms=atoms)


def _run(mon: MissionMonitor, objects: list[SceneObject], seconds: float, t0: float = 0.0) -> float:
    t = t0
    for _ in range(round(seconds / DT)):
        t += DT
        mon.step(0.5, 0.0, objects, DT, t)
    return t


def test_a_doubted_fridge_is_not_credited_until_confirmed() -> None:
    mon = MissionMonitor.from_spec(_spec("F f", f=AtomSpec(object="fridge")), PARAMS, CONFIRM)
    doubted = SceneObject("fridge", 0.0, 0.0, object_id=4, belief=0.73)
    t = _run(mon, [doubted], 8.0)
    assert mon.state.status == "running"
    assert mon.state.stay_s["f"] == pytest.approx(7.9)  # the stay is timed all along
    (credit,) = mon.state.credits
    assert (credit.atom, credit.object_id, credit.credited) == ("f", 4, False)
    assert credit.belief == pytest.approx(0.73)
    # confirmed during the dwell (seen again): credited at once, the stay being long enough
    _run(mon, [SceneObject("fridge", 0.0, 0.0, object_id=4, belief=0.93)], DT, t)
    assert mon.state.status == "accepted"
    assert mon.state.credits[0].credited
    msg = mon.model.to_msg(mon.state, Header(robot_id="r", stamp_s=t, seq=0))
    assert msg.credits[0].object_id == 4


def test_the_papers_monitor_credits_any_object() -> None:
    mon = MissionMonitor.from_spec(_spec("F f", f=AtomSpec(object="fridge")), PARAMS)
    _run(mon, [SceneObject("fridge", 0.0, 0.0, object_id=4, belief=0.2)], 5.1)
    assert mon.state.status == "accepted"


def test_a_doubted_sofa_does_not_violate_an_avoidance() -> None:
    formula = "F f & G !s"
    atoms = {"f": AtomSpec(object="fridge"), "s": AtomSpec(object="sofa")}
    mon = MissionMonitor.from_spec(_spec(formula, **atoms), PARAMS, CONFIRM)
    _run(mon, [SceneObject("sofa", 0.0, 0.0, object_id=1, belief=0.6)], 1.0)
    assert mon.state.status == "running"
    _run(mon, [SceneObject("sofa", 0.0, 0.0, object_id=1, belief=0.9)], DT, 1.0)
    assert mon.state.status == "violated"


def _graph(*objects: ObjectNode) -> SceneGraph:
    return SceneGraph(header=Header(robot_id="r", stamp_s=0.0, seq=0), objects=objects, rooms=())


def test_the_service_drops_retired_objects_only_when_verified() -> None:
    fridge = ObjectNode(
        object_id=3,
        category="fridge",
        x_m=1.0,
        y_m=0.0,
        confidence=0.9,
        times_seen=1,
        existence=0.05,
        retired=True,
    )
    spec = _spec("F f", f=AtomSpec(object="fridge"))
    paper = MissionService(Settings(strategy="coexplore"), spec)
    assert [o.object_id for o in paper.scene_objects(_graph(fridge))] == [3]
    assert paper.scene_objects(_graph(fridge))[0].belief == 1.0
    assert paper.monitor.model.confirm_at is None
    verified = MissionService(Settings(strategy="coexplore_verified"), spec)
    assert verified.scene_objects(_graph(fridge)) == []
    assert verified.monitor.model.confirm_at == Settings().verification.confirm_at
    forced_off = Settings(
        strategy="coexplore_verified",
        verification={"enabled": False},  # type: ignore[arg-type]
    )
    assert not forced_off.verified

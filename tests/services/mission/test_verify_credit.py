"""Verify before credit: a doubted object neither satisfies nor violates the mission."""

from __future__ import annotations

import numpy as np
import pytest

from common.ltlf.params import MissionParams
from common.msgs import AtomSpec, Header, MissionSpec, ObjectNode, SceneGraph
from common.polygon import polygon_distances
from common.settings import Settings
from services.mission.monitor import MissionMonitor, SceneObject
from services.mission.node import MissionService
from services.planner.geometry import PlanningGeometry
from services.planner.strategies.base import target_spot
from tests.services.planner.test_footprint_reach import BED, bed, corner_room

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


def _stay_at(mon: MissionMonitor, x_m: float, objects: list[SceneObject], seconds: float) -> None:
    t = mon.state.stamp_s or 0.0
    for _ in range(round(seconds / DT)):
        t += DT
        mon.step(x_m, 0.0, objects, DT, t)


def test_a_needed_atom_is_credited_only_within_the_credit_radius() -> None:
    """dev house_00: a floor lamp's estimate lay 0.17 m in front of the lamp, and a stay
    0.74 m from the estimate (0.91 m from the lamp) was credited. Under verify before
    credit the stay counts only within r_visit less the credit margin; the paper's
    monitor credits it."""
    lamp = [SceneObject("floor lamp", 0.0, 0.0, ((0.0, -0.2), (0.0, 0.2)), 4, 0.95)]
    spec = _spec("F a", a=AtomSpec(object="floor lamp", dwell_s=2.0))
    strict = MissionMonitor.from_spec(spec, PARAMS, CONFIRM, credit_radius_m=0.55)
    _stay_at(strict, 0.7, lamp, 5.0)  # in r_visit (0.75 m) of the estimate, not in 0.55
    assert strict.state.status == "running"
    assert "a" not in strict.state.stay_s
    _stay_at(strict, 0.5, lamp, 2.1)
    assert strict.state.status == "accepted"
    paper = MissionMonitor.from_spec(spec, PARAMS)
    _stay_at(paper, 0.7, lamp, 2.1)
    assert paper.state.status == "accepted"


def test_a_negated_atom_keeps_r_visit_under_the_credit_radius() -> None:
    spec = _spec("F a & G !s", a=AtomSpec(object="floor lamp"), s=AtomSpec(object="sofa"))
    mon = MissionMonitor.from_spec(spec, PARAMS, CONFIRM, credit_radius_m=0.55)
    assert mon.model.positive_atoms == frozenset({"a"})
    _stay_at(mon, 0.7, [SceneObject("sofa", 0.0, 0.0, object_id=2, belief=0.95)], DT)
    assert mon.state.status == "violated"


def test_the_service_and_the_planner_share_the_credit_radius() -> None:
    """The mission service credits within ``Settings.credit_radius_m``, and the planner's
    mission waypoints stand the credit margin closer than the paper's, so that the
    follower's goal tolerance still leaves the robot within the credit radius."""
    spec = _spec("F f", f=AtomSpec(object="fridge"))
    verified = Settings(strategy="coexplore_verified")
    margin = verified.verification.credit_margin_m
    assert margin > 0
    assert verified.credit_radius_m == pytest.approx(verified.mission.r_visit_m - margin)
    assert MissionService(verified, spec).monitor.model.credit_radius_m == pytest.approx(
        verified.credit_radius_m
    )
    paper = Settings(strategy="coexplore")
    assert paper.credit_radius_m == paper.mission.r_visit_m
    assert MissionService(paper, spec).monitor.model.credit_radius_m is None
    off = Settings(strategy="coexplore_verified", verification={"verify_credit": False})  # type: ignore[arg-type]
    assert off.credit_radius_m == off.mission.r_visit_m

    cells, info = corner_room()
    spots = {}
    for name, settings in (("paper", paper), ("verified", verified)):
        geometry = PlanningGeometry(cells, info, (3.5, 1.0), settings)
        spot = target_spot(geometry, bed(), settings)
        assert spot is not None
        spots[name] = float(polygon_distances(np.array([spot]), BED)[0])
    tolerance = verified.world.base.goal_tolerance_m
    assert spots["verified"] + tolerance <= verified.credit_radius_m
    assert spots["paper"] + tolerance <= paper.mission.r_visit_m


def test_mission_waypoints_stand_the_credit_margin_closer() -> None:
    """``target_spot`` asks the geometry for a spot within the approach distance, which
    under verify before credit is the credit margin shorter than the paper's (the corner
    room above has a spot close enough for both; this checks the bound itself)."""
    from typing import Any, cast

    from services.planner.strategies.base import APPROACH_FRACTION, approach_distance_m

    class Recording:
        def __init__(self) -> None:
            self.within: list[float] = []

        def approach_footprint(
            self, footprint: object, within_m: float, seen_from: object = ()
        ) -> tuple[float, float]:
            self.within.append(within_m)
            return (0.0, 0.0)

    paper, verified = Settings(strategy="coexplore"), Settings(strategy="coexplore_verified")
    for settings in (paper, verified):
        geometry = Recording()
        assert target_spot(cast(Any, geometry), bed(), settings) == (0.0, 0.0)
        assert geometry.within == [approach_distance_m(settings)]
    r_visit = paper.mission.r_visit_m
    assert approach_distance_m(paper) == APPROACH_FRACTION * r_visit
    margin = verified.verification.credit_margin_m
    assert approach_distance_m(verified) == pytest.approx(APPROACH_FRACTION * r_visit - margin)

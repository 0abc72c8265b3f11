"""The mission monitor: dwell-timed propositions, verdicts, history, persistence form."""

from __future__ import annotations

import json

import pytest

from common.ltlf.params import MissionParams
from common.msgs import AtomSpec, Header, MissionSpec
from services.mission.monitor import MissionModel, MissionMonitor, MonitorState, SceneObject

DT = 0.1
#: The paper's monitor exactly (no margin on the dwell), as these tests pin τ.
PARAMS = MissionParams(dwell_margin_s=0.0)
FRIDGE = SceneObject("fridge", 0.0, 0.0)
BED = SceneObject("bed", 10.0, 0.0)
SOFA = SceneObject("sofa", 5.0, 3.0)
HOUSE = [FRIDGE, BED, SOFA]


def spec(formula: str, **atoms: AtomSpec) -> MissionSpec:
    return MissionSpec(name="m", formula=formula, atoms=atoms)


def stay(mon: MissionMonitor, x: float, y: float, seconds: float, t0: float = 0.0) -> float:
    """Step at (x, y) for ``seconds``; returns the stamp after the last step."""
    t = t0
    for _ in range(round(seconds / DT)):
        t += DT
        mon.step(x, y, HOUSE, DT, t)
    return t


def test_dwell_needs_an_uninterrupted_stay() -> None:
    mon = MissionMonitor.from_spec(spec("F f", f=AtomSpec(object="fridge")), PARAMS)
    # 4.9 s near the fridge (steps at 0, 0.1, ..., 4.8 s of stay), then away, then back.
    t = stay(mon, 0.5, 0.0, 4.9)
    assert mon.state.status == "running"
    assert mon.state.stay_s["f"] == pytest.approx(4.8)
    t = stay(mon, 3.0, 0.0, 1.0, t)
    assert "f" not in mon.state.stay_s
    t = stay(mon, 0.0, 0.7, 5.0, t)  # steps at stay 0 .. 4.9 s
    assert mon.state.status == "running"
    t = stay(mon, 0.0, 0.7, DT, t)  # stay reaches 5.0 s
    assert mon.state.status == "accepted"
    assert mon.state.true_atoms == ("f",)
    assert [(h.source, h.target) for h in mon.state.history] == [(0, 1)]
    assert mon.state.history[0].stamp_s == pytest.approx(t)


def test_range_is_r_visit() -> None:
    mon = MissionMonitor.from_spec(spec("F f", f=AtomSpec(object="fridge", dwell_s=0)), PARAMS)
    mon.step(0.76, 0.0, HOUSE, DT, 0.1)
    assert mon.state.status == "running"
    mon.step(0.75, 0.0, HOUSE, DT, 0.2)
    assert mon.state.status == "accepted"


def test_negated_atom_violates_on_entry() -> None:
    s = spec(
        "F(f & F b) & G !s",
        f=AtomSpec(object="fridge"),
        b=AtomSpec(object="bed"),
        s=AtomSpec(object="sofa"),
    )
    model = MissionModel.from_spec(s, PARAMS)
    assert model.propositions["s"].dwell_s == 0.0
    assert model.propositions["f"].dwell_s == 5.0
    mon = MissionMonitor(model)
    t = stay(mon, 0.0, 0.0, 5.1)
    q_after_fridge = mon.state.dfa_state
    assert q_after_fridge != model.dfa.initial and mon.state.status == "running"
    mon.step(5.0, 2.5, HOUSE, DT, t + DT)  # one step within 0.75 m of the sofa
    assert mon.state.status == "violated"
    assert mon.state.true_atoms == ("s",)
    # Violation latches.
    before = mon.state
    stay(mon, 10.0, 0.0, 6.0, t + DT)
    assert mon.state == before


def test_accepting_state_ends_the_episode() -> None:
    s = spec("F b & G !s", b=AtomSpec(object="bed", dwell_s=1.0), s=AtomSpec(object="sofa"))
    mon = MissionMonitor.from_spec(s, PARAMS)
    t = stay(mon, 10.0, 0.0, 1.1)
    assert mon.state.status == "accepted"
    stay(mon, 5.0, 3.0, 1.0, t)  # the sofa afterwards no longer matters
    assert mon.state.status == "accepted"


def test_categories_match_case_and_spacing() -> None:
    s = spec("F t", t=AtomSpec(object="dining table", dwell_s=0))
    mon = MissionMonitor.from_spec(s, PARAMS)
    mon.step(1.0, 1.0, [("Dining  Table", 1.2, 1.0)], DT, 0.1)
    assert mon.state.status == "accepted"


def test_any_instance_counts_and_the_stay_continues_across_instances() -> None:
    s = spec("F f", f=AtomSpec(object="fridge", dwell_s=1.0))
    mon = MissionMonitor.from_spec(s, PARAMS)
    objs = [("fridge", 0.0, 0.0), ("fridge", 1.0, 0.0)]
    t = 0.0
    for i in range(11):  # walk from one instance to the other, always in range of one
        t += DT
        mon.step(0.1 * i, 0.0, objs, DT, t)
    assert mon.state.status == "accepted"


def test_judge_and_belief_differ_only_by_objects() -> None:
    s = spec("F f", f=AtomSpec(object="fridge", dwell_s=0.5))
    belief = MissionMonitor.from_spec(s, PARAMS)
    judge = MissionMonitor.from_spec(s, PARAMS)
    t = 0.0
    for _ in range(10):
        t += DT
        belief.step(2.0, 0.0, [("fridge", 2.3, 0.0)], DT, t)  # a misplaced estimate
        judge.step(2.0, 0.0, [("fridge", 0.0, 0.0)], DT, t)  # the true fridge
    assert belief.state.status == "accepted"
    assert judge.state.status == "running"


def test_state_round_trips_through_json() -> None:
    s = spec("F(f & F b)", f=AtomSpec(object="fridge", dwell_s=0.2), b=AtomSpec(object="bed"))
    mon = MissionMonitor.from_spec(s, PARAMS)
    stay(mon, 0.0, 0.0, 0.5)
    data = json.loads(json.dumps(mon.state.to_dict()))
    again = MonitorState.from_dict(data)
    assert again == mon.state
    msg = mon.model.to_msg(again, Header(robot_id="r", stamp_s=0.5, seq=0))
    assert msg.dfa_state == again.dfa_state
    assert msg.dwell_progress_s["f"] == pytest.approx(0.2)
    assert msg.dwell_progress_s["b"] == 0.0
    assert msg.history == again.history


def test_no_step_no_verdict() -> None:
    # G !s accepts the empty trace; before the first step the monitor is still running.
    mon = MissionMonitor.from_spec(spec("G !s", s=AtomSpec(object="sofa")), PARAMS)
    assert mon.model.dfa.initial in mon.model.dfa.accepting
    assert mon.state.status == "running"
    mon.step(0.0, 0.0, HOUSE, DT, 0.1)
    assert mon.state.status == "accepted"


def test_a_dwell_is_credited_after_its_margin_and_a_constraint_at_once() -> None:
    spec = MissionSpec(
        name="m",
        formula="F a & G !s",
        atoms={"a": AtomSpec(object="bed", dwell_s=5.0), "s": AtomSpec(object="sofa")},
    )
    monitor = MissionMonitor.from_spec(spec, MissionParams(dwell_margin_s=1.0))
    bed = [("bed", 0.0, 0.0)]
    for k in range(60):  # 5.9 s in range
        state = monitor.step(0.1, 0.0, bed, 0.1, 0.1 * k)
    assert state.status == "running"
    state = monitor.step(0.1, 0.0, bed, 0.1, 6.0)  # 6.0 s = tau + margin
    assert state.status == "accepted"
    sofa = MissionMonitor.from_spec(spec, MissionParams(dwell_margin_s=1.0))
    assert sofa.step(0.0, 0.0, [("sofa", 0.2, 0.0)], 0.1, 0.0).status == "violated"


def test_within_is_the_distance_test() -> None:
    import math
    import random

    rng = random.Random(7)
    for _ in range(200):
        cx, cy = rng.uniform(-3, 3), rng.uniform(-3, 3)
        n = rng.choice((1, 2, 4, 6))
        footprint = tuple(
            (
                cx + rng.uniform(0.2, 1.0) * math.cos(2 * math.pi * k / n),
                cy + rng.uniform(0.2, 1.0) * math.sin(2 * math.pi * k / n),
            )
            for k in range(n)
        )
        obj = SceneObject("bed", cx, cy, footprint)
        for _ in range(20):
            x, y = rng.uniform(-5, 5), rng.uniform(-5, 5)
            radius = obj.distance_to(x, y) if rng.random() < 0.3 else 0.75
            assert obj.within(x, y, radius) == (obj.distance_to(x, y) <= radius)

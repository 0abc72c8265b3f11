"""Percep-LTL: the current stage's object is searched for, then reached; a later
stage's object or hints are never targeted before the stage is done."""

from __future__ import annotations

from services.planner.strategies.percep_ltl import PercepLtl, current_stage
from tests.services.planner.baseline_fixtures import after, decide, mission, obj, room, stage

SEQ = mission("F(a & F(b & F c))", {"a": "fridge", "b": "bed", "c": "sink"})
RELATED = {"fridge": ("microwave", "kitchen"), "bed": ("nightstand", "bedroom")}


def test_a_stage_two_object_is_never_targeted_before_stage_one_is_done() -> None:
    objects = (
        obj(1, "bed", 3.0, 3.0),
        obj(2, "nightstand", 3.0, 4.5),
        obj(3, "microwave", 6.0, 1.0),
    )
    rooms = (room(1, "bedroom", 2.5, 4.0), room(2, "kitchen", 6.5, 1.5))
    decision = decide(PercepLtl(), stage(SEQ, objects, related=RELATED, rooms=rooms))
    assert all(w.kind != "mission" for w in decision.waypoints)
    hints = [w for w in decision.waypoints if w.kind.startswith("semantic")]
    assert hints and all("fridge" in w.label for w in hints)
    assert decision.next is not None and "fridge" in decision.next.label
    # With the fridge found, the fridge; the bed still waits.
    objects += (obj(4, "fridge", 7.0, 1.0),)
    decision = decide(PercepLtl(), stage(SEQ, objects, related=RELATED, rooms=rooms))
    missions = [w for w in decision.waypoints if w.kind == "mission"]
    assert [w.label for w in missions] == ["fridge#4"]
    # Stage one done: now the bed.
    done = after(SEQ, frozenset({"a"}))
    decision = decide(PercepLtl(), stage(done, objects, related=RELATED, rooms=rooms))
    assert decision.next is not None and decision.next.label == "bed#1"


def test_the_stage_is_on_a_shortest_way_and_avoids_blocking() -> None:
    either = mission(
        "(F(a & F b) & G !nc) | (F(c & F d) & G !na)",
        {"a": "fridge", "b": "bed", "c": "sink", "d": "sofa", "na": "fridge", "nc": "sink"},
        dwell={"na": 0.0, "nc": 0.0},
    )
    assert current_stage(either) == frozenset({"fridge", "sink"})
    took_a = after(either, frozenset({"na"}), frozenset({"a", "na"}))
    assert current_stage(took_a) == frozenset({"bed"})
    avoid = mission("F(a & F b) & G !c", {"a": "fridge", "b": "bed", "c": "sofa"}, {"c": 0.0})
    assert current_stage(avoid) == frozenset({"fridge"})


def test_exploration_stays_listed_while_it_heads_for_a_target() -> None:
    objects = (obj(1, "fridge", 7.0, 1.0),)
    decision = decide(PercepLtl(), stage(SEQ, objects))
    assert decision.next is not None and decision.next.kind == "mission"
    assert any(w.kind == "frontier" for w in decision.waypoints)

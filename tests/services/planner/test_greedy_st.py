"""Greedy ST: the next subtasks and exploration on one myopic score. It walks into a
disjunct whose remaining object is absent, where the paper's planner values that
waypoint -Λ and explores instead."""

from __future__ import annotations

import pytest

from services.planner.strategies.coexplore import CoExplore
from services.planner.strategies.greedy_st import GreedySt
from tests.services.planner.baseline_fixtures import (
    SETTINGS,
    after,
    decide,
    mission,
    obj,
    stage,
)

#: Two ways to finish: the fridge then the bed, or the sink then the sofa. Visiting the
#: fridge keeps both open (b(q') = 2), and with only the fridge mapped no state with a
#: single way on is reachable from there: eq. 7 gives -Λ. Greedy ST sees one step only.
EITHER = mission("F(a & F b) | F(c & F d)", {"a": "fridge", "b": "bed", "c": "sink", "d": "sofa"})


def test_greedy_st_enters_the_disjunct_whose_object_is_absent() -> None:
    inputs = stage(EITHER, objects=(obj(1, "fridge", 4.0, 3.0),))
    greedy = decide(GreedySt(), inputs).next
    assert greedy is not None and greedy.kind == "mission" and greedy.label == "fridge#1"
    ours = decide(CoExplore(), inputs)
    fridge = [w for w in ours.waypoints if w.kind == "mission"]
    assert fridge and fridge[0].value == pytest.approx(-SETTINGS.planner.lambda_penalty)
    assert ours.next is not None and ours.next.kind == "frontier"
    # Once the bed is mapped the branch can be finished, and ours takes it too.
    inputs = stage(EITHER, objects=(obj(1, "fridge", 4.0, 3.0), obj(2, "bed", 6.0, 3.0)))
    ours_next = decide(CoExplore(), inputs).next
    assert ours_next is not None and ours_next.label == "fridge#1"


def test_only_the_transitions_leaving_the_state_count() -> None:
    # Sequential: the bed is the second subtask; Greedy ST neither goes there nor follows
    # its hints before the fridge is done, and values a subtask v_max whatever follows.
    seq = mission("F(a & F(b & F c))", {"a": "fridge", "b": "bed", "c": "sink"})
    related = {"fridge": ("microwave",), "bed": ("nightstand",)}
    objects = (obj(1, "bed", 3.0, 3.0), obj(2, "nightstand", 3.0, 4.5))
    plan = decide(GreedySt(), stage(seq, objects, related=related)).waypoints
    assert all(w.kind == "frontier" for w in plan)
    objects += (obj(3, "fridge", 6.0, 1.0),)
    first = decide(GreedySt(), stage(seq, objects, related=related)).next
    assert first is not None and first.label == "fridge#3"
    assert first.value == pytest.approx(SETTINGS.planner.v_max)
    done = after(seq, frozenset({"a"}))
    first = decide(GreedySt(), stage(done, objects, related=related)).next
    assert first is not None and first.label == "bed#1"


def test_it_keeps_clear_of_what_the_next_step_forbids() -> None:
    avoid = mission("F(a & F b) & G !c", {"a": "fridge", "b": "bed", "c": "sofa"}, dwell={"c": 0.0})
    decision = decide(GreedySt(), stage(avoid, (obj(1, "sofa", 4.0, 3.0),)))
    assert decision.forbidden and decision.forbidden[0][:2] == (4.0, 3.0)

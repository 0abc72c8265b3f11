"""VLFM+P: one mission category searched at a time on a value map of frontiers, with
the hysteresis that keeps the frontier being pursued; then the LTL tour."""

from __future__ import annotations

from services.planner.strategies.vlfm import VlfmP, frontier_values
from services.planner.world_model import PlanningInputs
from tests.services.planner.baseline_fixtures import SETTINGS, decide, mission, obj, stage

SEQ = mission("F(a & F b)", {"a": "fridge", "b": "bed"})
RELATED = {"fridge": ("microwave",), "bed": ("nightstand",)}
#: Frontier A (left top) and B (right).
FRONTIERS = ((1.0, 5.5), (8.5, 3.0))


def test_only_one_category_is_searched_at_a_time() -> None:
    # Strong evidence for the bed next to B, weak evidence for the fridge next to A.
    objects = (obj(1, "nightstand", 8.0, 3.0, 1.0), obj(2, "microwave", 1.5, 5.0, 0.7))
    decision = decide(VlfmP(), stage(SEQ, objects, FRONTIERS, related=RELATED))
    assert decision.next is not None and round(decision.next.x_m) == 1
    assert all(w.label == "frontier for fridge" for w in decision.waypoints)
    # The fridge found: the bed is searched, and its evidence decides.
    found = (*objects, obj(3, "fridge", 4.0, 0.5))
    decision = decide(VlfmP(), stage(SEQ, found, FRONTIERS, related=RELATED))
    assert decision.next is not None and round(decision.next.x_m) == 8
    assert all(w.label == "frontier for bed" for w in decision.waypoints)
    # Both found: the LTL tour on the estimated scene graph.
    both = (*found, obj(4, "bed", 7.0, 5.0))
    decision = decide(VlfmP(), stage(SEQ, both, FRONTIERS, related=RELATED))
    assert [w.label for w in decision.waypoints] == ["fridge#3", "bed#4"]


def test_hysteresis_keeps_the_goal_until_its_value_falls() -> None:
    vlfm = VlfmP()
    weak_a = (obj(1, "microwave", 1.5, 5.0, 0.7),)
    first = decide(vlfm, stage(SEQ, weak_a, FRONTIERS, related=RELATED)).next
    assert first is not None and round(first.x_m) == 1
    # Stronger evidence appears next to B: B is now worth more, yet A is kept.
    both = (*weak_a, obj(2, "microwave", 8.0, 3.0, 1.0))
    inputs = stage(SEQ, both, FRONTIERS, related=RELATED, robot=(2.0, 3.0))
    values = frontier_values(inputs, [FRONTIERS[0], FRONTIERS[1]], "fridge", SETTINGS)
    assert values[1] > values[0] + 0.1
    kept = decide(vlfm, inputs).next
    assert kept is not None and round(kept.x_m) == 1
    # A's evidence turns out to be a false detection: its value falls, the robot switches.
    gone = (obj(2, "microwave", 8.0, 3.0, 1.0),)
    switched = decide(vlfm, stage(SEQ, gone, FRONTIERS, related=RELATED, robot=(2.0, 3.0))).next
    assert switched is not None and round(switched.x_m) == 8


def test_the_search_ignores_avoidance_and_the_tour_does_not() -> None:
    avoid = mission("F(a & F b) & G !c", {"a": "fridge", "b": "bed", "c": "sofa"}, {"c": 0.0})
    objects = (obj(1, "sofa", 4.0, 3.0),)
    searching = decide(VlfmP(), stage(avoid, objects, FRONTIERS, related=RELATED))
    assert searching.forbidden == ()
    # A category only ever avoided is not searched for.
    assert all("sofa" not in w.label for w in searching.waypoints)
    found = (*objects, obj(2, "fridge", 6.0, 1.0), obj(3, "bed", 7.5, 5.0))
    planning = decide(VlfmP(), stage(avoid, found, FRONTIERS, related=RELATED))
    assert planning.forbidden and planning.next is not None and planning.next.kind == "mission"


def test_a_target_seen_beyond_the_known_space_is_approached() -> None:
    found = (obj(1, "fridge", 2.0, 1.0), obj(2, "bed", 8.0, 3.0))
    inputs = stage(SEQ, found, ((5.9, 3.0), (1.0, 5.5)), related=RELATED)
    cells = inputs.cells.copy()
    cells[1:-1, 121:-1] = -1  # the far side of the room (x > 6 m) is not mapped yet
    inputs = PlanningInputs(**{**inputs.__dict__, "cells": cells})
    decision = decide(VlfmP(), inputs)
    assert decision.next is not None and decision.next.kind == "frontier"
    assert round(decision.next.x_m) == 6 and "seen target" in decision.next.label
    # The far side mapped, the same objects: now there is a tour.
    inputs = PlanningInputs(**{**inputs.__dict__, "cells": stage(SEQ).cells})
    strategy = VlfmP()
    decide(strategy, PlanningInputs(**{**inputs.__dict__, "cells": cells}))
    assert [w.label for w in decide(strategy, inputs).waypoints] == ["fridge#1", "bed#2"]

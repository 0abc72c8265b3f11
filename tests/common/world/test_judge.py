"""The ground-truth judge: true traces from true footprints and poses, each cause."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from common.ltlf.parser import parse
from common.msgs import AtomSpec, DfaTransition
from common.polygon import polygon_distances
from common.world.judge import (
    EstimatedObject,
    JudgeParams,
    TrueObject,
    causes,
    judge,
    true_trace,
)

DT = 0.1
#: A 2 m x 1.6 m bed centred at the origin, long side along x.
BED = TrueObject("bed", ((-1.0, -0.8), (1.0, -0.8), (1.0, 0.8), (-1.0, 0.8)))
SOFA = TrueObject("sofa", ((4.0, -0.5), (6.0, -0.5), (6.0, 0.5), (4.0, 0.5)))
FRIDGE = TrueObject("fridge", ((-6.0, -0.3), (-5.4, -0.3), (-5.4, 0.3), (-6.0, 0.3)))


def stay(x: float, y: float, seconds: float) -> np.ndarray:
    return np.tile([x, y], (round(seconds / DT), 1)).astype(np.float64)


def walk(a: tuple[float, float], b: tuple[float, float], speed: float = 0.5) -> np.ndarray:
    n = max(2, round(np.hypot(b[0] - a[0], b[1] - a[1]) / (speed * DT)))
    return np.linspace(a, b, n)


def test_polygon_distance_matches_the_world_objects() -> None:
    pts = np.array([[0.0, 0.0], [0.0, 1.4], [1.6, 0.0], [3.0, 3.0]])
    d = polygon_distances(pts, BED.footprint)
    assert d == pytest.approx([0.0, 0.6, 0.6, np.hypot(2.0, 2.2)])


def test_beside_a_beds_long_side_is_near_although_its_centre_is_far() -> None:
    # 0.65 m from the long side, 1.45 m from the centre: the footprint decides.
    xy = stay(0.0, 1.45, 6.0)
    atoms = {"b": AtomSpec(object="bed", dwell_s=5.0)}
    trace = true_trace([BED], xy, atoms, DT, 0.75)
    assert "b" not in trace[0] and "b" in trace[-1]
    assert trace.index(frozenset({"b"})) == 50  # 5.0 s after the first tick in range
    j = judge(parse("F b"), atoms, [BED], xy, DT)
    assert j.satisfied and j.satisfied_tick == 50


def test_near_through_a_wall_is_not_near() -> None:
    """A microwave against a wall (x = 0.3 m), the robot 0.5 m from it on the far side:
    in range by distance, not with the wall between them."""
    from common.world.sight import Walls

    res = 0.05
    cells = np.zeros((40, 40), dtype=bool)
    cells[:, 26:28] = True  # a wall 0.1 m thick, x in [0.3, 0.4) (origin -1.0)
    walls = Walls(cells, -1.0, -1.0, res)
    microwave = TrueObject(
        "microwave", ((-0.1, -0.2), (0.3, -0.2), (0.3, 0.2), (-0.1, 0.2)), (0.1, 0.0)
    )
    atoms = {"m": AtomSpec(object="microwave", dwell_s=2.0)}
    beyond = stay(0.8, 0.0, 3.0)  # 0.5 m from the footprint, behind the wall
    assert judge(parse("F m"), atoms, [microwave], beyond, DT).satisfied  # by distance
    assert not judge(parse("F m"), atoms, [microwave], beyond, DT, walls=walls).satisfied
    front = stay(-0.6, 0.0, 3.0)  # 0.5 m from it in the room
    assert judge(parse("F m"), atoms, [microwave], front, DT, walls=walls).satisfied


def test_an_interrupted_dwell_starts_again() -> None:
    atoms = {"b": AtomSpec(object="bed", dwell_s=5.0)}
    xy = np.concatenate([stay(0.0, 1.4, 3.0), stay(0.0, 3.0, 1.0), stay(0.0, 1.4, 3.0)])
    assert not judge(parse("F b"), atoms, [BED], xy, DT).satisfied
    xy = np.concatenate([xy, stay(0.0, 1.4, 2.1)])  # the second stay reaches 5.0 s
    assert judge(parse("F b"), atoms, [BED], xy, DT).satisfied


def test_touching_a_forbidden_object_for_one_tick_violates() -> None:
    atoms = {"b": AtomSpec(object="bed", dwell_s=5.0), "s": AtomSpec(object="sofa", dwell_s=0.0)}
    xy = np.concatenate([stay(0.0, 1.4, 6.0), stay(3.3, 0.0, 0.1), stay(0.0, 3.0, 1.0)])
    j = judge(parse("F b & G !s"), atoms, [BED, SOFA], xy, DT)
    assert not j.satisfied and j.violated
    assert "avoid" in causes("accepted", j)
    assert "false_accept" in causes("accepted", j)


FAMILY_ATOMS = {
    "a": AtomSpec(object="bed", dwell_s=5.0),
    "b": AtomSpec(object="sofa", dwell_s=5.0),
    "c": AtomSpec(object="fridge", dwell_s=5.0),
}
OBJECTS = [BED, SOFA, FRIDGE]
AT = {"bed": (0.0, 1.4), "sofa": (5.0, 1.0), "fridge": (-5.7, 0.9)}


def tour(*names: str) -> np.ndarray:
    parts = [stay(*AT[names[0]], 6.0)]
    for prev, name in itertools.pairwise(names):
        # Round the bed, 2 m above it.
        parts += [walk(AT[prev], (AT[prev][0], 3.0)), walk((AT[prev][0], 3.0), (AT[name][0], 3.0))]
        parts += [walk((AT[name][0], 3.0), AT[name]), stay(*AT[name], 6.0)]
    return np.concatenate(parts)


@pytest.mark.parametrize(
    ("formula", "order", "ok"),
    [
        ("F a", ("bed",), True),
        ("F(a & F(b & F c))", ("bed", "sofa", "fridge"), True),
        ("F(a & F(b & F c))", ("sofa", "bed", "fridge"), False),
        ("F(a & F b) & G !c", ("bed", "sofa"), True),
        ("F(a & F b) & G !c", ("bed", "fridge", "sofa"), False),
        ("F(a & F b) & F(c & F a)", ("fridge", "bed", "sofa"), True),
        ("(F(a & F b) & G !c) | (F(c & F b) & G !a)", ("fridge", "sofa"), True),
        ("(F(a & F b) & G !c) | (F(c & F b) & G !a)", ("bed", "fridge", "sofa"), False),
    ],
)
def test_each_family_is_judged_on_the_true_trace(
    formula: str, order: tuple[str, ...], ok: bool
) -> None:
    j = judge(parse(formula), FAMILY_ATOMS, OBJECTS, tour(*order), DT)
    assert j.satisfied is ok
    assert (j.satisfied_tick is not None) is ok  # the automaton agrees with the semantics


def test_a_believed_visit_of_a_hallucinated_object_is_a_sequence_error() -> None:
    atoms = {"c": AtomSpec(object="fridge", dwell_s=5.0)}
    xy = stay(3.0, 3.0, 8.0)  # nowhere near the true fridge
    believed = [DfaTransition(stamp_s=5.0, source=0, target=1, true_atoms=("c",))]
    est = [EstimatedObject("fridge", 3.2, 3.0)]
    j = judge(parse("F c"), atoms, OBJECTS, xy, DT, believed=believed, estimated=est)
    assert j.uncredited == tuple(believed)
    assert j.undetected == ("fridge",)  # the prototype is 8.9 m from the true fridge
    assert set(causes("accepted", j)) >= {"seq", "false_accept", "expl"}


def test_a_credited_visit_is_no_error() -> None:
    atoms = {"c": AtomSpec(object="fridge", dwell_s=5.0)}
    xy = stay(*AT["fridge"], 6.0)
    believed = [DfaTransition(stamp_s=5.0, source=0, target=1, true_atoms=("c",))]
    est = [EstimatedObject("fridge", -5.5, 0.2)]
    j = judge(parse("F c"), atoms, OBJECTS, xy, DT, believed=believed, estimated=est)
    assert j.satisfied and not j.uncredited and not j.undetected
    assert causes("accepted", j) == ()


def test_infeasible_with_the_object_in_the_house_is_false_infeasible() -> None:
    atoms = {"c": AtomSpec(object="fridge", dwell_s=5.0)}
    xy = stay(3.0, 3.0, 2.0)
    j = judge(parse("F c"), atoms, OBJECTS, xy, DT)
    assert "false_infeasible" in causes("infeasible", j)
    absent = {"c": AtomSpec(object="toilet", dwell_s=5.0)}
    j = judge(parse("F c"), absent, OBJECTS, xy, DT)
    assert causes("infeasible", j) == ()


def test_standing_still_is_stuck_unless_it_is_a_dwell() -> None:
    atoms = {"c": AtomSpec(object="fridge", dwell_s=5.0)}
    xy = np.concatenate([walk((0.0, 3.0), (3.0, 3.0)), stay(3.0, 3.0, 40.0)])
    j = judge(parse("F c"), atoms, OBJECTS, xy, DT)
    assert j.stuck_s == pytest.approx(40.0, abs=0.6)
    assert "stuck" in causes("timeout", j, JudgeParams())
    # A long stay that ends in a believed transition is a dwell.
    end = round(len(xy) * DT, 1)
    believed = [DfaTransition(stamp_s=end, source=0, target=1, true_atoms=())]
    assert judge(parse("F c"), atoms, OBJECTS, xy, DT, believed=believed).stuck_s < 5.0
    assert j.first_motion_tick == 1

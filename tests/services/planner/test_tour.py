"""The LTL tour of Known map and the +P stages: on hand-made scene graphs it equals brute
force over every order of visits (judged by the mission monitor itself), it never enters
a forbidden region, and a mission it cannot satisfy is reported."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import pytest

from common.ltlf.analysis import blocking_states
from common.ltlf.compiler import compile_ltlf
from common.ltlf.mission_file import load_mission, mission_formula
from common.msgs import AtomSpec, GridInfo, ObjectNode
from common.settings import Settings
from services.mission.monitor import MissionModel, Proposition, SceneObject
from services.planner.geometry import PlanningGeometry
from services.planner.strategies.base import target_spot
from services.planner.strategies.exploration import forbidden_regions
from services.planner.strategies.frontier_then_target import planned_dwell_s
from services.planner.strategies.tour import plan_tour
from services.planner.world_model import MissionView

SETTINGS = Settings()
SPEED = SETTINGS.world.base.v_max_mps
R_VISIT = SETTINGS.mission.r_visit_m


def obj(i: int, category: str, x: float, y: float) -> ObjectNode:
    return ObjectNode(object_id=i, category=category, x_m=x, y_m=y, confidence=0.9, times_seen=1)


def open_room(
    width_m: float = 9.0, height_m: float = 6.0, wall: tuple[float, float, float] | None = None
) -> tuple[np.ndarray, GridInfo]:
    """A known, empty room; ``wall`` = (x, y_from, y_to) adds a wall across it."""
    res = 0.05
    cols, rows = round(width_m / res) + 2, round(height_m / res) + 2
    cells = np.zeros((rows, cols), np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = 100
    if wall is not None:
        x, y0, y1 = wall
        cells[round(y0 / res) : round(y1 / res) + 1, round(x / res)] = 100
    return cells, GridInfo(resolution_m=res, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)


def family(name: str, **categories: str) -> MissionView:
    spec = load_mission(f"missions/family_{name}.yaml", categories)
    dfa = compile_ltlf(mission_formula(spec), tuple(spec.atoms))
    return MissionView(dfa, dfa.initial, dict(spec.atoms))


def monitor_of(mission: MissionView) -> MissionModel:
    """The mission monitor on the same automaton (dwells as declared)."""
    props = {a: Proposition(a, mission.category(a), mission.dwell_s(a)) for a in mission.atom_specs}
    return MissionModel("m", mission.dfa, props, R_VISIT, blocking_states(mission.dfa))


def geometry_at(
    xy: tuple[float, float], room: tuple[np.ndarray, GridInfo] | None = None
) -> PlanningGeometry:
    cells, info = room if room is not None else open_room()
    return PlanningGeometry(cells, info, xy, SETTINGS)


def brute_force(
    mission: MissionView,
    objects: Sequence[ObjectNode],
    robot: tuple[float, float],
    room: tuple[np.ndarray, GridInfo] | None = None,
    max_visits: int = 4,
) -> float:
    """The cheapest accepted sequence of visits (each object at most once, each stay any
    of its category's dwells), judged by stepping the mission monitor itself."""
    model = monitor_of(mission)
    scene = [SceneObject(o.category, o.x_m, o.y_m) for o in objects]
    dt = SETTINGS.clock.dt_s
    best = math.inf
    for n in range(1, max_visits + 1):
        for seq in itertools.permutations(range(len(objects)), n):
            levels = [
                sorted(
                    {
                        mission.dwell_s(a)
                        for a in mission.dfa.atoms
                        if mission.category(a) == objects[j].category
                    }
                )
                for j in seq
            ]
            for stays in itertools.product(*levels):
                cost = _run(mission, model, objects, scene, robot, seq, stays, dt, room)
                best = min(best, cost)
    return best


def _run(  # type: ignore[no-untyped-def]
    mission, model, objects, scene, robot, seq, stays, dt, room
) -> float:
    state = model.initial_state()
    here = robot
    cost = 0.0
    for k, (j, stay) in enumerate(zip(seq, stays, strict=True)):
        q = state.dfa_state
        discs = forbidden_regions(mission, q, objects, SETTINGS)
        geometry = geometry_at(here, room)
        spot = target_spot(geometry, objects[j], SETTINGS)
        if spot is None or any(math.hypot(spot[0] - x, spot[1] - y) < r for x, y, r in discs):
            return math.inf
        d = float(geometry.distance_step_avoiding(np.array([spot]), discs)[0][0])
        if not math.isfinite(d):
            return math.inf
        cost += d / SPEED + planned_dwell_s(stay, SETTINGS)
        t = 0.0
        while True:
            state = model.step(state, spot[0], spot[1], scene, dt, 0.0)
            if t + 1e-6 >= stay or state.done:
                break
            t += dt
        if state.status == "violated":
            return math.inf
        if state.status == "accepted":
            return cost if k == len(seq) - 1 else math.inf
        state = model.step(state, 1e6, 1e6, scene, dt, 0.0)
        here = spot
    return math.inf


CASES = {
    "sequential": (
        family("sequential", a="fridge", b="bed", c="sink"),
        [
            obj(1, "fridge", 7.5, 1.0),
            obj(2, "fridge", 2.0, 5.0),
            obj(3, "bed", 4.5, 3.0),
            obj(4, "sink", 8.0, 5.0),
            obj(5, "sink", 1.0, 1.0),
        ],
    ),
    "conjunctive": (
        family("conjunctive", a="fridge", b="bed", c="sink", d="sofa"),
        [
            obj(1, "fridge", 7.5, 1.0),
            obj(2, "bed", 1.5, 4.5),
            obj(3, "sink", 4.0, 1.0),
            obj(4, "sofa", 5.0, 5.0),
        ],
    ),
    "disjunctive": (
        family("disjunctive", a="fridge", b="bed", c="sink", d="sofa"),
        [
            obj(1, "fridge", 7.5, 1.0),
            obj(2, "bed", 7.5, 5.0),
            obj(3, "sink", 2.5, 1.5),
            obj(4, "sofa", 4.0, 4.5),
        ],
    ),
    "avoidance": (
        family("avoidance", a="fridge", b="bed", c="sofa"),
        [
            obj(1, "fridge", 6.0, 1.0),
            obj(2, "fridge", 2.0, 4.5),
            obj(3, "bed", 7.5, 4.5),
            obj(4, "sofa", 4.5, 3.0),
        ],
    ),
}


@pytest.mark.parametrize("name", sorted(CASES))
def test_the_tour_is_the_cheapest_order_of_all(name: str) -> None:
    mission, objects = CASES[name]
    robot = (1.0, 2.5)
    tour = plan_tour(mission, objects, geometry_at(robot), SETTINGS)
    assert tour is not None
    assert tour.cost_s == pytest.approx(brute_force(mission, objects, robot), rel=1e-6)


def test_the_disjunction_takes_the_branch_that_is_there() -> None:
    mission = family("disjunctive", a="fridge", b="bed", c="sink", d="sofa")
    # d (sofa) is absent: only a then b, never near c, satisfies the mission.
    objects = [obj(1, "fridge", 7.5, 1.0), obj(2, "bed", 7.5, 5.0), obj(3, "sink", 2.0, 2.5)]
    tour = plan_tour(mission, objects, geometry_at((1.0, 4.0)), SETTINGS)
    assert tour is not None
    assert [v.obj.category for v in tour.visits] == ["fridge", "bed"]


def test_forbidden_regions_are_never_entered() -> None:
    mission = family("avoidance", a="fridge", b="bed", c="sofa")
    # The sofa stands on the straight line from the robot to the fridge.
    objects = [obj(1, "fridge", 7.0, 3.0), obj(2, "bed", 7.0, 5.5), obj(3, "sofa", 4.0, 3.0)]
    robot = (1.0, 3.0)
    geometry = geometry_at(robot)
    tour = plan_tour(mission, objects, geometry, SETTINGS)
    assert tour is not None and [v.obj.category for v in tour.visits] == ["fridge", "bed"]
    discs = forbidden_regions(mission, mission.state, objects, SETTINGS)
    assert discs and tour.visits[0].distance_m > math.dist(robot, tour.visits[0].spot) + 0.5
    here = robot
    for visit in tour.visits:
        path = geometry_at(here).path_to(*visit.spot, discs)
        assert path is not None
        gaps = np.hypot(path[:, 0] - 4.0, path[:, 1] - 3.0)
        assert gaps.min() > R_VISIT
        assert all(math.hypot(visit.spot[0] - x, visit.spot[1] - y) >= r for x, y, r in discs)
        here = visit.spot


def test_a_mission_it_cannot_satisfy_is_reported() -> None:
    mission = family("avoidance", a="fridge", b="bed", c="sofa")
    # A wall with one gap at the top, and the sofa in the gap: the bed is out of reach.
    room = open_room(wall=(5.0, 0.0, 4.5))
    objects = [obj(1, "fridge", 2.0, 1.0), obj(2, "bed", 8.0, 1.0), obj(3, "sofa", 5.0, 5.2)]
    assert plan_tour(mission, objects, geometry_at((1.0, 3.0), room), SETTINGS) is None
    # Without the sofa in the way it is the tour through the gap.
    moved = [*objects[:2], obj(3, "sofa", 2.0, 5.0)]
    assert plan_tour(mission, moved, geometry_at((1.0, 3.0), room), SETTINGS) is not None
    # A category absent from the scene graph.
    assert plan_tour(mission, objects[:1], geometry_at((1.0, 3.0)), SETTINGS) is None


def test_a_spot_near_another_category_counts_it_too() -> None:
    # F(a & F b) & G !c with c right next to the only a: standing at a is within r_visit
    # of c's disc, so there is no tour.
    dfa = compile_ltlf("F(a & F b) & G !c")
    atoms = {
        "a": AtomSpec(object="fridge", dwell_s=5.0),
        "b": AtomSpec(object="bed", dwell_s=5.0),
        "c": AtomSpec(object="sofa", dwell_s=0.0),
    }
    mission = MissionView(dfa, dfa.initial, atoms)
    objects = [obj(1, "fridge", 4.0, 3.0), obj(2, "bed", 7.0, 3.0), obj(3, "sofa", 4.0, 3.6)]
    assert plan_tour(mission, objects, geometry_at((1.0, 3.0)), SETTINGS) is None

"""The smallest worlds the baseline strategies' tests need: a known open room, a few
objects, a mission view built from a formula."""

from __future__ import annotations

import numpy as np

from common.ltlf.compiler import compile_ltlf
from common.ltlf.dfa import StateId, step
from common.msgs import AtomSpec, GridInfo, ObjectNode, Pose2D, RoomNode
from common.settings import Settings
from services.planner.geometry import PlanningGeometry
from services.planner.strategies.base import PlanDecision, Strategy
from services.planner.world_model import MissionView, PlanningInputs

SETTINGS = Settings()


def obj(i: int, category: str, x: float, y: float, c: float = 0.9) -> ObjectNode:
    return ObjectNode(object_id=i, category=category, x_m=x, y_m=y, confidence=c, times_seen=1)


def room(i: int, room_type: str, x: float, y: float) -> RoomNode:
    return RoomNode(room_id=i, room_type=room_type, x_m=x, y_m=y, extent_m=2.0, n_keyframes=3)


def open_room(width_m: float = 9.0, height_m: float = 6.0) -> tuple[np.ndarray, GridInfo]:
    """A known, empty room with walls around it."""
    res = 0.05
    cols, rows = round(width_m / res) + 2, round(height_m / res) + 2
    cells = np.zeros((rows, cols), np.int8)
    cells[0, :] = cells[-1, :] = cells[:, 0] = cells[:, -1] = 100
    return cells, GridInfo(resolution_m=res, origin_x_m=0.0, origin_y_m=0.0, rows=rows, cols=cols)


def mission(
    formula: str,
    categories: dict[str, str],
    dwell: dict[str, float] | None = None,
    state: StateId | None = None,
) -> MissionView:
    """The view of ``formula`` with atom -> category (dwell 5 s unless given)."""
    dfa = compile_ltlf(formula, tuple(categories))
    dwell = dwell or {}
    atoms = {a: AtomSpec(object=c, dwell_s=dwell.get(a, 5.0)) for a, c in categories.items()}
    return MissionView(dfa, dfa.initial if state is None else state, atoms)


def after(view: MissionView, *symbols: frozenset[str]) -> MissionView:
    """The same mission in the state reached through ``symbols``."""
    q = view.state
    for symbol in symbols:
        q = step(view.dfa, q, symbol)
    return MissionView(view.dfa, q, view.atom_specs)


def stage(
    view: MissionView | None,
    objects: tuple[ObjectNode, ...] = (),
    frontiers: tuple[tuple[float, float], ...] = ((8.5, 3.0),),
    robot: tuple[float, float] = (1.0, 3.0),
    related: dict[str, tuple[str, ...]] | None = None,
    rooms: tuple[RoomNode, ...] = (),
) -> PlanningInputs:
    cells, info = open_room()
    return PlanningInputs(
        pose=Pose2D(x_m=robot[0], y_m=robot[1], yaw_rad=0.0),
        cells=cells,
        info=info,
        frontiers_xy_m=np.array(frontiers, dtype=np.float64).reshape(-1, 2),
        objects=objects,
        rooms=rooms,
        related=related or {},
        mission=view,
    )


def decide(strategy: Strategy, inputs: PlanningInputs) -> PlanDecision:
    geometry = PlanningGeometry(inputs.cells, inputs.info, inputs.robot_xy_m, SETTINGS)
    return strategy.decide(inputs, geometry, SETTINGS)

"""What the planner knows at a planning stage t_k (paper §IV): the robot pose p_k, the
occupancy layer M_k, the frontiers, the objects and rooms of S_k, and the mission
automaton A_φ with its state q_k. Pure: built from decoded messages by the node."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from common.ltlf.dfa import Dfa, StateId
from common.msgs import AtomSpec, GridInfo, ObjectNode, Pose2D, RoomNode


@dataclass(frozen=True)
class MissionView:
    """The automaton, the current state q_k, and each atom's category and dwell τ [s]."""

    dfa: Dfa
    state: StateId
    atom_specs: dict[str, AtomSpec]

    def category(self, atom: str) -> str:
        spec = self.atom_specs.get(atom)
        return spec.object if spec is not None else atom

    def dwell_s(self, atom: str) -> float:
        spec = self.atom_specs.get(atom)
        return float(spec.dwell_s or 0.0) if spec is not None else 0.0


@dataclass(frozen=True)
class PlanningInputs:
    """One planning stage's inputs. ``cells`` is the int8 grid (-1/0/100) of ``info``;
    ``frontiers_xy_m`` the (N, 2) frontier waypoints."""

    pose: Pose2D
    cells: npt.NDArray[np.int8]
    info: GridInfo
    frontiers_xy_m: npt.NDArray[np.float64]
    objects: tuple[ObjectNode, ...] = ()
    rooms: tuple[RoomNode, ...] = ()
    related: dict[str, tuple[str, ...]] = field(default_factory=dict)
    mission: MissionView | None = None

    @property
    def robot_xy_m(self) -> tuple[float, float]:
        return (self.pose.x_m, self.pose.y_m)

"""Mission monitoring (paper §IV-B and §V "Mission monitoring"): q_{k+1} = δ(q_k, σ_k).

Propositions ℓ^λ_τ: atom ``x`` on category λ with dwell τ is true at step k when the
robot has stayed within r_visit (0.75 m) of one or more instances of λ (of the footprint
when the object carries one: a bed is visited from beside it) without
interruption for at least τ seconds. The stay is timed from the first step found in
range (it starts at 0 s and grows by ``dt_s`` per step in range); leaving range resets
it; a dwell τ > 0 is credited after τ + ``dwell_margin_s`` (2 s: the stay must also
last τ at the true object, whose range the robot enters a little later than the
estimate's). τ = 0 makes the atom true on entry, which is how constraints such as ``G !sofa``
are violated at once. τ comes from :func:`common.ltlf.mission_file.atom_dwell_s`: the
file's ``dwell_s``, else τ_visit (5 s) if the atom occurs positively in the formula's
negation normal form, else 0 (it only occurs negated).

The objects are whatever the caller believes: the estimated scene graph for the robot,
the ground-truth objects for the benchmark's judge (same code, same verdicts).

Beyond the paper, *verify before credit* (``confirm_at`` set, the ``coexplore_verified``
method): each object carries its existence belief (``common/scene/existence.py``); the
stay is timed near any instance as before, but an atom is credited only while an
instance in range is confirmed (belief >= ``confirm_at``). A doubted object therefore
neither satisfies nor violates the mission (the planner still keeps away from a doubted
forbidden object). ``MissionState.credits`` names, per atom in range, the object and its
belief, so a user sees why the robot believes what it believes.

Status after each step:

- ``violated``: q is blocking (no path to acceptance: the rejecting sink of the
  minimal DFA), "violated forever";
- ``accepted``: q is accepting. The prefix satisfies the mission if it ended now, and
  the episode ends here: even when q is not an accepting sink (``G !sofa`` still binds
  in ``F bed & G !sofa``), the monitor stops at the first acceptance;
- ``running``: otherwise.

Beyond the paper, *credit on a walk-up* (``walk_up`` given to :meth:`MissionModel.step`,
the ``coexplore_verified`` method with ``verification.credit_walk_up``): an atom the
mission needs true is credited only from an object the robot could walk up to on its map
without a detour (``common/grid/approach.py``); near by distance through a wall is no
visit. Negated atoms keep distance alone; the judge, which has the house's walls, is
given no such test.

Both verdicts latch: later steps leave the state unchanged. Before the first step the
status is ``running`` whatever q0 is (the empty trace is "before the first
observation").
"""

from __future__ import annotations

import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any, Literal

import numpy as np

from common.ltlf.analysis import INF, blocking_states, distance_to_accept
from common.ltlf.compiler import compile_ltlf
from common.ltlf.dfa import Dfa, StateId, step
from common.ltlf.mission_file import atom_dwell_s, mission_formula, one_object_symbols
from common.ltlf.params import MissionParams
from common.ltlf.semantics import atom_polarity
from common.msgs import AtomCredit, DfaTransition, Header, MissionSpec, MissionState
from common.polygon import polygon_distances
from common.world.judge import normalise_category

MonitorStatus = Literal["running", "accepted", "violated", "infeasible"]
#: Slack on dwell comparisons [s]: 50 steps of 0.1 s add up to 4.999999999999998 s.
_DWELL_EPS_S = 1e-6
#: Relative and absolute margin [m] of the bounding-box test of ``SceneObject.within``.
_BOUND_GUARD = 1e-9


@dataclass(frozen=True)
class Proposition:
    """ℓ^λ_τ: be within r_visit of a ``category`` instance for ``dwell_s`` seconds."""

    atom: str
    category: str
    dwell_s: float


@dataclass(frozen=True)
class SceneObject:
    """An object instance the monitor may see: its category, map position [m] and, when
    known, its footprint polygon [m] (the distance is then to the footprint)."""

    category: str
    x_m: float
    y_m: float
    footprint: tuple[tuple[float, float], ...] = ()
    #: The prototype's id (-1: none, e.g. a true object) and its existence belief.
    object_id: int = -1
    belief: float = 1.0
    #: Where the camera saw it from [m] (``ObjectNode.seen_from_xy_m``; empty: unknown).
    seen_from: tuple[tuple[float, float], ...] = ()

    def distance_to(self, x_m: float, y_m: float) -> float:
        """Planar distance [m] from (x, y) to the object (its footprint when known)."""
        if self.footprint:
            point = np.array([[x_m, y_m]], dtype=np.float64)
            return float(polygon_distances(point, self.footprint)[0])
        return math.hypot(self.x_m - x_m, self.y_m - y_m)

    def within(self, x_m: float, y_m: float, radius_m: float) -> bool:
        """``distance_to(x_m, y_m) <= radius_m``, without measuring the footprint when its
        bounding box is already farther than the radius along an axis (a lower bound of
        the distance, with a margin far above rounding)."""
        if self.footprint:
            x0, x1, y0, y1 = self._bounds
            slack = radius_m * (1.0 + _BOUND_GUARD) + _BOUND_GUARD
            if x_m < x0 - slack or x_m > x1 + slack or y_m < y0 - slack or y_m > y1 + slack:
                return False
        return self.distance_to(x_m, y_m) <= radius_m

    @cached_property
    def _bounds(self) -> tuple[float, float, float, float]:
        """The footprint's bounding box (x0, x1, y0, y1) [m], taken once per object."""
        xs = [px for px, _ in self.footprint]
        ys = [py for _, py in self.footprint]
        return min(xs), max(xs), min(ys), max(ys)


#: Whether the robot at (x, y) [m] could walk up to an object on its map without a
#: detour (``common/grid/approach.py``).
WalkUpTest = Callable[[float, float, SceneObject], bool]


@dataclass(frozen=True)
class MonitorState:
    """Everything the monitor remembers; :meth:`to_dict` / :meth:`from_dict` persist it.

    ``stay_s[atom]`` is how long the robot has been in range of the atom's category in
    the current stay (absent when out of range).
    """

    dfa_state: StateId
    status: MonitorStatus = "running"
    true_atoms: tuple[str, ...] = ()
    stay_s: Mapping[str, float] = field(default_factory=dict)
    history: tuple[DfaTransition, ...] = ()
    steps: int = 0
    stamp_s: float | None = None
    #: Why the status is final, for people (empty while running).
    reason: str = ""
    #: Per atom in range at the last step: the object, its belief, whether credited.
    credits: tuple[AtomCredit, ...] = ()

    @property
    def done(self) -> bool:
        return self.status != "running"

    def to_dict(self) -> dict[str, Any]:
        return {
            "dfa_state": self.dfa_state,
            "status": self.status,
            "true_atoms": list(self.true_atoms),
            "stay_s": dict(self.stay_s),
            "history": [t.model_dump(mode="json") for t in self.history],
            "steps": self.steps,
            "stamp_s": self.stamp_s,
            "reason": self.reason,
            "credits": [c.model_dump(mode="json") for c in self.credits],
        }

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> MonitorState:
        status = data["status"]
        if status not in ("running", "accepted", "violated", "infeasible"):
            raise ValueError(f"unknown monitor status {status!r}")
        return cls(
            dfa_state=int(data["dfa_state"]),
            status=status,
            true_atoms=tuple(str(a) for a in data["true_atoms"]),
            stay_s={str(k): float(v) for k, v in data["stay_s"].items()},
            history=tuple(DfaTransition.model_validate(t) for t in data["history"]),
            steps=int(data["steps"]),
            stamp_s=None if data["stamp_s"] is None else float(data["stamp_s"]),
            reason=str(data.get("reason", "")),
            credits=tuple(AtomCredit.model_validate(c) for c in data.get("credits", ())),
        )


@dataclass(frozen=True)
class MissionModel:
    """The fixed part of a monitored mission: its automaton and its propositions."""

    name: str
    dfa: Dfa
    propositions: Mapping[str, Proposition]
    r_visit_m: float
    blocking: frozenset[StateId]
    #: The symbols of a robot near one object category at a time (for the analysis).
    symbols: tuple[frozenset[str], ...] = ()
    #: Verify before credit: the belief an object in range needs (None: the paper's rule).
    confirm_at: float | None = None
    #: Verify before credit: the radius [m] within which the ``positive_atoms`` are
    #: credited (``VerificationParams.credit_margin_m``; None: r_visit, the paper's).
    credit_radius_m: float | None = None
    #: The atoms that occur only positively in the mission (the NNF of its formula).
    positive_atoms: frozenset[str] = frozenset()

    @classmethod
    def from_spec(
        cls,
        spec: MissionSpec,
        params: MissionParams,
        confirm_at: float | None = None,
        credit_radius_m: float | None = None,
    ) -> MissionModel:
        """Compile the mission (ValueError / LtlfSyntaxError on a bad formula)."""
        formula = mission_formula(spec)
        dfa = compile_ltlf(formula, tuple(spec.atoms), limits=params.compile_limits)
        polarity = atom_polarity(formula)
        strict = credit_radius_m is not None and credit_radius_m < params.r_visit_m
        dwell = atom_dwell_s(spec, params.tau_visit_s)
        margin = params.dwell_margin_s
        props = {
            atom: Proposition(
                atom,
                normalise_category(a.object),
                dwell[atom] + margin if dwell[atom] > 0 else 0.0,
            )
            for atom, a in spec.atoms.items()
        }
        return cls(
            spec.name,
            dfa,
            props,
            params.r_visit_m,
            blocking_states(dfa),
            one_object_symbols(spec, dwell),
            confirm_at,
            credit_radius_m if strict else None,
            frozenset(a for a, (pos, neg) in polarity.items() if pos and not neg),
        )

    def infeasible(
        self, q: StateId, mapped_categories: Iterable[str], frontiers_remain: bool
    ) -> bool:
        """Paper §V: the mission is infeasible when no frontier remains and a search over
        the automaton restricted to the categories already mapped finds no way to
        complete it (an atom on an unmapped category can only be false)."""
        if frontiers_remain:
            return False
        mapped = {normalise_category(c) for c in mapped_categories}
        allowed = [a for a, p in self.propositions.items() if p.category in mapped]
        r = distance_to_accept(self.dfa, allowed=allowed, symbols=self.symbols or None)
        return r[q] == INF

    def initial_state(self) -> MonitorState:
        return MonitorState(dfa_state=self.dfa.initial)

    def in_range(self, x_m: float, y_m: float, objects: Iterable[SceneObject]) -> set[str]:
        """Categories with an instance within r_visit of (x_m, y_m)."""
        return set(self.nearby(x_m, y_m, objects))

    def nearby(
        self,
        x_m: float,
        y_m: float,
        objects: Iterable[SceneObject],
        radius_m: float | None = None,
        walk_up: WalkUpTest | None = None,
    ) -> dict[str, SceneObject]:
        """Per category with an instance within ``radius_m`` (default r_visit) of (x_m,
        y_m), and one the robot could ``walk_up`` to when given, the instance of highest
        belief among them (the first of equals)."""
        radius = self.r_visit_m if radius_m is None else radius_m
        wanted = {p.category for p in self.propositions.values()}
        near: dict[str, SceneObject] = {}
        for obj in objects:
            category = normalise_category(obj.category)
            if category not in wanted:
                continue
            best = near.get(category)
            if best is not None and best.belief >= obj.belief:
                continue
            if obj.within(x_m, y_m, radius) and (walk_up is None or walk_up(x_m, y_m, obj)):
                near[category] = obj
        return near

    def credited(self, obj: SceneObject) -> bool:
        """Whether an object in range may make its atoms true (verify before credit)."""
        return self.confirm_at is None or obj.belief >= self.confirm_at

    def status_of(self, q: StateId) -> MonitorStatus:
        if q in self.blocking:
            return "violated"
        if q in self.dfa.accepting:
            return "accepted"
        return "running"

    def step(
        self,
        state: MonitorState,
        x_m: float,
        y_m: float,
        objects: Iterable[SceneObject],
        dt_s: float,
        stamp_s: float,
        walk_up: WalkUpTest | None = None,
    ) -> MonitorState:
        """One monitor step with the robot at (x_m, y_m) seeing ``objects``; the atoms the
        mission needs true only from objects it could ``walk_up`` to, when given."""
        if state.done:
            return state
        objects = list(objects)
        near = self.nearby(x_m, y_m, objects)
        strict = near
        if self.positive_atoms and (self.credit_radius_m is not None or walk_up is not None):
            strict = self.nearby(x_m, y_m, objects, self.credit_radius_m, walk_up)
        stay: dict[str, float] = {}
        true: list[str] = []
        credits: list[AtomCredit] = []
        for atom, prop in self.propositions.items():
            obj = (strict if atom in self.positive_atoms else near).get(prop.category)
            if obj is None:
                continue
            previous = state.stay_s.get(atom)
            stay[atom] = 0.0 if previous is None else previous + dt_s
            ok = self.credited(obj)
            credits.append(
                AtomCredit(
                    atom=atom,
                    object_id=obj.object_id,
                    belief=min(1.0, max(0.0, obj.belief)),
                    credited=ok,
                )
            )
            if ok and stay[atom] + _DWELL_EPS_S >= prop.dwell_s:
                true.append(atom)
        q = step(self.dfa, state.dfa_state, frozenset(true))
        history = state.history
        if q != state.dfa_state:
            transition = DfaTransition(
                stamp_s=stamp_s, source=state.dfa_state, target=q, true_atoms=tuple(true)
            )
            history = (*history, transition)
        status = self.status_of(q)
        reason = ""
        if status == "accepted":
            reason = f"accepted at {stamp_s:.1f} s"
        elif status == "violated":
            reason = f"violated at {stamp_s:.1f} s ({'+'.join(true) or 'no atom'} true)"
        return replace(
            state,
            dfa_state=q,
            status=status,
            reason=reason,
            true_atoms=tuple(true),
            stay_s=stay,
            history=history,
            steps=state.steps + 1,
            stamp_s=stamp_s,
            credits=tuple(credits),
        )

    def dwell_progress_s(self, state: MonitorState) -> dict[str, float]:
        """Per atom, the time spent so far towards its dwell (capped at the dwell)."""
        return {
            atom: min(state.stay_s.get(atom, 0.0), prop.dwell_s)
            for atom, prop in self.propositions.items()
        }

    def to_msg(self, state: MonitorState, header: Header) -> MissionState:
        """The ``mission/state`` message."""
        return MissionState(
            header=header,
            mission_name=self.name,
            dfa_state=state.dfa_state,
            status=state.status,
            reason=state.reason,
            true_atoms=state.true_atoms,
            dwell_progress_s=self.dwell_progress_s(state),
            history=state.history,
            credits=state.credits,
        )


class MissionMonitor:
    """A :class:`MissionModel` with its current :class:`MonitorState` (no I/O)."""

    def __init__(self, model: MissionModel, state: MonitorState | None = None) -> None:
        self.model = model
        self.state = state if state is not None else model.initial_state()

    @classmethod
    def from_spec(
        cls,
        spec: MissionSpec,
        params: MissionParams,
        confirm_at: float | None = None,
        credit_radius_m: float | None = None,
    ) -> MissionMonitor:
        return cls(MissionModel.from_spec(spec, params, confirm_at, credit_radius_m))

    def step(
        self,
        x_m: float,
        y_m: float,
        objects: Iterable[SceneObject | tuple[str, float, float]],
        dt_s: float,
        stamp_s: float,
        walk_up: WalkUpTest | None = None,
    ) -> MonitorState:
        objs = [o if isinstance(o, SceneObject) else SceneObject(*o) for o in objects]
        self.state = self.model.step(self.state, x_m, y_m, objs, dt_s, stamp_s, walk_up)
        return self.state

    def declare_infeasible(self, reason: str = "") -> bool:
        """Latch ``infeasible`` on a running mission (the planner has nothing left to do)."""
        if self.state.status != "running":
            return False
        self.state = replace(self.state, status="infeasible", reason=reason)
        return True

    def check_infeasible(self, mapped_categories: Iterable[str], frontiers_remain: bool) -> bool:
        """Latch ``infeasible`` on a running mission that can no longer be completed."""
        mapped = {normalise_category(c) for c in mapped_categories}
        if self.state.status == "running" and self.model.infeasible(
            self.state.dfa_state, mapped, frontiers_remain
        ):
            missing = sorted({p.category for p in self.model.propositions.values()} - mapped)
            reason = "explored everything; no way to finish with the objects found"
            if missing:
                reason += " (never found: " + ", ".join(missing) + ")"
            self.state = replace(self.state, status="infeasible", reason=reason)
            return True
        return False

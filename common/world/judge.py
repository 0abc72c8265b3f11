"""The ground-truth judge of an episode (paper §VI "Setup" and "Metrics": "Success and
errors are measured against the ground-truth object positions, while the execution plans
over the estimates").

It never reads the robot's belief to decide success. From the house's true objects and
the robot's true pose at every tick it builds the **true trace**: atom ℓ^λ_τ holds at
tick t when the robot has stayed within r_visit of the *footprint* of one true instance
of λ, with no wall between it and the instance (:mod:`common.world.sight`), for at least
τ seconds without leaving it (the stay starts at 0 s on the first tick
in range and grows by dt per tick, as in the monitor; τ = 0: within r_visit now). The
formula is evaluated on that finite trace with the trace semantics
(:func:`common.ltlf.semantics.holds`), not with the automaton.

The robot's belief is read only to explain an outcome (the failure causes of Table I),
each computed exactly as stated:

- ``expl``: a category that occurs positively in φ and has a true instance in the house
  was never detected: no prototype of it ends within ``detect_radius_m`` (2.5 m, the
  merge radius) of the footprint of a true instance;
- ``seq``: the robot believed a DFA transition whose true atoms the true trace does not
  hold within ``credit_window_s`` of it (a hallucinated or misplaced object, a dwell cut
  short, an order broken);
- ``avoid``: the true run of the automaton entered a state from which φ cannot be
  satisfied any more (in the families: a negated proposition became true);
- ``false_accept``: the robot reported ACCEPTED, the true trace does not satisfy φ;
- ``missed``: the true trace satisfies φ, the robot did not report ACCEPTED;
- ``false_infeasible``: the robot reported INFEASIBLE although, from the true state at the
  end, φ could still be satisfied with the categories present in the house;
- ``stuck``: the robot stood still (within ``still_radius_m``) for ``stuck_s`` (30 s) or
  more without the stay ending in a believed transition (a dwell), and did not succeed.

Pure; lengths in metres, times in seconds.
"""

from __future__ import annotations

import functools
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from common.ltlf.analysis import INF, blocking_states, distance_to_accept
from common.ltlf.compiler import compile_ltlf
from common.ltlf.dfa import Dfa, step
from common.ltlf.semantics import atom_polarity, holds
from common.ltlf.syntax import Formula, Next, WeakNext
from common.msgs import AtomSpec, DfaTransition
from common.polygon import polygon_distances
from common.world.sight import Walls

Symbol = frozenset[str]
Point = tuple[float, float]

#: Slack on dwell comparisons [s] (as the monitor: 50 x 0.1 s is 4.999999999999998 s).
_DWELL_EPS_S = 1e-6


@functools.lru_cache(maxsize=4096)
def normalise_category(category: str) -> str:
    """Lower case, single spaces: "Dining  Table" -> "dining table" (the judge and the
    mission monitor compare categories the same way)."""
    return " ".join(category.split()).lower()


@dataclass(frozen=True)
class TrueObject:
    """A true object instance: its category, footprint polygon [m] and centre [m] (the
    end of the line of sight that a wall must not cross; None: not checked)."""

    category: str
    footprint: tuple[Point, ...]
    centre: Point | None = None


@dataclass(frozen=True)
class EstimatedObject:
    """A prototype of the robot's scene graph at the end (only for ``expl``)."""

    category: str
    x_m: float
    y_m: float


@dataclass(frozen=True)
class JudgeParams:
    """The judge's thresholds (see the module docstring)."""

    r_visit_m: float = 0.75
    detect_radius_m: float = 2.5
    credit_window_s: float = 0.5
    still_radius_m: float = 0.25
    stuck_s: float = 30.0


def true_trace(
    objects: Sequence[TrueObject],
    xy_m: npt.NDArray[np.float64],
    atoms: Mapping[str, AtomSpec],
    dt_s: float,
    r_visit_m: float,
    walls: Walls | None = None,
) -> list[Symbol]:
    """The true trace: per tick (rows of ``xy_m``, (T, 2)), the atoms that hold.

    ``atoms`` carry their category and effective dwell τ [s] (``DfaMsg.atom_specs``).
    With ``walls``, a pose is in range of an instance only if no wall stands between it
    and the instance's centre (:mod:`common.world.sight`)."""
    xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
    n = xy.shape[0]
    # Per instance, the length [ticks] of the current stay in range at each tick.
    stays_by_category: dict[str, list[npt.NDArray[np.int64]]] = {}
    wanted = {normalise_category(a.object) for a in atoms.values()}
    for obj in objects:
        category = normalise_category(obj.category)
        if category not in wanted:
            continue
        near = polygon_distances(xy, obj.footprint) <= r_visit_m
        if walls is not None and obj.centre is not None and near.any():
            near[near] = walls.clear(xy[near], obj.centre)
        stays_by_category.setdefault(category, []).append(_run_lengths(near))
    columns: dict[str, npt.NDArray[np.bool_]] = {}
    for atom, spec in atoms.items():
        dwell = float(spec.dwell_s or 0.0)
        held = np.zeros(n, dtype=bool)
        for stay in stays_by_category.get(normalise_category(spec.object), []):
            # A stay of k ticks in range has lasted (k - 1) dt seconds.
            held |= (stay > 0) & ((stay - 1) * dt_s + _DWELL_EPS_S >= dwell)
        columns[atom] = held
    names = sorted(columns)
    if not names:
        return [frozenset()] * n
    matrix = np.stack([columns[a] for a in names], axis=1)
    return [frozenset(a for a, on in zip(names, row, strict=True) if on) for row in matrix]


def _run_lengths(mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.int64]:
    """At each index, how many consecutive True values end there (0 where False)."""
    out = np.zeros(mask.shape[0], dtype=np.int64)
    count = 0
    for i, on in enumerate(mask.tolist()):
        count = count + 1 if on else 0
        out[i] = count
    return out


def _has_next(f: Formula) -> bool:
    stack = [f]
    while stack:
        g = stack.pop()
        if isinstance(g, Next | WeakNext):
            return True
        stack.extend(getattr(g, name) for name in ("operand", "left", "right") if hasattr(g, name))
    return False


def compress(trace: Sequence[Symbol]) -> list[Symbol]:
    """Consecutive equal symbols collapsed into one (exact for formulas without X/WX:
    LTLf without next is stutter-invariant on finite traces)."""
    out: list[Symbol] = []
    for symbol in trace:
        if not out or out[-1] != symbol:
            out.append(symbol)
    return out


def satisfies(formula: Formula, trace: Sequence[Symbol]) -> bool:
    """Trace semantics of φ on the whole trace (stutter-compressed when φ has no next)."""
    return holds(formula, trace if _has_next(formula) else compress(trace))


@dataclass(frozen=True)
class Judgement:
    """What the ground truth says about one episode."""

    satisfied: bool
    #: Tick at which the true run first reached an accepting state (None: never).
    satisfied_tick: int | None
    #: The true run entered a state from which φ cannot be satisfied.
    violated: bool
    #: From the true state at the end, φ can still be satisfied with the categories
    #: present in the house.
    completable: bool
    #: Believed transitions the true trace does not credit.
    uncredited: tuple[DfaTransition, ...]
    #: Categories occurring positively in φ, present in the house, never detected.
    undetected: tuple[str, ...]
    #: Longest stand-still [s] that did not end in a believed transition.
    stuck_s: float
    #: Tick at which that stand-still began.
    stuck_since_tick: int | None
    #: First tick at which the robot had moved (None: it never moved).
    first_motion_tick: int | None


def judge(
    formula: Formula,
    atoms: Mapping[str, AtomSpec],
    objects: Sequence[TrueObject],
    xy_m: npt.NDArray[np.float64],
    dt_s: float,
    believed: Sequence[DfaTransition] = (),
    estimated: Iterable[EstimatedObject] = (),
    params: JudgeParams = JudgeParams(),
    dfa: Dfa | None = None,
    walls: Walls | None = None,
) -> Judgement:
    """Judge an episode whose true poses at ticks 0..T-1 are the rows of ``xy_m``
    (``walls``: see :func:`true_trace`)."""
    xy = np.asarray(xy_m, dtype=np.float64).reshape(-1, 2)
    trace = true_trace(objects, xy, atoms, dt_s, params.r_visit_m, walls)
    satisfied = satisfies(formula, trace)
    automaton = dfa if dfa is not None else compile_ltlf(formula, tuple(atoms))
    blocking = blocking_states(automaton)
    q = automaton.initial
    satisfied_tick: int | None = None
    violated = False
    for t, symbol in enumerate(trace):
        q = step(automaton, q, symbol)
        if satisfied_tick is None and q in automaton.accepting:
            satisfied_tick = t
        violated = violated or q in blocking
    present = {normalise_category(o.category) for o in objects}
    allowed = [a for a, spec in atoms.items() if normalise_category(spec.object) in present]
    completable = distance_to_accept(automaton, allowed=allowed)[q] != INF
    still_s, still_since, first_motion = _stand_still(xy, believed, dt_s, params)
    return Judgement(
        satisfied=satisfied,
        satisfied_tick=satisfied_tick,
        violated=violated,
        completable=completable,
        uncredited=_uncredited(trace, believed, dt_s, params.credit_window_s),
        undetected=_undetected(formula, atoms, objects, estimated, params.detect_radius_m),
        stuck_s=still_s,
        stuck_since_tick=still_since,
        first_motion_tick=first_motion,
    )


def _uncredited(
    trace: Sequence[Symbol],
    believed: Sequence[DfaTransition],
    dt_s: float,
    window_s: float,
) -> tuple[DfaTransition, ...]:
    out: list[DfaTransition] = []
    half = max(0, round(window_s / dt_s))
    for transition in believed:
        tick = round(transition.stamp_s / dt_s)
        lo, hi = max(0, tick - half), min(len(trace), tick + half + 1)
        seen: set[str] = set()
        for symbol in trace[lo:hi]:
            seen |= symbol
        if not set(transition.true_atoms) <= seen:
            out.append(transition)
    return tuple(out)


def _undetected(
    formula: Formula,
    atoms: Mapping[str, AtomSpec],
    objects: Sequence[TrueObject],
    estimated: Iterable[EstimatedObject],
    radius_m: float,
) -> tuple[str, ...]:
    needed = mission_categories(atoms, formula)
    protos = list(estimated)
    missing: list[str] = []
    for category in needed:
        instances = [o for o in objects if normalise_category(o.category) == category]
        if not instances:
            continue  # absent from the house: nothing to detect
        xy = np.array(
            [[p.x_m, p.y_m] for p in protos if normalise_category(p.category) == category],
            dtype=np.float64,
        ).reshape(-1, 2)
        found = xy.shape[0] > 0 and any(
            bool((polygon_distances(xy, o.footprint) <= radius_m).any()) for o in instances
        )
        if not found:
            missing.append(category)
    return tuple(missing)


def _stand_still(
    xy: npt.NDArray[np.float64],
    believed: Sequence[DfaTransition],
    dt_s: float,
    params: JudgeParams,
) -> tuple[float, int | None, int | None]:
    """(longest stand-still [s] not ending in a dwell, its first tick, first motion tick)."""
    n = xy.shape[0]
    first_motion: int | None = None
    if n:
        moved = np.hypot(xy[:, 0] - xy[0, 0], xy[:, 1] - xy[0, 1]) > 1e-6
        first_motion = int(np.argmax(moved)) if moved.any() else None
    transition_ticks = [round(t.stamp_s / dt_s) for t in believed]
    slack = max(1, round(1.0 / dt_s))
    best_s, best_start = 0.0, None
    start = 0
    for i in range(1, n + 1):
        leaves = i == n or np.hypot(*(xy[i] - xy[start])) > params.still_radius_m
        if not leaves:
            continue
        end = i - 1
        duration = (end - start) * dt_s
        is_dwell = any(abs(t - end) <= slack for t in transition_ticks)
        if duration > best_s and not is_dwell:
            best_s, best_start = duration, start
        start = i
    return best_s, best_start, first_motion


def causes(
    outcome: str, judgement: Judgement, params: JudgeParams = JudgeParams()
) -> tuple[str, ...]:
    """The failure causes of an episode with the robot's ``outcome`` (module docstring)."""
    out: list[str] = []
    if judgement.undetected:
        out.append("expl")
    if judgement.uncredited:
        out.append("seq")
    if judgement.violated:
        out.append("avoid")
    if outcome == "accepted" and not judgement.satisfied:
        out.append("false_accept")
    if judgement.satisfied and outcome != "accepted":
        out.append("missed")
    if outcome == "infeasible" and judgement.completable and not judgement.satisfied:
        out.append("false_infeasible")
    if not judgement.satisfied and judgement.stuck_s >= params.stuck_s:
        out.append("stuck")
    return tuple(out)


def mission_categories(atoms: Mapping[str, AtomSpec], formula: Formula) -> tuple[str, ...]:
    """The categories of the atoms that occur positively in φ (those to be found)."""
    polarity = atom_polarity(formula)
    positive = {
        normalise_category(s.object) for a, s in atoms.items() if polarity.get(a, (True,))[0]
    }
    return tuple(sorted(positive))

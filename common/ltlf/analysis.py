"""What the planner reads from the mission automaton (paper §IV-D, eqs. 7-8; §V).

- ``r(q)``: the fewest transitions from q to an accepting state (``inf`` if none).
- ``b(q)``: the number of distinct paths from q to acceptance. Paths are sequences of
  states (parallel guards between two states are one transition), self-loops are
  ignored, and a path ends at the first accepting state it reaches (the episode ends
  there), so ``b(q) = 1`` for q accepting and ``b(q) = Σ b(q')`` over the distinct
  successors q' ≠ q otherwise.
- Reachability "using propositions already instantiated in S_k": a transition is usable
  when some symbol satisfying its guard makes true only instantiated atoms (a
  transition that needs an unseen object is not; one that needs it to be absent is).
  Every function below takes ``allowed`` (the instantiated atoms; ``None`` = all).
- One object at a time: a symbol may make several atoms true (``F(a & F b)`` accepts
  ``[{a, b}]`` in one step), so on the literal automaton r(q0) of a sequence is 1 and
  b counts the shortcuts. With ``max_true=1`` only symbols with at most one true atom
  are used, the explicit assumption that the robot satisfies one proposition at a time
  (objects of different categories farther apart than 2 r_visit); r then counts the
  remaining propositions and b the branches of the mission, as eqs. 7-8 intend.
  ``symbols`` generalises this: only the listed symbols are used (e.g.
  :func:`common.ltlf.mission_file.one_object_symbols`, which knows that staying 5 s at
  the fridge also makes "near the fridge" true).
- Blocking states: no path to acceptance.

**Cycles.** The paper assumes automata that are acyclic up to self-loops; LTLf
missions such as ``G(a -> F b)`` are not. :func:`cyclic_components` reports the
strongly connected components with more than one state. ``r`` stays exact (shortest
paths do not care). ``b`` is computed on the condensation: a cyclic component counts
as one node, whose successors are the components its states lead to, and that counts
as accepting when it holds an accepting state. So b is finite and still counts the
distinct ways through the branching structure, but it no longer counts the ways
around a cycle (there are infinitely many).

**Verdicts** (Bauer, Leucker & Schallhart 2010): in a minimal DFA the states from which
every continuation is accepted merge into one accepting sink ("satisfied forever"), and
those from which none is merge into one rejecting sink ("violated forever", r = inf).
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Collection, Iterable
from dataclasses import dataclass
from typing import Literal

from common.ltlf.dfa import Dfa, Edge, StateId, Symbol, step

INF = math.inf
Verdict = Literal["satisfied", "violated", "currently_satisfied", "currently_violated"]


def edge_usable(
    dfa: Dfa,
    edge: Edge,
    allowed: Collection[str] | None = None,
    max_true: int | None = None,
    symbols: Collection[Symbol] | None = None,
) -> bool:
    """Whether some symbol with only ``allowed`` atoms true, at most ``max_true`` of them
    and among ``symbols`` when given, satisfies the guard."""
    if symbols is not None:
        return any(
            (allowed is None or s <= set(allowed))
            and (max_true is None or len(s & set(dfa.atoms)) <= max_true)
            and edge.matches(dfa.symbol_mask(s))
            for s in symbols
        )
    forbidden = [] if allowed is None else [i for i, a in enumerate(dfa.atoms) if a not in allowed]
    for cube in edge.cubes:
        if any(cube[i] == 1 for i in forbidden):
            continue
        if max_true is not None and sum(1 for v in cube if v == 1) > max_true:
            continue
        return True
    return False


def graph(
    dfa: Dfa,
    allowed: Collection[str] | None = None,
    max_true: int | None = None,
    symbols: Collection[Symbol] | None = None,
) -> tuple[tuple[StateId, ...], ...]:
    """Successor states of each state through usable transitions (self-loops included)."""
    return tuple(
        tuple(e.target for e in out if edge_usable(dfa, e, allowed, max_true, symbols))
        for out in dfa.edges
    )


def distance_to_accept(
    dfa: Dfa,
    allowed: Collection[str] | None = None,
    max_true: int | None = None,
    symbols: Collection[Symbol] | None = None,
) -> tuple[float, ...]:
    """r(q) for every state: fewest usable transitions to an accepting state (inf if none)."""
    preds: list[list[StateId]] = [[] for _ in dfa.states]
    for q, succ in enumerate(graph(dfa, allowed, max_true, symbols)):
        for t in succ:
            if t != q:
                preds[t].append(q)
    r: list[float] = [INF] * dfa.n_states
    queue: deque[StateId] = deque()
    for q in sorted(dfa.accepting):
        r[q] = 0
        queue.append(q)
    while queue:
        t = queue.popleft()
        for q in preds[t]:
            if r[q] == INF:
                r[q] = r[t] + 1
                queue.append(q)
    return tuple(r)


def _sccs(succ: tuple[tuple[StateId, ...], ...]) -> list[list[StateId]]:
    """Tarjan's strongly connected components, in reverse topological order."""
    index: dict[StateId, int] = {}
    low: dict[StateId, int] = {}
    on_stack: set[StateId] = set()
    stack: list[StateId] = []
    out: list[list[StateId]] = []
    counter = 0
    for root in range(len(succ)):
        if root in index:
            continue
        work: list[tuple[StateId, int]] = [(root, 0)]
        while work:
            v, i = work.pop()
            if i == 0:
                index[v] = low[v] = counter
                counter += 1
                stack.append(v)
                on_stack.add(v)
            recurse = False
            children = succ[v]
            while i < len(children):
                w = children[i]
                i += 1
                if w not in index:
                    work.append((v, i))
                    work.append((w, 0))
                    recurse = True
                    break
                if w in on_stack:
                    low[v] = min(low[v], index[w])
            if recurse:
                continue
            if low[v] == index[v]:
                comp = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    comp.append(w)
                    if w == v:
                        break
                out.append(sorted(comp))
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[v])
    return out


def cyclic_components(dfa: Dfa) -> tuple[frozenset[StateId], ...]:
    """Strongly connected components of more than one state (cycles beyond self-loops)."""
    comps = _sccs(graph(dfa))
    return tuple(sorted((frozenset(c) for c in comps if len(c) > 1), key=min))


def path_counts(
    dfa: Dfa,
    allowed: Collection[str] | None = None,
    max_true: int | None = None,
    symbols: Collection[Symbol] | None = None,
) -> tuple[int, ...]:
    """b(q) for every state (see the module docstring; 0 where acceptance is unreachable)."""
    succ = graph(dfa, allowed, max_true, symbols)
    comps = _sccs(succ)  # reverse topological: successors' components come first
    comp_of = {q: k for k, comp in enumerate(comps) for q in comp}
    b_comp: list[int] = [0] * len(comps)
    for k, comp in enumerate(comps):
        if any(q in dfa.accepting for q in comp):
            b_comp[k] = 1
            continue
        targets = {comp_of[t] for q in comp for t in succ[q]} - {k}
        b_comp[k] = sum(b_comp[t] for t in targets)
    return tuple(b_comp[comp_of[q]] for q in dfa.states)


def reachable(
    dfa: Dfa,
    q: StateId,
    allowed: Collection[str] | None = None,
    max_true: int | None = None,
    symbols: Collection[Symbol] | None = None,
) -> frozenset[StateId]:
    """States reachable from q (q included) through usable transitions."""
    succ = graph(dfa, allowed, max_true, symbols)
    seen = {q}
    queue = deque([q])
    while queue:
        s = queue.popleft()
        for t in succ[s]:
            if t not in seen:
                seen.add(t)
                queue.append(t)
    return frozenset(seen)


def blocking_states(
    dfa: Dfa,
    allowed: Collection[str] | None = None,
    max_true: int | None = None,
    symbols: Collection[Symbol] | None = None,
) -> frozenset[StateId]:
    """States with no usable path to acceptance (r = inf)."""
    r = distance_to_accept(dfa, allowed, max_true, symbols)
    return frozenset(q for q, d in enumerate(r) if d == INF)


def outgoing_atoms(dfa: Dfa, q: StateId) -> frozenset[str]:
    """Atoms that occur true in the guard of a transition leaving q (to another state).

    These are the propositions of the mission-advancement waypoints (paper §IV-C) and of
    the constraints that could be violated from q; :func:`successor` tells which is which.
    """
    found: set[str] = set()
    for e in dfa.edges[q]:
        if e.target == q:
            continue
        for cube in e.cubes:
            found.update(a for a, v in zip(dfa.atoms, cube, strict=True) if v == 1)
    return frozenset(found)


def successor(dfa: Dfa, q: StateId, true_atoms: Iterable[str]) -> StateId:
    """The state reached from q when exactly ``true_atoms`` hold (Q'(w) of eq. 8)."""
    return step(dfa, q, frozenset(true_atoms))


def forbidden_atoms(dfa: Dfa, q: StateId) -> frozenset[str]:
    """Atoms that, true alone, lead from the non-blocking state q to a blocking state."""
    blocking = blocking_states(dfa)
    if q in blocking:
        return frozenset()
    return frozenset(a for a in dfa.atoms if successor(dfa, q, (a,)) in blocking)


def accepting_sinks(dfa: Dfa) -> frozenset[StateId]:
    """Accepting states that every symbol keeps in place: "satisfied forever"."""
    return frozenset(q for q in dfa.accepting if all(e.target == q for e in dfa.edges[q]))


def verdict(dfa: Dfa, q: StateId) -> Verdict:
    """Four-valued verdict of the prefix that led to q."""
    if q in accepting_sinks(dfa):
        return "satisfied"
    if q in blocking_states(dfa):
        return "violated"
    return "currently_satisfied" if q in dfa.accepting else "currently_violated"


@dataclass(frozen=True)
class DfaAnalysis:
    """Everything above for one automaton and one set of instantiated atoms."""

    r: tuple[float, ...]
    b: tuple[int, ...]
    blocking: frozenset[StateId]
    cyclic: tuple[frozenset[StateId], ...]
    accepting_sinks: frozenset[StateId]
    outgoing: tuple[frozenset[str], ...]

    @property
    def acyclic(self) -> bool:
        return not self.cyclic


def analyse(
    dfa: Dfa,
    allowed: Collection[str] | None = None,
    max_true: int | None = None,
    symbols: Collection[Symbol] | None = None,
) -> DfaAnalysis:
    """r, b and blocking restricted to ``allowed``, ``max_true`` and ``symbols``; cycles,
    sinks and outgoing atoms of the whole automaton."""
    return DfaAnalysis(
        r=distance_to_accept(dfa, allowed, max_true, symbols),
        b=path_counts(dfa, allowed, max_true, symbols),
        blocking=blocking_states(dfa, allowed, max_true, symbols),
        cyclic=cyclic_components(dfa),
        accepting_sinks=accepting_sinks(dfa),
        outgoing=tuple(outgoing_atoms(dfa, q) for q in dfa.states),
    )

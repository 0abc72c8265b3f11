"""Finite-trace semantics of LTLf (De Giacomo & Vardi, IJCAI 2013; paper §IV-B).

A trace is a sequence of symbols, each the set of atoms true at that step
(``Symbol = frozenset[str]``). ``X`` is strong (false at the last step), ``WX`` weak
(true there); ``U`` is strong, ``R`` and ``W`` weak; ``F``/``U`` include the current step.

**Empty trace.** Every formula has a truth value on the empty trace, computed by
:func:`holds_on_empty` with classical negation: atoms, ``X``, ``F`` and ``U`` are false,
so ``!a``, ``true``, ``G f``, ``WX f``, ``f R g`` and ``f W g`` hold. This is the
convention of LTLf2DFA/MONA and lydia; on traces of length >= 1 it coincides with the
textbook non-empty semantics. For a monitor the empty trace is "before the first
observation", and the mission monitor only reports a verdict after its first step.

:func:`holds` evaluates a formula directly on a trace; it is the reference the DFA
compiler is tested against, not something the robot runs. Every function here walks the
formula with explicit stacks (no recursion on its depth).
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Sequence
from typing import TypeVar

from common.ltlf.syntax import (
    Always,
    And,
    Atom,
    Eventually,
    FalseF,
    Formula,
    Iff,
    Implies,
    Next,
    Not,
    Or,
    Release,
    TrueF,
    Until,
    WeakNext,
    WeakUntil,
    conjunction,
    disjunction,
)

Symbol = frozenset[str]
Trace = Sequence[Symbol]
K = TypeVar("K", bound=Hashable)
V = TypeVar("V")


def postorder(
    root: K,
    needs: Callable[[K], Sequence[K]],
    build: Callable[[K, Callable[[K], V]], V],
    key: Callable[[K], Hashable] = id,
) -> V:
    """Bottom-up evaluation without recursion: ``build(k, value_of)`` runs once per
    distinct ``key(k)`` (by default the object's identity) after every item of
    ``needs(k)`` has its value."""
    # Post-order of the distinct items: children before parents.
    order: list[K] = []
    seen: set[Hashable] = set()
    stack: list[tuple[K, bool]] = [(root, False)]
    while stack:
        item, done = stack.pop()
        if done:
            order.append(item)
            continue
        k = key(item)
        if k in seen:
            continue
        seen.add(k)
        stack.append((item, True))
        for child in needs(item):
            if key(child) not in seen:
                stack.append((child, False))
    values: dict[Hashable, V] = {}

    def value_of(item: K) -> V:
        return values[key(item)]

    for item in order:
        values[key(item)] = build(item, value_of)
    return values[key(root)]


def _children(f: Formula) -> Sequence[Formula]:
    return f.children()


def _empty_value(f: Formula, value: Callable[[Formula], bool]) -> bool:
    if isinstance(f, TrueF):
        return True
    if isinstance(f, FalseF | Atom | Next | Eventually | Until):
        return False
    if isinstance(f, WeakNext | Always | Release | WeakUntil):
        return True
    if isinstance(f, Not):
        return not value(f.operand)
    if isinstance(f, And):
        return all(value(g) for g in f.operands)
    if isinstance(f, Or):
        return any(value(g) for g in f.operands)
    if isinstance(f, Implies):
        return (not value(f.left)) or value(f.right)
    if isinstance(f, Iff):
        return value(f.left) == value(f.right)
    raise TypeError(f"not a formula: {type(f).__name__}")


def holds_on_empty(f: Formula) -> bool:
    """Truth value of ``f`` on the empty trace (see the module docstring)."""
    if isinstance(f, TrueF | FalseF | Atom | Next | Eventually | Until):
        return isinstance(f, TrueF)
    if isinstance(f, WeakNext | Always | Release | WeakUntil):
        return True
    return postorder(f, _children, _empty_value)


def holds(f: Formula, trace: Trace) -> bool:
    """Whether ``trace`` satisfies ``f`` (evaluated at position 0).

    Dynamic programming over positions: each distinct subformula gets its truth values
    at positions ``0 .. n`` (n: the empty suffix), computed from the last position back.
    """
    n = len(trace)

    def build(g: Formula, value: Callable[[Formula], list[bool]]) -> list[bool]:
        out = [False] * (n + 1)
        out[n] = _empty_value(g, lambda c: value(c)[n])
        if isinstance(g, TrueF | FalseF):
            return [isinstance(g, TrueF)] * n + [out[n]]
        if isinstance(g, Atom):
            return [g.name in trace[i] for i in range(n)] + [out[n]]
        if isinstance(g, Not):
            v = value(g.operand)
            return [not x for x in v[:n]] + [out[n]]
        if isinstance(g, And | Or):
            vs = [value(c) for c in g.operands]
            agg = all if isinstance(g, And) else any
            return [agg(v[i] for v in vs) for i in range(n)] + [out[n]]
        if isinstance(g, Implies | Iff):
            lv, rv = value(g.left), value(g.right)
            if isinstance(g, Implies):
                return [(not lv[i]) or rv[i] for i in range(n)] + [out[n]]
            return [lv[i] == rv[i] for i in range(n)] + [out[n]]
        if isinstance(g, Next | WeakNext):
            v = value(g.operand)
            for i in range(n):
                out[i] = v[i + 1] if i + 1 < n else isinstance(g, WeakNext)
            return out
        if isinstance(g, Eventually | Always):
            v = value(g.operand)
            for i in range(n - 1, -1, -1):
                later = out[i + 1]
                out[i] = (v[i] or later) if isinstance(g, Eventually) else (v[i] and later)
            return out
        if isinstance(g, Until | Release | WeakUntil):
            lv, rv = value(g.left), value(g.right)
            for i in range(n - 1, -1, -1):
                later = out[i + 1]
                if isinstance(g, Release):
                    out[i] = rv[i] and (lv[i] or later)
                else:
                    out[i] = rv[i] or (lv[i] and later)
            return out
        raise TypeError(f"not a formula: {type(g).__name__}")

    return postorder(f, _children, build)[0]


_NnfKey = tuple[Formula, bool]


def _nnf_key(key: _NnfKey) -> tuple[int, bool]:
    return id(key[0]), key[1]


def _nnf_needs(key: _NnfKey) -> Sequence[_NnfKey]:
    f, neg = key
    if isinstance(f, Not):
        return [(f.operand, not neg)]
    if isinstance(f, Implies):
        return [(f.left, not neg), (f.right, neg)]
    if isinstance(f, Iff):
        return [(f.left, False), (f.left, True), (f.right, False), (f.right, True)]
    return [(c, neg) for c in f.children()]


def _nnf_build(key: _NnfKey, value: Callable[[_NnfKey], Formula]) -> Formula:
    f, neg = key
    if isinstance(f, TrueF | FalseF):
        return FalseF() if isinstance(f, TrueF) == neg else TrueF()
    if isinstance(f, Atom):
        return Not(f) if neg else f
    if isinstance(f, Not):
        return value((f.operand, not neg))
    if isinstance(f, And | Or):
        ops = [value((c, neg)) for c in f.operands]
        return disjunction(ops) if isinstance(f, And) == neg else conjunction(ops)
    if isinstance(f, Implies):
        left, right = value((f.left, not neg)), value((f.right, neg))
        return And(left, right) if neg else Or(left, right)
    if isinstance(f, Iff):
        lp, ln = value((f.left, False)), value((f.left, True))
        rp, rn = value((f.right, False)), value((f.right, True))
        if neg:
            return And(Or(ln, rn), Or(lp, rp))
        return Or(And(lp, rp), And(ln, rn))
    if isinstance(f, Next | WeakNext):
        op = value((f.operand, neg))
        return (WeakNext if isinstance(f, Next) == neg else Next)(op)
    if isinstance(f, Eventually | Always):
        op = value((f.operand, neg))
        cls = Always if isinstance(f, Eventually) == neg else Eventually
        return op if type(op) is cls else cls(op)  # F F f = F f, G G f = G f
    if isinstance(f, Until | Release):
        left, right = value((f.left, neg)), value((f.right, neg))
        return (Release if isinstance(f, Until) == neg else Until)(left, right)
    if isinstance(f, WeakUntil):
        left, right = value((f.left, neg)), value((f.right, neg))
        if not neg:
            return WeakUntil(left, right)
        return Until(right, And(left, right))
    raise TypeError(f"not a formula: {type(f).__name__}")


def nnf(f: Formula, negate: bool = False) -> Formula:
    """Negation normal form: ``!`` only on atoms; ``->`` and ``<->`` expanded.

    Uses the LTLf dualities ``!X f = WX !f``, ``!F f = G !f``, ``!(f U g) = !f R !g``
    and ``!(f W g) = !g U (!f & !g)``, which hold on finite traces (and on the empty
    trace under the convention of :func:`holds_on_empty`), and the idempotence of ``F``
    and ``G`` (``F F f = F f``).
    """
    return postorder((f, negate), _nnf_needs, _nnf_build, _nnf_key)


def atom_polarity(f: Formula) -> dict[str, tuple[bool, bool]]:
    """For each atom: (occurs positively, occurs negatively) in the NNF of ``f``.

    The monitor uses it to choose dwell times: an atom that occurs only negated is a
    constraint to respect on entry (τ = 0, paper §V "Mission monitoring").
    """
    result: dict[str, tuple[bool, bool]] = {}
    seen: set[int] = set()
    stack: list[Formula] = [nnf(f)]
    while stack:
        g = stack.pop()
        if id(g) in seen:
            continue
        seen.add(id(g))
        if isinstance(g, Atom):
            _, neg = result.get(g.name, (False, False))
            result[g.name] = (True, neg)
        elif isinstance(g, Not):
            assert isinstance(g.operand, Atom)
            pos, _ = result.get(g.operand.name, (False, False))
            result[g.operand.name] = (pos, True)
        else:
            stack.extend(g.children())
    return result

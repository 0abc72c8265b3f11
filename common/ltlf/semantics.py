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
compiler is tested against, not something the robot runs.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache

from common.ltlf.syntax import (
    Always,
    And,
    Atom,
    Binary,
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
    Unary,
    Until,
    WeakNext,
    WeakUntil,
)

Symbol = frozenset[str]
Trace = Sequence[Symbol]


def holds_on_empty(f: Formula) -> bool:
    """Truth value of ``f`` on the empty trace (see the module docstring)."""
    if isinstance(f, TrueF):
        return True
    if isinstance(f, FalseF | Atom | Next | Eventually | Until):
        return False
    if isinstance(f, WeakNext | Always | Release | WeakUntil):
        return True
    if isinstance(f, Not):
        return not holds_on_empty(f.operand)
    if isinstance(f, And):
        return holds_on_empty(f.left) and holds_on_empty(f.right)
    if isinstance(f, Or):
        return holds_on_empty(f.left) or holds_on_empty(f.right)
    if isinstance(f, Implies):
        return (not holds_on_empty(f.left)) or holds_on_empty(f.right)
    if isinstance(f, Iff):
        return holds_on_empty(f.left) == holds_on_empty(f.right)
    raise TypeError(f"not a formula: {f!r}")


def holds(f: Formula, trace: Trace) -> bool:
    """Whether ``trace`` satisfies ``f`` (evaluated at position 0)."""
    n = len(trace)

    @cache
    def sat(g: Formula, i: int) -> bool:
        if i == n:
            return holds_on_empty(g)
        if isinstance(g, TrueF):
            return True
        if isinstance(g, FalseF):
            return False
        if isinstance(g, Atom):
            return g.name in trace[i]
        if isinstance(g, Not):
            return not sat(g.operand, i)
        if isinstance(g, And):
            return sat(g.left, i) and sat(g.right, i)
        if isinstance(g, Or):
            return sat(g.left, i) or sat(g.right, i)
        if isinstance(g, Implies):
            return (not sat(g.left, i)) or sat(g.right, i)
        if isinstance(g, Iff):
            return sat(g.left, i) == sat(g.right, i)
        if isinstance(g, Next):
            return i + 1 < n and sat(g.operand, i + 1)
        if isinstance(g, WeakNext):
            return i + 1 >= n or sat(g.operand, i + 1)
        if isinstance(g, Eventually):
            return any(sat(g.operand, j) for j in range(i, n))
        if isinstance(g, Always):
            return all(sat(g.operand, j) for j in range(i, n))
        if isinstance(g, Until):
            for j in range(i, n):
                if sat(g.right, j):
                    return True
                if not sat(g.left, j):
                    return False
            return False
        if isinstance(g, Release):
            for j in range(i, n):
                if not sat(g.right, j):
                    return False
                if sat(g.left, j):
                    return True
            return True
        if isinstance(g, WeakUntil):
            for j in range(i, n):
                if sat(g.right, j):
                    return True
                if not sat(g.left, j):
                    return False
            return True
        raise TypeError(f"not a formula: {g!r}")

    return sat(f, 0)


def nnf(f: Formula, negate: bool = False) -> Formula:
    """Negation normal form: ``!`` only on atoms; ``->`` and ``<->`` expanded.

    Uses the LTLf dualities ``!X f = WX !f``, ``!F f = G !f``, ``!(f U g) = !f R !g``
    and ``!(f W g) = !g U (!f & !g)``, which hold on finite traces (and on the empty
    trace under the convention of :func:`holds_on_empty`).
    """
    if isinstance(f, TrueF):
        return FalseF() if negate else f
    if isinstance(f, FalseF):
        return TrueF() if negate else f
    if isinstance(f, Atom):
        return Not(f) if negate else f
    if isinstance(f, Not):
        return nnf(f.operand, not negate)
    if isinstance(f, And | Or):
        left, right = nnf(f.left, negate), nnf(f.right, negate)
        return (Or if isinstance(f, And) == negate else And)(left, right)
    if isinstance(f, Implies):
        return nnf(Or(Not(f.left), f.right), negate)
    if isinstance(f, Iff):
        both = And(f.left, f.right)
        neither = And(Not(f.left), Not(f.right))
        return nnf(Or(both, neither), negate)
    if isinstance(f, Next | WeakNext):
        cls: type[Unary] = (WeakNext if isinstance(f, Next) else Next) if negate else type(f)
        return cls(nnf(f.operand, negate))
    if isinstance(f, Eventually | Always):
        cls = (Always if isinstance(f, Eventually) else Eventually) if negate else type(f)
        return cls(nnf(f.operand, negate))
    if isinstance(f, Until | Release):
        bcls: type[Binary] = (Release if isinstance(f, Until) else Until) if negate else type(f)
        return bcls(nnf(f.left, negate), nnf(f.right, negate))
    if isinstance(f, WeakUntil):
        if not negate:
            return WeakUntil(nnf(f.left), nnf(f.right))
        not_left, not_right = nnf(f.left, True), nnf(f.right, True)
        return Until(not_right, And(not_left, not_right))
    raise TypeError(f"not a formula: {f!r}")


def atom_polarity(f: Formula) -> dict[str, tuple[bool, bool]]:
    """For each atom: (occurs positively, occurs negatively) in the NNF of ``f``.

    The monitor uses it to choose dwell times: an atom that occurs only negated is a
    constraint to respect on entry (τ = 0, paper §V "Mission monitoring").
    """
    result: dict[str, tuple[bool, bool]] = {}
    stack: list[Formula] = [nnf(f)]
    while stack:
        g = stack.pop()
        if isinstance(g, Atom):
            _, neg = result.get(g.name, (False, False))
            result[g.name] = (True, neg)
        elif isinstance(g, Not):
            assert isinstance(g.operand, Atom)
            pos, _ = result.get(g.operand.name, (False, False))
            result[g.operand.name] = (pos, True)
        elif isinstance(g, Unary):
            stack.append(g.operand)
        elif isinstance(g, Binary):
            stack.extend((g.left, g.right))
    return result

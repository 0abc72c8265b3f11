"""Simplification of an LTLf formula by its value at the last step of a trace (used by
the compiler, paper §IV-B).

At the last position of a finite trace a formula's truth depends on that step's atoms
only (``X ψ`` is false there, ``WX ψ`` true, ``F ψ``, ``G ψ``, ``φ U ψ`` and ``φ R ψ``
are ψ, ``φ W ψ`` is φ ∨ ψ): its *end value*, a Boolean function of the atoms. Every
position of a non-empty trace reaches a last one, so

- ``G ψ`` is false at every position when ψ's end value is false (``G F X p``: the
  strong ``X`` needs a next step), and ``G a & G b`` likewise when ``a & b``'s is;
- ``F ψ`` is true at every position when ψ's end value is true, and ``F a | F b``
  likewise when ``a | b``'s is.

Generated specifications (lydia's ``ltlf_1`` set) are full of such subformulas; left in,
their automata explore hundreds of states that minimisation then merges into one. The
rewriting also folds the constants it creates (``X false = false``, ``φ U false =
false``, …). Each rule is an equivalence at every position of every non-empty trace, so
the result has the same value as the input wherever either is evaluated; the empty
trace is left to :func:`common.ltlf.semantics.holds_on_empty` of the original formula.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

from common.ltlf.bdd import FALSE, TRUE, Bdd
from common.ltlf.semantics import postorder
from common.ltlf.syntax import (
    Always,
    And,
    Atom,
    Eventually,
    FalseF,
    Formula,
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

#: A rewritten formula and its end value (a BDD over the atoms).
_Result = tuple[Formula, int]
_TRUE_F = TrueF()
_FALSE_F = FalseF()


def prune_by_end_values(
    f: Formula, atoms: Sequence[str], on_grow: Callable[[int], None] | None = None
) -> Formula:
    """``f`` (in negation normal form) with the rules of the module docstring applied
    bottom-up; subformulas that no rule changes are kept as they are (same objects).
    ``on_grow`` is the end values' :class:`~common.ltlf.bdd.Bdd` hook (a caller's
    bounds)."""
    pruner = _Pruner(atoms, on_grow)
    return postorder(f, _children, pruner.build)[0]


def _children(f: Formula) -> Sequence[Formula]:
    return f.children()


class _Pruner:
    def __init__(self, atoms: Sequence[str], on_grow: Callable[[int], None] | None) -> None:
        self.bdd = Bdd(on_grow=on_grow, grow_step=1 << 12)
        self.var = {a: i for i, a in enumerate(atoms)}

    def build(self, f: Formula, value: Callable[[Formula], _Result]) -> _Result:
        b = self.bdd
        if isinstance(f, TrueF):
            return f, TRUE
        if isinstance(f, FalseF):
            return f, FALSE
        if isinstance(f, Atom):
            return f, b.variable(self.var[f.name])
        if isinstance(f, Not):  # NNF: the operand is an atom
            return f, b.neg(value(f.operand)[1])
        if isinstance(f, And | Or):
            return self._nary(f, [value(g) for g in f.operands])
        if isinstance(f, Next | WeakNext | Eventually | Always):
            return self._unary(f, *value(f.operand))
        if isinstance(f, Until | Release | WeakUntil):
            return self._binary(f, value(f.left), value(f.right))
        raise TypeError(f"not in negation normal form: {type(f).__name__}")

    def _nary(self, f: And | Or, parts: list[_Result]) -> _Result:
        b = self.bdd
        conj = isinstance(f, And)
        absorbing, neutral = (FalseF, TrueF) if conj else (TrueF, FalseF)
        # The end value of the G (of &) or F (of |) operands taken together.
        lasting = Always if conj else Eventually
        together = TRUE if conj else FALSE
        value = together
        kept: list[Formula] = []
        for g, end in parts:
            if isinstance(g, absorbing):
                return g, end
            if isinstance(g, neutral):
                continue
            kept.append(g)
            value = b.and_(value, end) if conj else b.or_(value, end)
            if isinstance(g, lasting):
                together = b.and_(together, end) if conj else b.or_(together, end)
        if together == (FALSE if conj else TRUE):
            return (_FALSE_F, FALSE) if conj else (_TRUE_F, TRUE)
        if len(kept) == len(parts) and all(
            g is h for g, (h, _) in zip(f.operands, parts, strict=True)
        ):
            return f, value
        return (conjunction(kept) if conj else disjunction(kept)), value

    def _unary(self, f: Formula, g: Formula, end: int) -> _Result:
        if isinstance(f, Next):
            if isinstance(g, FalseF):
                return g, FALSE
            return (f if g is f.children()[0] else Next(g)), FALSE
        if isinstance(f, WeakNext):
            if isinstance(g, TrueF):
                return g, TRUE
            return (f if g is f.children()[0] else WeakNext(g)), TRUE
        if isinstance(f, Eventually):
            return self._eventually(f, g, end)
        assert isinstance(f, Always)
        return self._always(f, g, end)

    @staticmethod
    def _eventually(f: Formula | None, g: Formula, end: int) -> _Result:
        if isinstance(g, TrueF | FalseF) or end == TRUE:
            return (g, end) if end != TRUE else (_TRUE_F, TRUE)
        return (f if f is not None and g is f.children()[0] else Eventually(g)), end

    @staticmethod
    def _always(f: Formula | None, g: Formula, end: int) -> _Result:
        if isinstance(g, TrueF | FalseF) or end == FALSE:
            return (g, end) if end != FALSE else (_FALSE_F, FALSE)
        return (f if f is not None and g is f.children()[0] else Always(g)), end

    def _binary(self, f: Formula, left: _Result, right: _Result) -> _Result:
        (lf, le), (rf, re) = left, right
        same = lf is f.children()[0] and rf is f.children()[1]
        if isinstance(f, Until):
            if isinstance(rf, TrueF | FalseF) or isinstance(lf, FalseF):
                return rf, re
            if isinstance(lf, TrueF):
                return self._eventually(None, rf, re)
            return (f if same else Until(lf, rf)), re
        if isinstance(f, Release):
            if isinstance(rf, TrueF | FalseF) or isinstance(lf, TrueF):
                return rf, re
            if isinstance(lf, FalseF):
                return self._always(None, rf, re)
            return (f if same else Release(lf, rf)), re
        assert isinstance(f, WeakUntil)
        if isinstance(rf, TrueF) or isinstance(lf, TrueF):
            return _TRUE_F, TRUE
        if isinstance(lf, FalseF):
            return rf, re
        if isinstance(rf, FalseF):
            return self._always(None, lf, le)
        return (f if same else WeakUntil(lf, rf)), self.bdd.or_(le, re)

"""Abstract syntax of LTLf formulas (paper §III; De Giacomo & Vardi, IJCAI 2013).

Formulas are immutable, hashable trees with structural equality, so equal subformulas
are interchangeable keys (the compiler memoises on them). The operators are those of
ARCHITECTURE.md §5: ``! & | -> <->``, ``X`` (strong next), ``WX`` (weak next), ``F``,
``G``, ``U`` (strong until), ``R`` (weak release), ``W`` (weak until), ``true``,
``false`` and atoms (the mission's named propositions ℓ^λ_τ).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

#: Binding strength of each printed operator, loosest first (see :mod:`common.ltlf.parser`).
_PREC_IFF, _PREC_IMP, _PREC_OR, _PREC_AND, _PREC_BIN, _PREC_UNARY, _PREC_ATOM = range(7)


@dataclass(frozen=True, slots=True)
class Formula:
    """Base class of every LTLf formula node."""

    def __str__(self) -> str:
        return to_text(self)


@dataclass(frozen=True, slots=True)
class TrueF(Formula):
    """``true``: holds at every position (and on the empty trace)."""


@dataclass(frozen=True, slots=True)
class FalseF(Formula):
    """``false``: holds nowhere."""


@dataclass(frozen=True, slots=True)
class Atom(Formula):
    """A proposition: true at a step when its name is in that step's symbol."""

    name: str


@dataclass(frozen=True, slots=True)
class Not(Formula):
    """``! f``."""

    operand: Formula


@dataclass(frozen=True, slots=True)
class Unary(Formula):
    """A unary temporal operator applied to ``operand``."""

    operand: Formula
    symbol: ClassVar[str] = "?"


@dataclass(frozen=True, slots=True)
class Next(Unary):
    """``X f``: strong next, false at the last step."""

    symbol: ClassVar[str] = "X"


@dataclass(frozen=True, slots=True)
class WeakNext(Unary):
    """``WX f``: weak next, true at the last step."""

    symbol: ClassVar[str] = "WX"


@dataclass(frozen=True, slots=True)
class Eventually(Unary):
    """``F f``: f at this step or a later one."""

    symbol: ClassVar[str] = "F"


@dataclass(frozen=True, slots=True)
class Always(Unary):
    """``G f``: f at this step and every later one, up to the last."""

    symbol: ClassVar[str] = "G"


@dataclass(frozen=True, slots=True)
class Binary(Formula):
    """A binary operator ``left <symbol> right``."""

    left: Formula
    right: Formula
    symbol: ClassVar[str] = "?"


@dataclass(frozen=True, slots=True)
class And(Binary):
    symbol: ClassVar[str] = "&"


@dataclass(frozen=True, slots=True)
class Or(Binary):
    symbol: ClassVar[str] = "|"


@dataclass(frozen=True, slots=True)
class Implies(Binary):
    symbol: ClassVar[str] = "->"


@dataclass(frozen=True, slots=True)
class Iff(Binary):
    symbol: ClassVar[str] = "<->"


@dataclass(frozen=True, slots=True)
class Until(Binary):
    """``l U r``: strong until (r must happen)."""

    symbol: ClassVar[str] = "U"


@dataclass(frozen=True, slots=True)
class Release(Binary):
    """``l R r``: r holds up to and including the step where l holds, or to the end."""

    symbol: ClassVar[str] = "R"


@dataclass(frozen=True, slots=True)
class WeakUntil(Binary):
    """``l W r`` ≡ ``(l U r) | G l``."""

    symbol: ClassVar[str] = "W"


_BINARY_PREC: dict[type[Binary], int] = {
    Iff: _PREC_IFF,
    Implies: _PREC_IMP,
    Or: _PREC_OR,
    And: _PREC_AND,
    Until: _PREC_BIN,
    Release: _PREC_BIN,
    WeakUntil: _PREC_BIN,
}


def _prec(f: Formula) -> int:
    if isinstance(f, Binary):
        return _BINARY_PREC[type(f)]
    if isinstance(f, Not | Unary):
        return _PREC_UNARY
    return _PREC_ATOM


def to_text(f: Formula, *, full_parens: bool = False) -> str:
    """Print ``f`` in the parser's syntax; ``parse(to_text(f)) == f``.

    ``full_parens`` parenthesises every binary operand (for tools with other precedences).
    """
    if isinstance(f, TrueF):
        return "true"
    if isinstance(f, FalseF):
        return "false"
    if isinstance(f, Atom):
        return f.name
    if isinstance(f, Not | Unary):
        sym = "!" if isinstance(f, Not) else type(f).symbol
        inner = to_text(f.operand, full_parens=full_parens)
        if _prec(f.operand) < _PREC_UNARY or (full_parens and isinstance(f.operand, Binary)):
            inner = f"({inner})"
        sep = "" if sym == "!" else " "
        return f"{sym}{sep}{inner}"
    if isinstance(f, Binary):
        p = _prec(f)
        left = to_text(f.left, full_parens=full_parens)
        right = to_text(f.right, full_parens=full_parens)
        # Operands of the same or a looser level are parenthesised: the text then reads
        # the same under any associativity convention.
        if isinstance(f.left, Binary) and (full_parens or _prec(f.left) <= p):
            left = f"({left})"
        if isinstance(f.right, Binary) and (full_parens or _prec(f.right) <= p):
            right = f"({right})"
        return f"{left} {type(f).symbol} {right}"
    raise TypeError(f"not a formula: {f!r}")


def atoms_of(f: Formula) -> tuple[str, ...]:
    """The atom names of ``f`` in order of first occurrence (left to right)."""
    seen: dict[str, None] = {}
    stack: list[Formula] = [f]
    while stack:
        g = stack.pop()
        if isinstance(g, Atom):
            seen.setdefault(g.name, None)
        elif isinstance(g, Not | Unary):
            stack.append(g.operand)
        elif isinstance(g, Binary):
            stack.append(g.right)
            stack.append(g.left)
    return tuple(seen)


def size(f: Formula) -> int:
    """Number of nodes of the tree."""
    if isinstance(f, Not | Unary):
        return 1 + size(f.operand)
    if isinstance(f, Binary):
        return 1 + size(f.left) + size(f.right)
    return 1

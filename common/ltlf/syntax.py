"""Abstract syntax of LTLf formulas (paper §III; De Giacomo & Vardi, IJCAI 2013).

Formulas are immutable, hashable trees with structural equality, so equal subformulas
are interchangeable keys (the compiler memoises on them). The operators are those of
ARCHITECTURE.md §5: ``! & | -> <->``, ``X`` (strong next), ``WX`` (weak next), ``F``,
``G``, ``U`` (strong until), ``R`` (weak release), ``W`` (weak until), ``true``,
``false`` and atoms (the mission's named propositions ℓ^λ_τ).

``&`` and ``|`` are n-ary (``And(a, b, c)``), so a flat conjunction of many terms is one
node, not a deep tree. Nothing here recurses on the depth of a formula: the hash is
computed once per node from its children's, equality and printing walk explicit stacks,
so formulas nested thousands of levels deep are handled like shallow ones.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from typing import ClassVar

#: Binding strength of each printed operator, loosest first (see :mod:`common.ltlf.parser`).
_PREC_IFF, _PREC_IMP, _PREC_OR, _PREC_AND, _PREC_BIN, _PREC_UNARY, _PREC_ATOM = range(7)


class Formula:
    """Base class of every LTLf formula node."""

    __slots__ = ("_hash",)
    _hash: int

    def children(self) -> tuple[Formula, ...]:
        """The direct subformulas, left to right."""
        return ()

    def _label(self) -> object:
        """What distinguishes two nodes of the same class besides their children."""
        return None

    def _seal(self) -> None:
        h = hash((type(self).__name__, self._label(), *(c._hash for c in self.children())))
        object.__setattr__(self, "_hash", h)

    def __post_init__(self) -> None:
        self._seal()

    def __hash__(self) -> int:
        return self._hash

    def __eq__(self, other: object) -> bool:
        if self is other:
            return True
        if not isinstance(other, Formula):
            return NotImplemented
        stack: list[tuple[Formula, Formula]] = [(self, other)]
        while stack:
            x, y = stack.pop()
            if x is y:
                continue
            if type(x) is not type(y) or x._hash != y._hash or x._label() != y._label():
                return False
            cx, cy = x.children(), y.children()
            if len(cx) != len(cy):
                return False
            stack.extend(zip(cx, cy, strict=True))
        return True

    def __ne__(self, other: object) -> bool:
        eq = self.__eq__(other)
        return eq if eq is NotImplemented else not eq

    def __str__(self) -> str:
        return to_text(self)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {to_text(self)}>"


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class TrueF(Formula):
    """``true``: holds at every position (and on the empty trace)."""


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class FalseF(Formula):
    """``false``: holds nowhere."""


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Atom(Formula):
    """A proposition: true at a step when its name is in that step's symbol."""

    name: str

    def _label(self) -> object:
        return self.name


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Not(Formula):
    """``! f``."""

    operand: Formula

    def children(self) -> tuple[Formula, ...]:
        return (self.operand,)


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Unary(Formula):
    """A unary temporal operator applied to ``operand``."""

    operand: Formula
    symbol: ClassVar[str] = "?"

    def children(self) -> tuple[Formula, ...]:
        return (self.operand,)


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Next(Unary):
    """``X f``: strong next, false at the last step."""

    symbol: ClassVar[str] = "X"


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class WeakNext(Unary):
    """``WX f``: weak next, true at the last step."""

    symbol: ClassVar[str] = "WX"


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Eventually(Unary):
    """``F f``: f at this step or a later one."""

    symbol: ClassVar[str] = "F"


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Always(Unary):
    """``G f``: f at this step and every later one, up to the last."""

    symbol: ClassVar[str] = "G"


@dataclass(frozen=True, slots=True, eq=False, repr=False, init=False)
class Nary(Formula):
    """An associative operator over two or more ``operands`` (``a & b & c`` is one node)."""

    operands: tuple[Formula, ...]
    symbol: ClassVar[str] = "?"

    def __init__(self, *operands: Formula) -> None:
        if len(operands) < 2:
            raise ValueError(f"{type(self).__name__} needs at least two operands")
        object.__setattr__(self, "operands", tuple(operands))
        self._seal()

    def children(self) -> tuple[Formula, ...]:
        return self.operands


@dataclass(frozen=True, slots=True, eq=False, repr=False, init=False)
class And(Nary):
    symbol: ClassVar[str] = "&"


@dataclass(frozen=True, slots=True, eq=False, repr=False, init=False)
class Or(Nary):
    symbol: ClassVar[str] = "|"


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Binary(Formula):
    """A binary operator ``left <symbol> right``."""

    left: Formula
    right: Formula
    symbol: ClassVar[str] = "?"

    def children(self) -> tuple[Formula, ...]:
        return (self.left, self.right)


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Implies(Binary):
    symbol: ClassVar[str] = "->"


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Iff(Binary):
    symbol: ClassVar[str] = "<->"


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Until(Binary):
    """``l U r``: strong until (r must happen)."""

    symbol: ClassVar[str] = "U"


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class Release(Binary):
    """``l R r``: r holds up to and including the step where l holds, or to the end."""

    symbol: ClassVar[str] = "R"


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class WeakUntil(Binary):
    """``l W r`` ≡ ``(l U r) | G l``."""

    symbol: ClassVar[str] = "W"


def conjunction(operands: list[Formula]) -> Formula:
    """``true``, the single operand, or their n-ary ``&``."""
    if not operands:
        return TrueF()
    return operands[0] if len(operands) == 1 else And(*operands)


def disjunction(operands: list[Formula]) -> Formula:
    """``false``, the single operand, or their n-ary ``|``."""
    if not operands:
        return FalseF()
    return operands[0] if len(operands) == 1 else Or(*operands)


_PREC: dict[type[Formula], int] = {
    Iff: _PREC_IFF,
    Implies: _PREC_IMP,
    Or: _PREC_OR,
    And: _PREC_AND,
    Until: _PREC_BIN,
    Release: _PREC_BIN,
    WeakUntil: _PREC_BIN,
}


def _prec(f: Formula) -> int:
    p = _PREC.get(type(f))
    if p is not None:
        return p
    if isinstance(f, Not | Unary):
        return _PREC_UNARY
    return _PREC_ATOM


def _is_operator(f: Formula) -> bool:
    return isinstance(f, Binary | Nary)


def to_text(f: Formula, *, full_parens: bool = False) -> str:
    """Print ``f`` in the parser's syntax; ``parse(to_text(f)) == f``.

    ``full_parens`` parenthesises every binary operand (for tools with other precedences).
    Operands of the same or a looser level are parenthesised, so the text reads the same
    under any associativity convention and nested ``&`` nodes stay distinct from flat
    ones.
    """
    out: list[str] = []
    # Work items: a formula to print, or a literal piece of text.
    stack: list[Formula | str] = [f]
    while stack:
        item = stack.pop()
        if isinstance(item, str):
            out.append(item)
            continue
        g = item
        if isinstance(g, TrueF):
            out.append("true")
        elif isinstance(g, FalseF):
            out.append("false")
        elif isinstance(g, Atom):
            out.append(g.name)
        elif isinstance(g, Not | Unary):
            sym = "!" if isinstance(g, Not) else type(g).symbol
            out.append(sym if sym == "!" else sym + " ")
            inner = g.operand
            if _prec(inner) < _PREC_UNARY or (full_parens and _is_operator(inner)):
                stack.extend((")", inner, "("))
            else:
                stack.append(inner)
        elif isinstance(g, Binary | Nary):
            p = _prec(g)
            parts: list[Formula | str] = []
            for k, child in enumerate(g.children()):
                if k:
                    parts.append(f" {type(g).symbol} ")
                if _is_operator(child) and (full_parens or _prec(child) <= p):
                    parts.extend(("(", child, ")"))
                else:
                    parts.append(child)
            stack.extend(reversed(parts))
        else:
            raise TypeError(f"not a formula: {type(g).__name__}")
    return "".join(out)


def walk(f: Formula) -> Iterator[Formula]:
    """Every node of ``f`` (repeated subtrees once per occurrence), parents first."""
    stack = [f]
    while stack:
        g = stack.pop()
        yield g
        stack.extend(reversed(g.children()))


def atoms_of(f: Formula) -> tuple[str, ...]:
    """The atom names of ``f`` in order of first occurrence (left to right)."""
    seen: dict[str, None] = {}
    done: set[int] = set()
    stack: list[Formula] = [f]
    while stack:
        g = stack.pop()
        if id(g) in done:
            continue
        done.add(id(g))
        if isinstance(g, Atom):
            seen.setdefault(g.name, None)
        else:
            stack.extend(reversed(g.children()))
    return tuple(seen)


def size(f: Formula) -> int:
    """Number of nodes of the tree."""
    return sum(1 for _ in walk(f))


def depth(f: Formula) -> int:
    """Number of nodes on the longest root-to-leaf path."""
    best = 0
    stack: list[tuple[Formula, int]] = [(f, 1)]
    while stack:
        g, d = stack.pop()
        best = max(best, d)
        stack.extend((c, d + 1) for c in g.children())
    return best

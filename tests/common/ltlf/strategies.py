"""Hypothesis strategies for LTLf formulas and traces over a few atoms."""

from __future__ import annotations

from hypothesis import strategies as st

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
)

ATOMS = ("a", "b", "c", "d", "e")

_UNARY = (Not, Next, WeakNext, Eventually, Always)
_BINARY = (And, Or, Implies, Iff, Until, Release, WeakUntil)


def formulas(n_atoms: int = 5, max_leaves: int = 8) -> st.SearchStrategy[Formula]:
    """Random formulas over the first ``n_atoms`` atoms with every operator."""
    leaves: st.SearchStrategy[Formula] = st.one_of(
        st.sampled_from([Atom(x) for x in ATOMS[:n_atoms]]),
        st.sampled_from([TrueF(), FalseF()]),
    )

    def extend(children: st.SearchStrategy[Formula]) -> st.SearchStrategy[Formula]:
        unary = st.builds(lambda op, f: op(f), st.sampled_from(_UNARY), children)
        binary = st.builds(lambda op, f, g: op(f, g), st.sampled_from(_BINARY), children, children)
        return st.one_of(unary, binary)

    return st.recursive(leaves, extend, max_leaves=max_leaves)


def traces(
    n_atoms: int = 5, min_size: int = 0, max_size: int = 5
) -> st.SearchStrategy[list[frozenset[str]]]:
    symbols = st.frozensets(st.sampled_from(ATOMS[:n_atoms]))
    return st.lists(symbols, min_size=min_size, max_size=max_size)

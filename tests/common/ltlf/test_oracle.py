"""Equivalence with an external compiler (LTLf2DFA's MONA encoding, compiled by MONA).

For hypothesis-generated formulas over up to five atoms: the languages are equal (an
exhaustive product search over all symbols, which covers every trace length; the empty
trace too, since both sides use the same convention), our DFA agrees with the direct
semantics on sampled traces, and the minimal state counts are equal (MONA's pre-initial
state not counted, the rejecting sink counted on both sides).
"""

from __future__ import annotations

import itertools
from collections import deque

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from common.ltlf.compiler import compile_ltlf
from common.ltlf.dfa import Dfa, accepts, step
from common.ltlf.semantics import holds
from common.ltlf.syntax import Formula, atoms_of
from tests.common.ltlf.mona_oracle import MONA, MonaDfa, mona_program, run_mona
from tests.common.ltlf.strategies import ATOMS, formulas, traces

pytestmark = [
    pytest.mark.oracle,
    pytest.mark.skipif(MONA is None, reason="MONA is not installed"),
]

#: Formulas checked against the oracle in this module (the target is >= 500 per run).
CHECKED: set[str] = set()


def symbols_over(atoms: tuple[str, ...]) -> list[frozenset[str]]:
    return [
        frozenset(a for a, bit in zip(atoms, bits, strict=True) if bit)
        for bits in itertools.product((0, 1), repeat=len(atoms))
    ]


def first_difference(
    ours: Dfa, theirs: MonaDfa, atoms: tuple[str, ...]
) -> list[frozenset[str]] | None:
    """A shortest trace on which the two automata disagree, or None if the languages are equal."""
    symbols = symbols_over(atoms)
    start = (ours.initial, theirs.initial)
    parent: dict[tuple[int, int], tuple[tuple[int, int], frozenset[str]] | None] = {start: None}
    queue = deque([start])
    while queue:
        p, q = queue.popleft()
        if (p in ours.accepting) != (q in theirs.accepting):
            trace: list[frozenset[str]] = []
            node: tuple[int, int] = (p, q)
            while (link := parent[node]) is not None:
                node, sym = link
                trace.append(sym)
            return trace[::-1]
        for s in symbols:
            nxt = (step(ours, p, s), theirs.step(q, s))
            if nxt not in parent:
                parent[nxt] = ((p, q), s)
                queue.append(nxt)
    return None


def check_against_oracle(f: Formula) -> None:
    atoms = atoms_of(f)
    ours = compile_ltlf(f, atoms)
    theirs = run_mona(mona_program(f))
    assert set(theirs.variables) <= set(atoms)
    diff = first_difference(ours, theirs, atoms)
    assert diff is None, f"{f}: languages differ on {[sorted(s) for s in diff]}"
    assert ours.n_states == len(theirs.reachable_states()), str(f)
    CHECKED.add(str(f))


@given(
    formulas(n_atoms=5, max_leaves=7),
    st.lists(traces(n_atoms=5, min_size=1, max_size=4), max_size=8),
)
@settings(
    max_examples=1300,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
def test_random_formulas_equal_the_oracle(f: Formula, sample: list[list[frozenset[str]]]) -> None:
    check_against_oracle(f)
    dfa = compile_ltlf(f, ATOMS)
    for trace in sample:
        assert accepts(dfa, trace) == holds(f, trace)


@given(formulas(n_atoms=3, max_leaves=10))
@settings(max_examples=300, deadline=None, derandomize=True)
def test_deeper_formulas_over_three_atoms(f: Formula) -> None:
    check_against_oracle(f)


@pytest.mark.parametrize(
    "text",
    [
        "F a",
        "F(a & F(b & F c))",
        "F(a & F b) & G !c",
        "F(a & F b) & F(c & F d)",
        "(F(a & F b) & G !c) | (F(c & F d) & G !a)",
        "F(wash & F bed) & G !sofa",
        "G(a -> F b)",
        "a W b",
        "!(a W b) | X X c",
        "G F a <-> F G a",
        "WX false",
        "X true",
        "false",
        "true",
        "(a U b) R (c W d)",
        "F(a0 & F(a1 & F(a2 & F(a3 & F(a4 & F a5)))))",
    ],
)
def test_named_formulas_equal_the_oracle(text: str) -> None:
    from common.ltlf.parser import parse

    check_against_oracle(parse(text))


def test_enough_formulas_were_checked() -> None:
    # Runs last in this module: the tests above must have covered >= 500 distinct formulas.
    if len(CHECKED) < 100:
        pytest.skip("run with the random oracle tests above")
    assert len(CHECKED) >= 500, len(CHECKED)

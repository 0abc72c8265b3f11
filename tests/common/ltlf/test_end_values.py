"""The end-value simplification keeps the truth value at every position of every
non-empty trace, and removes what only a last step could refute."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from common.ltlf.compiler import compile_ltlf
from common.ltlf.end_values import prune_by_end_values
from common.ltlf.params import CompileLimits
from common.ltlf.parser import parse
from common.ltlf.semantics import holds, nnf
from common.ltlf.syntax import FalseF, Formula, TrueF

from .strategies import ATOMS, formulas, traces


@given(formulas(n_atoms=3, max_leaves=9), traces(n_atoms=3, min_size=1, max_size=5))
@settings(max_examples=600, deadline=None, derandomize=True)
def test_same_value_on_non_empty_traces(f: Formula, trace: list[frozenset[str]]) -> None:
    g = nnf(f)
    pruned = prune_by_end_values(g, ATOMS[:3])
    assert holds(pruned, trace) == holds(g, trace)


def test_g_of_what_no_last_step_satisfies_is_false() -> None:
    atoms = ("p", "q")
    assert isinstance(prune_by_end_values(nnf(parse("G F X p")), atoms), FalseF)
    assert isinstance(prune_by_end_values(nnf(parse("G(p | X q) & G !p")), atoms), FalseF)
    assert isinstance(prune_by_end_values(nnf(parse("F WX p | q")), atoms), TrueF)
    assert isinstance(prune_by_end_values(nnf(parse("F p | F !p")), atoms), TrueF)
    kept = nnf(parse("G(p | X q) & F q"))
    assert prune_by_end_values(kept, atoms) is kept


@given(st.integers(min_value=2, max_value=12))
@settings(max_examples=11, deadline=None, derandomize=True)
def test_implication_with_unsatisfiable_premise_is_one_state(n: int) -> None:
    # The shape of lydia's ltlf_1 formulas: G(... | X p) & G F p is false on every
    # non-empty trace, so the implication accepts every trace (the empty one too); the
    # body alone has 2^n states, none of which is explored.
    premise = f"G(!(p & {' & '.join(f'!X q{i}' for i in range(n))}) | X p) & G F p"
    body = " & ".join(f"G(!X q{i} | r{i})" for i in range(n))
    dfa = compile_ltlf(f"({premise}) -> ({body})", limits=CompileLimits(max_states=4))
    assert dfa.n_states == 1 and dfa.accepting == {0}

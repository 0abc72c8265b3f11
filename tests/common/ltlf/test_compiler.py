"""The compiled DFA accepts exactly the traces the direct semantics says, and is minimal."""

from __future__ import annotations

import itertools

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common.ltlf.compiler import compile_ltlf, merge_cubes
from common.ltlf.dfa import Dfa, accepts, dfa_from_msg, dfa_to_msg, step
from common.ltlf.parser import parse
from common.ltlf.semantics import holds
from common.ltlf.syntax import Formula, atoms_of
from common.msgs import DfaMsg, Header
from tests.common.ltlf.strategies import formulas, traces


def all_symbols(atoms: tuple[str, ...]) -> list[frozenset[str]]:
    return [
        frozenset(a for a, bit in zip(atoms, bits, strict=True) if bit)
        for bits in itertools.product((0, 1), repeat=len(atoms))
    ]


def distinguishable_pairs(dfa: Dfa) -> set[tuple[int, int]]:
    """Pairs of states with different languages, by explicit Moore refinement."""
    symbols = all_symbols(dfa.atoms)
    table = [[step(dfa, q, s) for s in symbols] for q in dfa.states]
    diff = {
        (p, q)
        for p in dfa.states
        for q in dfa.states
        if (p in dfa.accepting) != (q in dfa.accepting)
    }
    changed = True
    while changed:
        changed = False
        for p, q in itertools.product(dfa.states, repeat=2):
            if (p, q) not in diff and any(
                (table[p][i], table[q][i]) in diff for i in range(len(symbols))
            ):
                diff.add((p, q))
                changed = True
    return diff


def assert_minimal_and_complete(dfa: Dfa) -> None:
    symbols = all_symbols(dfa.atoms)
    for q in dfa.states:
        for s in symbols:  # exactly one edge fires
            mask = dfa.symbol_mask(s)
            assert sum(e.matches(mask) for e in dfa.edges[q]) == 1
    diff = distinguishable_pairs(dfa)
    for p, q in itertools.combinations(dfa.states, 2):
        assert (p, q) in diff, f"states {p} and {q} are equivalent"
    reached = {dfa.initial}
    frontier = [dfa.initial]
    while frontier:
        q = frontier.pop()
        for t in dfa.successors(q):
            if t not in reached:
                reached.add(t)
                frontier.append(t)
    assert reached == set(dfa.states)


@given(formulas(n_atoms=4, max_leaves=7), st.data())
@settings(max_examples=300, deadline=None, derandomize=True)
def test_dfa_agrees_with_semantics(f: Formula, data: st.DataObject) -> None:
    dfa = compile_ltlf(f, ("a", "b", "c", "d"))
    for trace in data.draw(st.lists(traces(n_atoms=4, max_size=6), min_size=5, max_size=10)):
        assert accepts(dfa, trace) == holds(f, trace), (str(f), trace)


@given(formulas(n_atoms=2, max_leaves=6))
@settings(max_examples=150, deadline=None, derandomize=True)
def test_dfa_exhaustive_short_traces_and_minimal(f: Formula) -> None:
    dfa = compile_ltlf(f, ("a", "b"))
    symbols = all_symbols(("a", "b"))
    for n in range(4):
        for trace in itertools.product(symbols, repeat=n):
            assert accepts(dfa, trace) == holds(f, trace), (str(f), trace)
    assert_minimal_and_complete(dfa)


FAMILIES = {
    "search": ("F a", 2),
    "sequential": ("F(a & F(b & F c))", 4),
    "avoidance": ("F(a & F b) & G !c", 4),
    "conjunctive": ("F(a & F b) & F(c & F d)", 9),
    "disjunctive": ("(F(a & F b) & G !c) | (F(c & F d) & G !a)", 6),
}


@pytest.mark.parametrize("name", sorted(FAMILIES))
def test_families_are_minimal(name: str) -> None:
    text, n_states = FAMILIES[name]
    dfa = compile_ltlf(text)
    assert dfa.n_states == n_states
    assert_minimal_and_complete(dfa)


def test_empty_trace_convention() -> None:
    # Classical negation on the empty trace (LTLf2DFA/MONA, lydia).
    for text, expected in [
        ("a", False),
        ("!a", True),
        ("true", True),
        ("false", False),
        ("X a", False),
        ("WX a", True),
        ("F a", False),
        ("G a", True),
        ("a U b", False),
        ("a R b", True),
        ("a W b", True),
        ("X true", False),
    ]:
        assert accepts(compile_ltlf(text), []) is expected, text
        assert holds(parse(text), []) is expected, text


def test_strong_and_weak_next_at_the_last_step() -> None:
    assert not accepts(compile_ltlf("X true"), [frozenset()])
    assert accepts(compile_ltlf("WX false"), [frozenset()])
    assert not accepts(compile_ltlf("WX false"), [frozenset(), frozenset()])
    # G on finite traces: "a at the last step".
    gf = compile_ltlf("G F a")
    assert accepts(gf, [frozenset(), frozenset({"a"})])
    assert not accepts(gf, [frozenset({"a"}), frozenset()])


def test_one_step_satisfies_a_sequence() -> None:
    dfa = compile_ltlf("F(a & F b)")
    assert accepts(dfa, [frozenset({"a", "b"})])
    assert not accepts(compile_ltlf("F(a & X F b)"), [frozenset({"a", "b"})])


def test_alphabet_order_and_extra_atoms() -> None:
    dfa = compile_ltlf("F a", ("z", "a"))
    assert dfa.atoms == ("z", "a")
    assert dfa.n_states == 2
    with pytest.raises(ValueError, match="not in the alphabet"):
        compile_ltlf("F(a & b)", ("a",))
    # Symbols may mention atoms outside the alphabet: they are ignored.
    assert accepts(dfa, [frozenset({"a", "unknown"})])


def test_msg_round_trip() -> None:
    dfa = compile_ltlf("(F(a & F b) & G !c) | (F(c & F d) & G !a)")
    msg = dfa_to_msg(dfa, Header(robot_id="r", stamp_s=0.0, seq=0), "disj")
    again = DfaMsg.model_validate(msg.model_dump())
    back = dfa_from_msg(again)
    assert back == dfa
    for trace in itertools.product(all_symbols(dfa.atoms), repeat=2):
        assert accepts(back, trace) == accepts(dfa, trace)


def test_merge_cubes_keeps_the_cover() -> None:
    cubes = [(0, -1, 1), (1, 0, 1), (1, 1, 1), (0, 0, 0)]
    merged = merge_cubes(cubes)
    assert set(merged) == {(-1, -1, 1), (0, 0, 0)}


def test_growth_families_compile() -> None:
    chains = " & ".join(f"F(a{i} & F b{i})" for i in range(4))
    assert compile_ltlf(chains).n_states == 81
    nested = "a15"
    for i in range(14, -1, -1):
        nested = f"a{i} & F({nested})"
    dfa = compile_ltlf(f"F({nested})")
    assert dfa.n_states == 17
    assert atoms_of(parse(f"F({nested})"))[0] == "a0"


def test_msg_with_bad_cubes_is_rejected() -> None:
    dfa = compile_ltlf("F a")
    msg = dfa_to_msg(dfa, Header(robot_id="r", stamp_s=0.0, seq=0), "m")
    bad = msg.model_copy(update={"edges": (msg.edges[0].model_copy(update={"cubes": ((2,),)}),)})
    with pytest.raises(ValueError, match="1, 0 or -1"):
        dfa_from_msg(bad)
    with pytest.raises(ValueError, match="cube length"):
        dfa_from_msg(
            msg.model_copy(
                update={"edges": (msg.edges[0].model_copy(update={"cubes": ((1, 0),)}),)}
            )
        )


@given(formulas(n_atoms=4, max_leaves=9))
@settings(max_examples=200, deadline=None, derandomize=True)
def test_refinement_on_arrays_gives_the_same_automaton(f: Formula) -> None:
    from common.ltlf import compiler

    plain = compile_ltlf(f)
    old = compiler._VECTOR_MIN_NODES
    compiler._VECTOR_MIN_NODES = 0
    try:
        vectorised = compile_ltlf(f)
    finally:
        compiler._VECTOR_MIN_NODES = old
    assert vectorised == plain
    assert_minimal_and_complete(vectorised)


@given(formulas(n_atoms=4, max_leaves=9))
@settings(max_examples=100, deadline=None, derandomize=True)
def test_cube_count_on_arrays_equals_the_count_of_paths(f: Formula) -> None:
    from common.ltlf import compiler

    dfa = compile_ltlf(f)
    assert dfa.diagram is not None
    old = compiler._VECTOR_MIN_NODES
    compiler._VECTOR_MIN_NODES = 1
    try:
        on_arrays = compiler._count_cubes(dfa.diagram)
    finally:
        compiler._VECTOR_MIN_NODES = old
    assert on_arrays == dfa.diagram.n_cubes()
    paths = sum(len(c) for q in dfa.states for c in dfa.diagram.paths(q, len(dfa.atoms)).values())
    assert on_arrays == paths


@given(formulas(n_atoms=3, max_leaves=8))
@settings(max_examples=200, deadline=None, derandomize=True)
def test_initial_state_composed_from_its_obligations_is_its_unfolding(f: Formula) -> None:
    from common.ltlf import compiler
    from common.ltlf.end_values import prune_by_end_values
    from common.ltlf.params import CompileLimits
    from common.ltlf.semantics import nnf

    atoms = ("a", "b", "c")
    prog = compiler._Progression(atoms, compiler._Budget(CompileLimits()))
    g = prune_by_end_values(nnf(f), atoms)
    prog.declare_obligations(g)
    prog.build_constraint()
    assert prog.initial(g) == prog.unfold(g)


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_conjunction_of_eventualities_under_an_invariant_is_minimal(n: int) -> None:
    # Every state is a set of eventualities still pending (2^(n-1), plus the sink); the
    # initial state is the residual that asks for all of them again.
    text = " & ".join(["G p1", *(f"F p{i}" for i in range(2, n + 1))])
    dfa = compile_ltlf(text)
    assert dfa.n_states == 2 ** (n - 1) + 1
    assert_minimal_and_complete(dfa)
    f = parse(text)
    for trace in itertools.product(all_symbols(dfa.atoms), repeat=2):
        assert accepts(dfa, trace) == holds(f, trace)

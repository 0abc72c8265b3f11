"""r, b, restricted reachability, blocking, cycles and verdicts (paper eqs. 7-8)."""

from __future__ import annotations

import math

import pytest

from common.ltlf.analysis import (
    accepting_sinks,
    analyse,
    blocking_states,
    cyclic_components,
    distance_to_accept,
    forbidden_atoms,
    outgoing_atoms,
    path_counts,
    reachable,
    successor,
    verdict,
)
from common.ltlf.compiler import compile_ltlf

SEARCH = "F a"
SEQUENTIAL = "F(a & F(b & F c))"
AVOIDANCE = "F(a & F b) & G !c"
CONJUNCTIVE = "F(a & F b) & F(c & F d)"
DISJUNCTIVE = "(F(a & F b) & G !c) | (F(c & F d) & G !a)"


def test_search() -> None:
    dfa = compile_ltlf(SEARCH)
    q1 = successor(dfa, 0, {"a"})
    assert q1 == 1
    assert distance_to_accept(dfa) == (1, 0)
    assert path_counts(dfa) == (1, 1)
    assert successor(dfa, 0, set()) == 0
    assert outgoing_atoms(dfa, 0) == {"a"}
    assert verdict(dfa, q1) == "satisfied"
    assert verdict(dfa, 0) == "currently_violated"
    # The object has not been seen: acceptance is out of reach for now.
    assert blocking_states(dfa, allowed=set()) == {0}


def test_sequential_one_object_at_a_time() -> None:
    dfa = compile_ltlf(SEQUENTIAL)
    qa = successor(dfa, 0, {"a"})
    qb = successor(dfa, qa, {"b"})
    qc = successor(dfa, qb, {"c"})
    assert qc in dfa.accepting
    r = distance_to_accept(dfa, max_true=1)
    b = path_counts(dfa, max_true=1)
    assert [r[q] for q in (0, qa, qb, qc)] == [3, 2, 1, 0]
    assert [b[q] for q in (0, qa, qb, qc)] == [1, 1, 1, 1]
    # On the literal automaton one symbol {a, b, c} finishes the mission at once.
    assert distance_to_accept(dfa)[0] == 1
    assert path_counts(dfa)[0] == 4  # 0-qa-qb-qc, 0-qa-qc, 0-qb-qc, 0-qc
    # Outgoing atoms of the first stage include the shortcut atoms.
    assert outgoing_atoms(dfa, qb) == {"c"}
    # Only a and b seen so far: the end is out of reach, but the next stages are not.
    assert reachable(dfa, 0, allowed={"a", "b"}) == {0, qa, qb}
    assert distance_to_accept(dfa, allowed={"a", "b"})[0] == math.inf


def test_avoidance() -> None:
    dfa = compile_ltlf(AVOIDANCE)
    sink = successor(dfa, 0, {"c"})
    qa = successor(dfa, 0, {"a"})
    qab = successor(dfa, qa, {"b"})
    assert blocking_states(dfa) == {sink}
    assert verdict(dfa, sink) == "violated"
    assert verdict(dfa, qab) == "currently_satisfied"  # G !c still binds
    assert accepting_sinks(dfa) == frozenset()
    assert forbidden_atoms(dfa, 0) == {"c"}
    assert forbidden_atoms(dfa, qab) == {"c"}
    r = distance_to_accept(dfa, max_true=1)
    assert (r[0], r[qa], r[qab], r[sink]) == (2, 1, 0, math.inf)
    assert path_counts(dfa, max_true=1)[0] == 1
    # Reaching the forbidden object is never a way forward.
    assert sink not in reachable(dfa, 0, allowed={"a", "b"})


def test_conjunctive() -> None:
    dfa = compile_ltlf(CONJUNCTIVE)
    r = distance_to_accept(dfa, max_true=1)
    b = path_counts(dfa, max_true=1)
    assert r[0] == 4
    # Interleavings of two two-step chains: C(4, 2) = 6.
    assert b[0] == 6
    qa = successor(dfa, 0, {"a"})
    assert (r[qa], b[qa]) == (3, 3)
    assert blocking_states(dfa) == frozenset()
    assert analyse(dfa).acyclic


def test_disjunctive_with_one_branch_object_absent() -> None:
    dfa = compile_ltlf(DISJUNCTIVE)
    qa = successor(dfa, 0, {"a"})
    qc = successor(dfa, 0, {"c"})
    q_ab = successor(dfa, qa, {"b"})
    q_cd = successor(dfa, qc, {"d"})
    sink = successor(dfa, qa, {"c"})
    assert {q_ab, q_cd} == set(dfa.accepting)
    assert blocking_states(dfa) == {sink}
    full = analyse(dfa, max_true=1)
    assert full.r[0] == 2
    assert full.b[0] == 2  # two branches
    assert (full.b[qa], full.b[qc]) == (1, 1)

    # d does not exist in this house: the c-branch is a dead end once taken.
    no_d = analyse(dfa, allowed={"a", "b", "c"}, max_true=1)
    assert no_d.r[qc] == math.inf
    assert qc in no_d.blocking
    assert no_d.b[0] == 1
    assert no_d.r[0] == 2
    assert reachable(dfa, 0, allowed={"a", "b", "c"}, max_true=1) == {0, qa, qc, q_ab, sink}

    # a does not exist: only the c-branch remains.
    no_a = analyse(dfa, allowed={"b", "c", "d"}, max_true=1)
    assert no_a.b[0] == 1
    assert no_a.r[0] == 2
    assert qa not in reachable(dfa, 0, allowed={"b", "c", "d"})

    # After taking the a-branch, c is forbidden; after the c-branch, a is.
    assert forbidden_atoms(dfa, qa) == {"c"}
    assert forbidden_atoms(dfa, qc) == {"a"}


@pytest.mark.parametrize("text", [SEARCH, SEQUENTIAL, AVOIDANCE, CONJUNCTIVE, DISJUNCTIVE])
def test_families_are_acyclic(text: str) -> None:
    assert cyclic_components(compile_ltlf(text)) == ()


def test_cycles_are_reported_and_b_counts_the_condensation() -> None:
    dfa = compile_ltlf("G(a -> F b)")
    assert dfa.n_states == 2
    assert cyclic_components(dfa) == (frozenset({0, 1}),)
    res = analyse(dfa)
    assert not res.acyclic
    pending = successor(dfa, 0, {"a"})
    assert res.r[pending] == 1  # r stays exact
    assert res.b == (1, 1)  # the component holds an accepting state
    # A cycle next to an acyclic tail.
    dfa2 = compile_ltlf("G(a -> F b) & F c")
    comps = cyclic_components(dfa2)
    assert comps
    b = path_counts(dfa2)
    assert all(x >= 1 for x in b if x) and b[0] >= 1


def test_unsatisfiable_and_valid() -> None:
    never = compile_ltlf("false")
    assert never.n_states == 1
    assert blocking_states(never) == {0}
    assert path_counts(never) == (0,)
    always = compile_ltlf("true")
    assert accepting_sinks(always) == {0}
    assert verdict(always, 0) == "satisfied"

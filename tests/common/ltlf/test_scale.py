"""Automata far larger than a mission's: the transitions stay a shared diagram, the
edges and cubes are written out only when read, and the language is still right."""

from __future__ import annotations

import random
import time

import pytest

from common.ltlf.compiler import FormulaTooLarge, compile_ltlf
from common.ltlf.dfa import accepts, dfa_from_msg, dfa_to_msg, step
from common.ltlf.params import CompileLimits
from common.ltlf.parser import parse
from common.ltlf.semantics import holds
from common.msgs import Header
from tests.common.ltlf.mona_oracle import MONA


def gfand(n: int) -> str:
    """finite-synthesis-datasets' Patterns/GFand: 2^(n-1) + 1 states, ~3^(n-1) edges."""
    return " & ".join(["G p1", *(f"F p{i}" for i in range(2, n + 1))])


def random_trace(rng: random.Random, atoms: list[str], length: int) -> list[frozenset[str]]:
    return [frozenset(a for a in atoms if rng.random() < 0.8) for _ in range(length)]


def test_gfand_14_within_a_few_seconds() -> None:
    # 8193 states and 1.6 million guarded edges: written out as cubes (as before the
    # diagram was kept) this took 10 s of CPU time; MONA needs about 5 s.
    text = gfand(14)
    t0 = time.process_time()
    dfa = compile_ltlf(text, limits=CompileLimits(max_seconds=20.0))
    assert time.process_time() - t0 < 5.0
    assert dfa.n_states == 2**13 + 1
    f = parse(text)
    rng = random.Random(14)
    atoms = [f"p{i}" for i in range(1, 15)]
    for length in (1, 2, 5, 12, 30):
        for _ in range(40):
            trace = random_trace(rng, atoms, length)
            assert accepts(dfa, trace) == holds(f, trace)


def test_cubes_written_out_from_the_diagram_are_the_transitions() -> None:
    dfa = compile_ltlf(gfand(8))
    assert dfa.n_states == 129 and dfa.diagram is not None
    rng = random.Random(8)
    for q in rng.sample(range(dfa.n_states), 12):
        out = dfa.edges[q]
        assert [e.target for e in out] == sorted({e.target for e in out})
        for e in out:
            for cube in e.cubes:
                mask = sum(1 << i for i, v in enumerate(cube) if v == 1)
                assert step(dfa, q, {dfa.atoms[i] for i in range(8) if mask >> i & 1}) == e.target
        # The guards out of q are disjoint and cover every symbol.
        total = sum(2 ** sum(v == -1 for v in c) for e in out for c in e.cubes)
        assert total == 2**8
    # The wire form carries the cubes; rebuilt, it is the same automaton.
    back = dfa_from_msg(dfa_to_msg(dfa, Header(robot_id="r", stamp_s=0.0, seq=0), "gfand8"))
    assert back == dfa and back.diagram is None
    for _ in range(200):
        trace = random_trace(rng, list(dfa.atoms), 6)
        assert accepts(back, trace) == accepts(dfa, trace)


@pytest.mark.oracle
@pytest.mark.skipif(MONA is None, reason="MONA is not installed")
def test_gfand_equals_the_oracle() -> None:
    from tests.common.ltlf.test_oracle import check_against_oracle

    check_against_oracle(parse(gfand(7)))


def test_guard_cubes_are_bounded_without_writing_them() -> None:
    # GFand n=12: 2049 states; 3^11 edges of one cube each among the 2048 non-sink
    # states, each of which also has one edge to the sink (p1 false), and the sink's
    # loop.
    n_cubes = 3**11 + 2**11 + 1
    with pytest.raises(FormulaTooLarge, match=rf"{n_cubes} guard cubes, limit 100000"):
        compile_ltlf(gfand(12), limits=CompileLimits(max_cubes=100_000))
    dfa = compile_ltlf(gfand(12), limits=CompileLimits(max_cubes=n_cubes))
    assert dfa.diagram is not None and dfa.diagram.n_cubes() == n_cubes
    assert sum(len(e.cubes) for out in dfa.edges for e in out) == n_cubes

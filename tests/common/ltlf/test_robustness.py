"""No input crashes the LTLf front end: syntax errors at the end of a line, deep and
flat nesting, other line breaks, and random text all end in a formula, a clean
:class:`LtlfSyntaxError`, or a bounded :class:`FormulaTooLarge` refusal."""

from __future__ import annotations

import random
import time

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from common.ltlf.compiler import FormulaTooLarge, compile_ltlf
from common.ltlf.dfa import accepts
from common.ltlf.params import CompileLimits
from common.ltlf.parser import LtlfSyntaxError, parse
from common.ltlf.semantics import holds, nnf
from common.ltlf.syntax import And, Atom, Eventually, Or, depth, to_text


@pytest.mark.parametrize(
    ("text", "line", "column"),
    [
        ("a &\n", 1, 4),
        ("F\n", 1, 2),
        ("F(a & F b) &\n", 1, 13),
        ("a &\n\n\n", 1, 4),
        ("a\r& &", 2, 3),
        ("a\r\n& &", 2, 3),
        ("a\u2028& &", 2, 3),
        ("a\x85b", 2, 1),
    ],
)
def test_errors_at_line_ends_render(text: str, line: int, column: int) -> None:
    with pytest.raises(LtlfSyntaxError) as info:
        parse(text)
    err = info.value
    assert (err.line, err.column) == (line, column)
    rendered = err.render().splitlines()
    assert rendered[0].startswith(f"line {line}, column {column}:")
    assert rendered[2].index("^") - 2 == column - 1
    assert rendered[1][2:] == text.splitlines()[line - 1] if text.splitlines() else ""


def test_deep_nesting_parses_and_compiles() -> None:
    parens = "(" * 2000 + "a" + ")" * 2000
    assert parse(parens) == Atom("a")
    nested = "F(" * 1500 + "a" + ")" * 1500
    f = parse(nested)
    assert depth(f) == 1501
    chained = "F " * 3000 + "a"
    g = parse(chained)
    assert depth(g) == 3001
    assert parse(to_text(g)) == g
    assert nnf(g) == parse("F a")  # F F f = F f
    dfa = compile_ltlf(g)
    assert dfa.n_states == 2
    assert accepts(dfa, [frozenset(), frozenset({"a"})])
    assert holds(g, [frozenset(), frozenset({"a"})])


def test_flat_conjunction_is_one_node() -> None:
    terms = [f"a{i}" for i in range(2000)]
    f = parse(" & ".join(terms))
    assert isinstance(f, And) and len(f.operands) == 2000
    g = parse(" | ".join(terms))
    assert isinstance(g, Or) and len(g.operands) == 2000
    assert depth(f) == 2
    dfa = compile_ltlf(parse(" | ".join(f"F b{i}" for i in range(200))))
    assert dfa.n_states == 2
    # Parenthesised conjunctions stay nested (printing round-trips).
    h = parse("(a & b) & c")
    assert isinstance(h, And) and isinstance(h.operands[0], And)
    assert parse(to_text(h)) == h


def test_conjunction_of_many_eventualities_is_refused_quickly() -> None:
    # 2^20 states: refused at the state bound instead of exhausting memory.
    formula = " & ".join(f"F a{i}" for i in range(20))
    limits = CompileLimits(max_seconds=20.0, max_states=2000, max_memory_mb=1024.0)
    with pytest.raises(FormulaTooLarge, match=r"formula too large: \d+ states after"):
        compile_ltlf(formula, limits=limits)


def test_time_limit_is_enforced_inside_the_compiler() -> None:
    formula = " & ".join(f"F a{i}" for i in range(20))
    limits = CompileLimits(max_seconds=0.3, max_states=10**9, max_memory_mb=4096.0)
    t0 = time.monotonic()
    with pytest.raises(FormulaTooLarge, match=r"time limit 0\.3 s"):
        compile_ltlf(formula, limits=limits)
    # Generous: the bound is checked every few states and BDD nodes, not only at the end.
    assert time.monotonic() - t0 < 5.0


def test_memory_limit_is_enforced_inside_the_compiler() -> None:
    formula = " & ".join(f"F a{i}" for i in range(20))
    limits = CompileLimits(max_seconds=60.0, max_states=10**9, max_memory_mb=20.0)
    with pytest.raises(FormulaTooLarge, match="memory grew"):
        compile_ltlf(formula, limits=limits)


def test_refusal_is_a_value_error() -> None:
    # Callers that reject bad formulas (ValueError) reject these too.
    assert issubclass(FormulaTooLarge, ValueError)


_SOUP = [
    "a", "b", "c", "true", "false", "!", "&", "|", "->", "<->", "(", ")", "F", "G",
    "X", "WX", "U", "R", "W", " ", "\n", "\r", "\u2028", "\t", "#", "&&", "GF", "Fa",
]  # fmt: skip


def _check_text(text: str) -> None:
    try:
        f = parse(text)
    except LtlfSyntaxError as err:
        err.render()
        return
    try:
        dfa = compile_ltlf(f, limits=CompileLimits(max_seconds=0.5, max_states=2000))
    except FormulaTooLarge:
        return
    trace = [frozenset({"a"}), frozenset({"b", "c"}), frozenset()]
    assert accepts(dfa, trace) == holds(f, trace), text


@given(st.text(max_size=40))
@settings(max_examples=300, deadline=None, derandomize=True)
def test_fuzz_random_strings(text: str) -> None:
    _check_text(text)


@given(st.lists(st.sampled_from(_SOUP), max_size=30))
@settings(max_examples=600, deadline=None, derandomize=True)
def test_fuzz_token_soup(tokens: list[str]) -> None:
    _check_text(" ".join(tokens))
    _check_text("".join(tokens))


def test_fuzz_deep_and_flat_nesting() -> None:
    rng = random.Random(7)
    for _ in range(16):
        n = rng.randrange(1, 1500)
        op = rng.choice(["F(", "G(", "X(", "!(", "(", "a U (", "a & ("])
        close = ")" * n if rng.random() < 0.8 else ")" * rng.randrange(0, n + 2)
        _check_text(op * n + rng.choice(["a", "b", ""]) + close)
        sep = rng.choice([" & ", " | ", " -> ", " <-> ", " U ", " & & "])
        _check_text(sep.join(rng.choice(["a", "b", "F c", "X a"]) for _ in range(n)))


def test_formula_equality_and_hash_do_not_recurse() -> None:
    f: object = Atom("a")
    g: object = Atom("a")
    for _ in range(50_000):
        f, g = Eventually(f), Eventually(g)  # type: ignore[arg-type]
    assert f == g and hash(f) == hash(g)
    assert f != Eventually(g)  # type: ignore[arg-type]

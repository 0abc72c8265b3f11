"""Parser: precedence, round trips, and errors that point at the right place."""

from __future__ import annotations

import pytest
from hypothesis import given, settings

from common.ltlf.parser import LtlfSyntaxError, atom_offsets, parse
from common.ltlf.syntax import (
    Always,
    And,
    Atom,
    Eventually,
    FalseF,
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
    atoms_of,
    to_text,
)
from tests.common.ltlf.strategies import formulas

a, b, c = Atom("a"), Atom("b"), Atom("c")


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("a", a),
        ("true", TrueF()),
        ("false", FalseF()),
        ("!a & b", And(Not(a), b)),
        ("a & b | c", Or(And(a, b), c)),
        ("a | b & c", Or(a, And(b, c))),
        ("a -> b -> c", Implies(a, Implies(b, c))),
        ("a <-> b -> c", Iff(a, Implies(b, c))),
        ("a U b U c", Until(a, Until(b, c))),
        ("a U b & c", And(Until(a, b), c)),
        ("F a U b", Until(Eventually(a), b)),
        ("a R b", Release(a, b)),
        ("a W b", WeakUntil(a, b)),
        ("X WX a", Next(WeakNext(a))),
        ("G !F a", Always(Not(Eventually(a)))),
        ("F(a & F b) & G !c", And(Eventually(And(a, Eventually(b))), Always(Not(c)))),
        ("GF a", None),
    ],
)
def test_precedence(text: str, expected: object) -> None:
    if expected is None:
        with pytest.raises(LtlfSyntaxError):
            parse(text)
    else:
        assert parse(text) == expected


def test_whitespace_and_lines_do_not_matter() -> None:
    assert parse("F(\n  a &\n  F b)") == parse("F(a & F b)")


@given(formulas())
@settings(max_examples=200, deadline=None, derandomize=True)
def test_printing_round_trips(f: object) -> None:
    from common.ltlf.syntax import Formula

    assert isinstance(f, Formula)
    assert parse(to_text(f)) == f
    assert parse(to_text(f, full_parens=True)) == f


@pytest.mark.parametrize(
    ("text", "line", "column", "fragment"),
    [
        ("F(a & b", 1, 2, "never closed"),
        ("F(a & ", 1, 7, "operand is expected"),
        ("F(a & b))", 1, 9, "unmatched ')'"),
        ("a & & b", 1, 5, "left operand"),
        ("a # b", 1, 3, "unexpected character"),
        ("F(a &\n   Fb)", 2, 4, "unknown operator 'Fb'"),
        ("", 1, 1, "empty formula"),
        ("U a", 1, 1, "left operand"),
        ("()", 1, 2, "empty parentheses"),
        ("a b", 1, 3, "unexpected 'b'"),
        ("(a b)", 1, 4, "expected ')'"),
        ("F", 1, 2, "operand is expected"),
    ],
)
def test_errors_name_line_and_column(text: str, line: int, column: int, fragment: str) -> None:
    with pytest.raises(LtlfSyntaxError) as info:
        parse(text)
    err = info.value
    assert (err.line, err.column) == (line, column)
    assert fragment in err.message
    rendered = str(err).splitlines()
    assert rendered[0].startswith(f"line {line}, column {column}:")
    # The caret sits under the offending character of the offending line.
    assert rendered[2].index("^") - 2 == column - 1
    if text.strip():
        assert rendered[1][2:] == text.splitlines()[line - 1]


def test_atoms_in_order_of_first_occurrence() -> None:
    f = parse("G !c & F(b & F a) | c")
    assert atoms_of(f) == ("c", "b", "a")
    assert atom_offsets("G !c & F(b & F a)") == {"c": 3, "b": 9, "a": 15}

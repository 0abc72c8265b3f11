"""Mission files: every file in missions/ loads and compiles; errors name the position."""

from __future__ import annotations

from pathlib import Path

import pytest

from common.ltlf.analysis import analyse, cyclic_components, successor
from common.ltlf.compiler import compile_ltlf
from common.ltlf.mission_file import (
    MissionFileError,
    atom_dwell_s,
    declared_placeholders,
    load_mission,
    one_object_symbols,
    parse_mission,
    parse_placeholders,
)

MISSIONS = Path(__file__).resolve().parents[3] / "missions"
FILL = {"a": "fridge", "b": "bed", "c": "sofa", "d": "television"}


@pytest.mark.parametrize("path", sorted(MISSIONS.glob("*.yaml")), ids=lambda p: p.name)
def test_every_mission_file_loads_and_compiles(path: Path) -> None:
    names = declared_placeholders(path)
    spec = load_mission(path, {k: FILL[k] for k in names})
    assert spec.description
    dfa = compile_ltlf(spec.formula, tuple(spec.atoms))
    assert dfa.accepting
    assert cyclic_components(dfa) == ()  # the paper's planner assumes acyclic automata
    assert all("{" not in a.object for a in spec.atoms.values())


def test_paper_example() -> None:
    spec = load_mission(MISSIONS / "laundry.yaml")
    assert spec.formula == "F(wash & F bed) & G !sofa"
    assert spec.atoms["wash"].object == "washing machine"
    assert atom_dwell_s(spec, 5.0) == {"wash": 10.0, "bed": 90.0, "sofa": 0.0}


def test_default_mission() -> None:
    spec = load_mission(MISSIONS / "find_fridge.yaml")
    assert spec.formula == "F fridge"
    assert atom_dwell_s(spec, 5.0) == {"fridge": 5.0}


def test_family_placeholders_fill_objects_and_text() -> None:
    spec = load_mission(MISSIONS / "family_disjunctive.yaml", FILL)
    assert spec.atoms["a"].object == "fridge"
    assert spec.atoms["near_a"].object == "fridge"
    assert "television" in spec.description
    dwell = atom_dwell_s(spec, 5.0)
    assert dwell["near_a"] == 0.0 and dwell["a"] == 5.0


def test_disjunctive_file_with_one_object_absent() -> None:
    spec = load_mission(MISSIONS / "family_disjunctive.yaml", FILL)
    dfa = compile_ltlf(spec.formula, tuple(spec.atoms))
    symbols = one_object_symbols(spec, atom_dwell_s(spec, 5.0))
    assert frozenset({"a", "near_a"}) in symbols and frozenset({"near_a"}) in symbols
    assert frozenset({"a"}) not in symbols  # staying at the fridge means being near it
    at_c = successor(dfa, 0, {"c", "near_c"})
    at_a = successor(dfa, 0, {"a", "near_a"})
    # No television in the house: only the a-branch can finish.
    seen = {"a", "b", "c", "near_a", "near_c"}
    full = analyse(dfa, symbols=symbols)
    no_d = analyse(dfa, allowed=seen, symbols=symbols)
    assert full.r[0] == no_d.r[0] == 2
    assert full.b[at_c] == 1 and at_c in no_d.blocking
    assert no_d.r[at_a] == 1 and at_a not in no_d.blocking
    # Each branch is entered straight or after only passing by its first object.
    assert (full.b[0], no_d.b[0]) == (4, 2)


def test_dwell_default_by_polarity() -> None:
    spec = parse_mission(
        "name: x\nformula: F a & G !b & (c -> F a)\natoms:\n  a: {object: fridge}\n"
        "  b: {object: sofa}\n  c: {object: bed}\n"
    )
    # c occurs only negated once the implication is expanded.
    assert atom_dwell_s(spec, 5.0) == {"a": 5.0, "b": 0.0, "c": 0.0}


def test_categories_are_normalised() -> None:
    spec = parse_mission("name: x\nformula: F t\natoms:\n  t: {object: '  Dining   Table '}\n")
    assert spec.atoms["t"].object == "dining table"
    assert parse_placeholders("a=fridge, b=dining table") == {"a": "fridge", "b": "dining table"}
    with pytest.raises(ValueError):
        parse_placeholders("a")


def error_of(text: str, placeholders: dict[str, str] | None = None) -> MissionFileError:
    with pytest.raises(MissionFileError) as info:
        parse_mission(text, "m.yaml", placeholders)
    return info.value


def test_yaml_error_position() -> None:
    err = error_of("name: x\nformula: F a\natoms:\n  a: {object: fridge\n")
    assert err.line is not None and err.line >= 4
    assert str(err).startswith("m.yaml:")
    assert "invalid YAML" in str(err)


def test_formula_error_has_caret() -> None:
    err = error_of("name: x\nformula: F(a & )\natoms:\n  a: {object: fridge}\n")
    assert (err.line, err.column) == (2, 10)
    text = str(err)
    assert "line 1, column 7" in text
    assert text.splitlines()[-1].strip() == "^"
    assert text.splitlines()[-1].index("^") - text.splitlines()[-2].index("F") == 6


def test_unknown_and_unused_atoms() -> None:
    err = error_of("name: x\nformula: F(a & F bed)\natoms:\n  a: {object: fridge}\n")
    assert "atom 'bed' is not declared" in err.message
    assert "line 1, column 9" in err.message
    err = error_of("name: x\nformula: F a\natoms:\n  a: {object: fridge}\n  b: {object: bed}\n")
    assert (err.line, "declared but") == (5, "declared but") and "'b'" in err.message


def test_placeholder_errors() -> None:
    text = "name: x\nplaceholders: [a, b]\nformula: F(a & F b)\natoms:\n" + (
        "  a: {object: '{a}'}\n  b: {object: '{b}'}\n"
    )
    assert "not filled" in error_of(text).message
    assert "['b'] are not filled" in error_of(text, {"a": "fridge"}).message
    assert "unknown placeholders ['z']" in error_of(text, {"a": "x", "b": "y", "z": "w"}).message
    undeclared = "name: x\nformula: F a\natoms:\n  a: {object: '{q}'}\n"
    assert "placeholder 'q' is not declared" in error_of(undeclared).message


@pytest.mark.parametrize(
    ("text", "fragment"),
    [
        ("- a\n- b\n", "a mapping"),
        ("name: x\nformula: F a\n", "missing key 'atoms'"),
        ("name: x\nformula: F a\natoms: {a: {object: fridge}}\nextra: 1\n", "unknown key 'extra'"),
        ("name: x\nformula: F a\natoms:\n  a: {object: fridge, dwell_s: -1}\n", ">= 0"),
        ("name: x\nformula: F a\natoms:\n  a: {object: fridge, dwell_s: soon}\n", "a number"),
        ("name: x\nformula: F a\natoms:\n  a: {dwell_s: 1}\n", "needs an object"),
        ("name: x\nformula: F A\natoms:\n  A: {object: fridge}\n", "must match"),
        ("name: x\nformula: F a\natoms: []\n", "non-empty mapping"),
    ],
)
def test_structure_errors(text: str, fragment: str) -> None:
    assert fragment in error_of(text).message


def test_missing_file() -> None:
    with pytest.raises(MissionFileError, match="cannot read"):
        load_mission(MISSIONS / "no_such_mission.yaml")

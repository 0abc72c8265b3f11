"""Other tools' syntax (lydia/Spot, LTLf2DFA) read into ours, and the datasets bench on a
few formulas typed in from the public sets (whitemech/finite-synthesis-datasets,
Patterns and Counter families; lydia's ltlf_1 style with a MONA header line)."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from bench import ltlf_datasets
from common.ltlf.compiler import compile_ltlf
from common.ltlf.dfa import accepts
from common.ltlf.dialects import parse_dialect
from common.ltlf.parser import LtlfSyntaxError, parse


@pytest.mark.parametrize(
    ("text", "dialect", "ours"),
    [
        ("X[!] a", "lydia", "X a"),
        ("X a", "lydia", "WX a"),
        ("X a", "ltlf2dfa", "X a"),
        ("WX a", "ltlf2dfa", "WX a"),
        ("a && b || ~c", "lydia", "a & b | !c"),
        ("a V b", "lydia", "a R b"),
        ("a => b <=> c", "ltlf2dfa", "a -> b <-> c"),
        ("tt U ff", "lydia", "true U false"),
        ("TRUE & False", "ltlf2dfa", "true & false"),
        ("G(P1 -> F Req)", "lydia", "G(p1 -> F req)"),
        ("F last", "ltlf2dfa", "F (WX false)"),
        ("X[!] F(counter_0 && !inc)", "lydia", "X F(counter_0 & !inc)"),
    ],
)
def test_dialect_mapping(text: str, dialect: str, ours: str) -> None:
    assert parse_dialect(text, dialect) == parse(ours)  # type: ignore[arg-type]


def test_strong_and_weak_next_differ_at_the_end() -> None:
    strong = compile_ltlf(parse_dialect("X[!] true", "lydia"))
    weak = compile_ltlf(parse_dialect("X true", "lydia"))
    one = [frozenset[str]()]
    assert not accepts(strong, one) and accepts(weak, one)


@pytest.mark.parametrize(
    ("text", "fragment", "column"),
    [
        ("a M b", "not supported", 3),
        ("P1 & p1", "same in lower case", 6),
        ("a &&", "operand is expected", 5),
        ("X[!]", "operand is expected", 5),
        ("a # b", "unexpected character", 3),
    ],
)
def test_dialect_errors(text: str, fragment: str, column: int) -> None:
    with pytest.raises(LtlfSyntaxError) as info:
        parse_dialect(text, "lydia")
    assert fragment in info.value.message
    assert info.value.column == column


#: A handful of formulas from the public sets (Patterns/Uright, Patterns/GFand,
#: Two-player-Game/Single-Counter), typed in.
TYPED_IN = {
    "Uright/uright04.ltlf": "p1 U (p2 U (p3 U p4))",
    "GFand/gfand03.ltlf": "(G(p1)) & (F(p2)) & (F(p3))",
    "Counter/counter_01.ltlf": (
        "((X[!] counter_0 -> init_counter_0) && (init_counter_0 -> X counter_0)) && "
        "(G ((!inc -> X[!] inc)) -> (X[!] G ((X[!] carry_0 -> inc) && (inc -> X carry_0) "
        "&& ((X[!] counter_0 -> !(counter_0 <-> X[!] carry_0)) && "
        "(!(counter_0 <-> X carry_0) -> X counter_0))) && X[!] F (!counter_0)))"
    ),
    "ltlf_1/001.mona": "#(G (p1 -> X p2)) & F p1\nm2l-str;\n",
}


def _write(root: Path) -> None:
    for name, text in TYPED_IN.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    (root / "Uright" / "uright04.part").write_text(".inputs: p1\n", encoding="utf-8")


def test_discover_reads_both_file_kinds(tmp_path: Path) -> None:
    _write(tmp_path)
    items = {(i.family, i.name): i for i in ltlf_datasets.discover(tmp_path)}
    assert set(items) == {
        ("Uright", "uright04"),
        ("GFand", "gfand03"),
        ("Counter", "counter_01"),
        ("ltlf_1", "001"),
    }
    assert items[("ltlf_1", "001")].dialect == "ltlf2dfa"
    assert items[("ltlf_1", "001")].text == "(G (p1 -> X p2)) & F p1"
    assert items[("Counter", "counter_01")].dialect == "lydia"


@pytest.mark.skipif(shutil.which("mona") is None, reason="MONA is not installed")
def test_datasets_bench_agrees_with_mona(tmp_path: Path) -> None:
    _write(tmp_path)
    result = ltlf_datasets.run(
        tmp_path, "auto", timeout_s=20.0, memory_gb=2.0, every=1, progress=False
    )
    rows = {r["name"]: r for r in result["rows"]}
    assert set(rows) == {"uright04", "gfand03", "counter_01", "001"}
    for row in rows.values():
        assert row["oracle"] == "equal (exact)", row
        assert row["ours_states"] == row["mona_states"]
        # MONA timed compiling only; the printing run (for the oracle) reported apart.
        assert row["mona_s"] > 0 and row["extra"]["mona_printing_s"] > 0
    assert rows["uright04"]["ours_states"] == 5
    assert rows["gfand03"]["ours_states"] == 5
    text = ltlf_datasets.render(result["summaries"], 20.0)
    assert "Uright" in text and "DISAGREES" not in text


def test_same_language_rejects_a_wrong_automaton() -> None:
    good = compile_ltlf("F(a & F b)")
    mona = ltlf_datasets.MonaDfa(
        variables=("a", "b"),
        initial=1,
        accepting=frozenset({3}),
        transitions={
            0: [("XX", 1)],
            1: [("0X", 1), ("1X", 2)],
            2: [("X0", 2), ("X1", 3)],
            3: [("XX", 3)],
        },
    )

    def as_json(dfa: object) -> dict[str, object]:
        from common.ltlf.dfa import Dfa

        assert isinstance(dfa, Dfa)
        return {
            "atoms": list(dfa.atoms),
            "initial": dfa.initial,
            "accepting": sorted(dfa.accepting),
            "edges": [[(e.target, [list(c) for c in e.cubes]) for e in o] for o in dfa.edges],
        }

    # MONA's "F(a & X F b)"-like automaton above differs from ours on [{a, b}].
    assert ltlf_datasets.same_language(as_json(good), mona, 10.0) == ""
    strict = compile_ltlf("F(a & X F b)")
    assert ltlf_datasets.same_language(as_json(strict), mona, 10.0) == "exact"

    def as_diagram(dfa: object) -> dict[str, object]:
        from common.ltlf.dfa import Dfa

        assert isinstance(dfa, Dfa) and dfa.diagram is not None
        d = dfa.diagram
        return {
            "atoms": list(dfa.atoms),
            "initial": dfa.initial,
            "accepting": sorted(dfa.accepting),
            "diagram": {k: list(getattr(d, k)) for k in ("var", "lo", "hi", "roots")},
        }

    # Automata too large to ship as cubes are shipped as their diagram (sampled check).
    assert ltlf_datasets.same_language(as_diagram(good), mona, 10.0) == ""
    assert ltlf_datasets.same_language(as_diagram(strict), mona, 10.0) == "sampled"

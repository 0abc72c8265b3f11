"""`coexplore mission check|show`."""

from __future__ import annotations

from pathlib import Path

import pytest

from services.mission.cli import main

MISSIONS = Path(__file__).resolve().parents[3] / "missions"


def test_check_prints_states_and_analysis(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(MISSIONS / "laundry.yaml")]) == 0
    out = capsys.readouterr().out
    assert "automaton: 4 states, initial 0, accepting 3" in out
    assert "acyclic up to self-loops" in out
    assert "blocking states: 1" in out
    assert "'washing machine', dwell 10 s" in out
    # State 0: r=1, b=2 on the literal automaton; r=2, b=1 one object at a time.
    row0 = next(line for line in out.splitlines() if line.startswith("    0 "))
    assert row0.split()[1:5] == ["1", "2", "|", "2"]
    assert "0 -> 1: sofa" in out


def test_check_family_without_placeholders(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["check", str(MISSIONS / "family_sequential.yaml")]) == 0
    assert "4 states" in capsys.readouterr().out
    args = [
        "check",
        str(MISSIONS / "family_sequential.yaml"),
        "--placeholders",
        "a=sink,b=bed,c=sofa",
    ]
    assert main(args) == 0
    assert "'sink', dwell 5 s" in capsys.readouterr().out


def test_check_reports_cycles(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "resp.yaml"
    f.write_text("name: r\nformula: G(a -> F b)\natoms:\n  a: {object: sink}\n  b: {object: bed}\n")
    assert main(["check", str(f)]) == 0
    assert "cycles beyond self-loops: {0, 1}" in capsys.readouterr().out


def test_bad_file_exits_1_with_caret(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "bad.yaml"
    f.write_text("name: x\nformula: F(a &  & b)\natoms:\n  a: {object: fridge}\n")
    assert main(["check", str(f)]) == 1
    err = capsys.readouterr().err
    assert "bad.yaml:2:10" in err and "line 1, column 8" in err
    lines = err.rstrip().splitlines()
    assert lines[-1].index("^") == lines[-2].index("F(") + 7


def test_show_writes_a_png(tmp_path: Path) -> None:
    out = tmp_path / "dfa.png"
    args = ["show", str(MISSIONS / "family_disjunctive.yaml"), "--png", str(out)]
    assert main([*args, "--placeholders", "a=fridge,b=bed,c=sofa,d=television"]) == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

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


def test_check_explains_a_missing_file_or_a_yaml_error_without_a_traceback(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    missing = tmp_path / "nope.yaml"
    assert main(["check", str(missing)]) == 1
    err = capsys.readouterr().err
    assert str(missing) in err and "cannot read" in err and "Traceback" not in err
    broken = tmp_path / "broken.yaml"
    broken.write_text("name: x\nformula: [F a\natoms: {a: {object: sofa}}\n")
    assert main(["check", str(broken)]) == 1
    err = capsys.readouterr().err
    assert f"{broken}:" in err and "Traceback" not in err


def test_a_family_checked_without_placeholders_says_so_and_cannot_be_set(
    capsys: pytest.CaptureFixture[str],
) -> None:
    family = str(MISSIONS / "family_sequential.yaml")
    assert main(["check", family]) == 0
    err = capsys.readouterr().err
    assert "mission family" in err and "--placeholders a=CATEGORY" in err
    assert "warning" not in err  # the placeholders are not unknown categories
    assert main(["set", family, "--connect", "tcp/127.0.0.1:1"]) == 2
    assert "give --placeholders" in capsys.readouterr().err


def test_unknown_categories_are_warned_with_the_nearest_known(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    odd = tmp_path / "odd.yaml"
    odd.write_text(
        "name: odd\nformula: F u & F f & F c\natoms:\n"
        "  u: {object: unicorn}\n  f: {object: fridg}\n  c: {object: couch}\n"
    )
    assert main(["check", str(odd)]) == 0
    err = capsys.readouterr().err
    assert "'unicorn' is not one the houses or the detector know" in err
    assert "'fridg'" in err and "nearest known: fridge" in err
    assert "couch" not in err  # a synonym of sofa

"""A long Table I run in pieces: each finished episode is journalled as it ends, and
``--resume`` runs only the episodes not yet recorded at the same revision."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

import bench.table1 as table1
from bench.benchmark import EpisodeRecord, EpisodeSpec

ARGS = [
    "--houses",
    "generated",
    "--n-houses",
    "1",
    "--families",
    "search,sequential",
    "--methods",
    "frontier_then_target",
    "--instantiations",
    "1",
    "--starts",
    "1",
    "--no-negative",
    "--max-sim-time",
    "4",
    "--jobs",
    "1",
]


@pytest.fixture
def counted(monkeypatch: pytest.MonkeyPatch) -> list[list[str]]:
    """The keys of the episodes each call of ``run_all`` was given."""
    calls: list[list[str]] = []
    real = table1.run_all

    def run_all(specs: list[EpisodeSpec], *args: Any, **kwargs: Any) -> list[EpisodeRecord]:
        calls.append([s.key for s in specs])
        return real(specs, *args, **kwargs)

    monkeypatch.setattr(table1, "run_all", run_all)
    monkeypatch.setattr(table1, "versions", lambda: {"revision": "abc123"})
    return calls


def _results(out: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads(
        (out / "generated" / "results.json").read_text(encoding="utf-8")
    )
    return data


def test_a_killed_run_is_resumed_without_its_finished_episodes(
    tmp_path: Path, counted: list[list[str]]
) -> None:
    out = tmp_path / "t1"
    assert table1.main([*ARGS, "--out", str(out)]) == 0
    first = _results(out)
    assert len(first["records"]) == 2 and not first["unfinished"]
    journal = out / "generated" / table1.JOURNAL
    lines = journal.read_text(encoding="utf-8").splitlines()
    assert len(lines) == 2  # one line per episode, written as each ended

    # Killed outright after the first episode: no results.json, the journal cut short.
    (out / "generated" / "results.json").unlink()
    journal.write_text(lines[0] + "\n" + lines[1][:40], encoding="utf-8")
    assert table1.main([*ARGS, "--out", str(out), "--resume"]) == 0
    assert counted[-1] == [first["records"][1]["spec"]["method"] + "-sequential-generated_1-i0-s0"]
    again = _results(out)
    assert [r["spec"] for r in again["records"]] == [r["spec"] for r in first["records"]]
    assert again["records"][0] == first["records"][0]  # kept as recorded
    # The same episode run again is the same episode (seeded).
    assert again["records"][1]["trajectory_sha256"] == first["records"][1]["trajectory_sha256"]

    # Everything recorded: a resume runs nothing and keeps the table.
    assert table1.main([*ARGS, "--out", str(out), "--resume"]) == 0
    assert counted[-1] == []
    assert [r["spec"] for r in _results(out)["records"]] == [r["spec"] for r in first["records"]]


def test_records_of_another_revision_are_run_again(
    tmp_path: Path, counted: list[list[str]], monkeypatch: pytest.MonkeyPatch
) -> None:
    out = tmp_path / "t1"
    assert table1.main([*ARGS, "--out", str(out)]) == 0
    monkeypatch.setattr(table1, "versions", lambda: {"revision": "def456"})
    assert table1.main([*ARGS, "--out", str(out), "--resume"]) == 0
    assert len(counted[-1]) == 2
    assert (out / "generated" / (table1.JOURNAL + ".previous")).exists() is False
    # A fresh run (no --resume) keeps the earlier journal aside.
    assert table1.main([*ARGS, "--out", str(out)]) == 0
    assert (out / "generated" / (table1.JOURNAL + ".previous")).exists()


def test_a_run_before_journals_is_resumed_from_its_results(
    tmp_path: Path, counted: list[list[str]]
) -> None:
    out = tmp_path / "t1"
    assert table1.main([*ARGS, "--out", str(out)]) == 0
    (out / "generated" / table1.JOURNAL).unlink()
    assert table1.main([*ARGS, "--out", str(out), "--resume"]) == 0
    assert counted[-1] == []
    # carried into the journal, so that a later resume finds them there
    assert len((out / "generated" / table1.JOURNAL).read_text().splitlines()) == 2

"""``coexplore bench table1``: the paper's Table I (§VI-§VII) judged against the ground
truth; ``table2`` (No hints, Table II) and ``table4`` (value sweeps, Table IV) share it.

    coexplore bench table1 [--quick] [--houses generated|DIR ...] [--methods a,b]
                           [--families f,g] [--jobs N] [--json F] [--out DIR]
                           [--pictures] [--replay RESULTS.json] [--resume]

Each house set gets its own table. ``--out DIR`` (default ``docs/results/<table>``)
receives, per set, ``results.json`` (the command, seeds, versions, every episode spec and
record: ``--replay`` reads it), ``table.md``, ``episodes.csv`` and, with ``--pictures``,
one PNG per episode. See :mod:`bench.benchmark` for the episodes and the metrics.

A long run keeps what it finished: each episode's record is appended to the set's
``records.jsonl`` as it ends (a run killed outright loses only the episodes under way),
and ``results.json`` is written at the end or on Ctrl-C / SIGTERM. ``--resume`` runs the
same command again without the episodes already recorded in ``--out`` at the same
revision (its ``records.jsonl``, or the ``results.json`` of a run from before journals):
a run of many hours can be done in pieces.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import signal
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from bench.benchmark import (
    DEFAULT_DEV_HOUSES,
    FAMILIES,
    REPO,
    EpisodeRecord,
    EpisodeSpec,
    Progress,
    csv_rows,
    markdown_table,
    metrics,
    parse_method,
    plan_episodes,
    run_all,
    versions,
)


@dataclass(frozen=True)
class TableKind:
    """What a table runs by default (full and ``--quick``)."""

    name: str
    title: str
    methods: tuple[str, ...]
    quick_methods: tuple[str, ...]
    families: tuple[str, ...]
    houses: int
    instantiations: int
    starts: int
    negative: bool


def _strategies() -> tuple[str, ...]:
    from services.planner.node import STRATEGIES

    return tuple(STRATEGIES)


def table1_kind() -> TableKind:
    names = _strategies()
    order = (
        "known_map",
        "fuel",
        "vlfm",
        "greedy_st",
        "percep_ltl",
        "coexplore",
        "coexplore_verified",
    )
    methods = tuple(n for n in order if n in names) or ("coexplore",)
    if "frontier_then_target" in names and len(methods) < 3:
        methods = (*methods, "frontier_then_target")
    return TableKind(
        "table1",
        "Table I: the five mission families",
        methods,
        ("coexplore", "frontier_then_target"),
        tuple(FAMILIES),
        houses=4,
        instantiations=3,
        starts=3,
        negative=True,
    )


def table2_kind() -> TableKind:
    return TableKind(
        "table2",
        "Table II: ablation of the semantic hints",
        ("coexplore", "coexplore_no_hints"),
        ("coexplore", "coexplore_no_hints"),
        ("search", "conjunctive", "sequential"),
        houses=5,
        instantiations=1,
        starts=3,
        negative=False,
    )


def table4_kind() -> TableKind:
    sweeps = ["coexplore"]
    for v in ("0", "0.25", "0.5", "0.75"):
        sweeps.append(f"coexplore@planner.v_max={v}")
    for v in ("0", "0.25", "0.5", "0.75"):
        sweeps.append(f"coexplore@planner.semantic_scale={v}")
    for v in ("0.25", "0.5", "0.75", "1"):
        sweeps.append(f"coexplore@planner.v_g={v}")
    return TableKind(
        "table4",
        "Table IV: value sensitivity (nested sequential mission)",
        tuple(sweeps),
        ("coexplore", "coexplore@planner.v_max=0.5"),
        ("sequential",),
        houses=4,
        instantiations=1,
        starts=3,
        negative=False,
    )


#: The mechanisms of ``coexplore_verified`` (``settings.verification``), one ablation row each.
VERIFIED_MECHANISMS = (
    "retire",
    "verify_credit",
    "credit_walk_up",
    "belief_values",
    "look_again",
    "reorder",
)


def verified_kind() -> TableKind:
    off = tuple(f"coexplore_verified@verification.{m}=false" for m in VERIFIED_MECHANISMS)
    return TableKind(
        "verified",
        "Beyond the paper: missions a mistaken VLM cannot fool (each mechanism turned off)",
        ("coexplore", "coexplore_verified", *off),
        ("coexplore", "coexplore_verified"),
        ("search", "conjunctive", "disjunctive"),
        houses=4,
        instantiations=1,
        starts=2,
        negative=True,
    )


KINDS = {
    "table1": table1_kind,
    "table2": table2_kind,
    "table4": table4_kind,
    "verified": verified_kind,
}


def parser(kind: TableKind) -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=f"coexplore bench {kind.name}", description=kind.title)
    p.add_argument("--quick", action="store_true", help="one house per family, one episode each")
    p.add_argument(
        "--houses",
        action="append",
        help="'generated' or a folder of ProcTHOR house JSON (repeatable); default: both "
        "generated and the development set",
    )
    p.add_argument("--methods", help=f"comma list (default {','.join(kind.methods)})")
    p.add_argument("--families", help=f"comma list (default {','.join(kind.families)})")
    p.add_argument("--n-houses", type=int, default=None, help="houses per set")
    p.add_argument("--instantiations", type=int, default=None)
    p.add_argument("--starts", type=int, default=None)
    p.add_argument("--no-negative", action="store_true", help="leave out the negative set")
    p.add_argument("--seed", type=int, default=0, help="the benchmark's seed")
    p.add_argument("--max-sim-time", type=float, default=None, help="[s], default 600")
    p.add_argument("--jobs", type=int, default=os.cpu_count() or 1)
    p.add_argument("--json", metavar="FILE", help="write the metrics as JSON")
    p.add_argument("--out", metavar="DIR", help=f"default docs/results/{kind.name}")
    p.add_argument("--pictures", action="store_true", help="a PNG per episode")
    p.add_argument("--replay", metavar="RESULTS", help="run the episodes of a results.json")
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the episodes already recorded in --out at this revision; run the rest",
    )
    return p


JOURNAL = "records.jsonl"


@dataclass(frozen=True)
class Resumed:
    """What an earlier run of the same set left in its ``--out`` folder."""

    #: Records of planned episodes, by their spec's JSON (one per episode).
    records: dict[str, EpisodeRecord]
    #: Wall time [s] of the earlier runs (each run: until its last record).
    wall_s: float
    #: Records not reused: another revision, or an episode not in this plan.
    skipped: int


def _spec_key(spec: EpisodeSpec) -> str:
    return json.dumps(spec.to_json(), sort_keys=True)


def load_resumed(out: Path, revision: str, planned: Sequence[EpisodeSpec]) -> Resumed:
    """The records in ``out`` of episodes in ``planned`` run at ``revision``: from its
    ``records.jsonl`` (every run's records, each line ``{"run", "revision",
    "run_wall_s", "record"}``), or from its ``results.json`` when there is no journal
    (a run before journals). A revision with local changes ("+dirty") is never reused,
    its code not being known; a line cut short by a kill is skipped."""
    wanted = {_spec_key(s) for s in planned}
    found: dict[str, EpisodeRecord] = {}
    skipped = 0
    walls: dict[str, float] = {}
    reusable = not revision.endswith("+dirty")

    def keep(run: str, rev: str, wall_s: float, record: EpisodeRecord) -> None:
        nonlocal skipped
        key = _spec_key(record.spec)
        if not reusable or rev != revision or key not in wanted or key in found:
            skipped += 1
            return
        found[key] = record
        walls[run] = max(walls.get(run, 0.0), wall_s)

    journal = out / JOURNAL
    results = out / "results.json"
    if journal.exists():
        for line in journal.read_text(encoding="utf-8").splitlines():
            if not line.strip():
                continue
            try:
                entry = json.loads(line)
                record = EpisodeRecord.from_json(entry["record"])
                run, rev = str(entry["run"]), str(entry["revision"])
                wall = float(entry["run_wall_s"])
            except (ValueError, KeyError, TypeError):
                skipped += 1
                continue
            keep(run, rev, wall, record)
    elif results.exists():
        data = json.loads(results.read_text(encoding="utf-8"))
        rev = str(data.get("versions", {}).get("revision", ""))
        wall = float(data.get("wall_time_s", 0.0))
        for r in data.get("records", []):
            keep("results.json", rev, wall, EpisodeRecord.from_json(r))
    return Resumed(found, sum(walls.values()), skipped)


def _ends_a_line(path: Path) -> bool:
    with path.open("rb") as f:
        f.seek(-1, os.SEEK_END)
        return f.read(1) == b"\n"


class _Recorder:
    """``run_all``'s callback: the journal line, then the progress line."""

    def __init__(self, journal: Journal, total: int) -> None:
        self.journal = journal
        self.progress = Progress(total)

    def __call__(self, record: EpisodeRecord, done: int, total: int) -> None:
        self.journal.write(record)
        self.progress(record, done, total)


class Journal:
    """Appends each finished episode's record to ``records.jsonl`` (flushed per line)."""

    def __init__(self, path: Path, revision: str, append: bool) -> None:
        self.revision = revision
        self.run = f"{time.time():.3f}-{os.getpid()}"
        self.started = time.monotonic()
        cut = append and path.exists() and path.stat().st_size > 0 and not _ends_a_line(path)
        self.file = path.open("a" if append else "w", encoding="utf-8")
        if cut:  # a line cut short by a kill: the next record starts a line of its own
            self.file.write("\n")

    def write(
        self, record: EpisodeRecord, run: str | None = None, wall_s: float | None = None
    ) -> None:
        entry = {
            "run": run or self.run,
            "revision": self.revision,
            "run_wall_s": time.monotonic() - self.started if wall_s is None else wall_s,
            "record": record.to_json(),
        }
        self.file.write(json.dumps(entry) + "\n")
        self.file.flush()

    def close(self) -> None:
        self.file.close()


def _set_name(houses: str) -> str:
    return "generated" if houses == "generated" else Path(houses).name or "houses"


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt  # SIGTERM ends the run like Ctrl-C: keep what finished


def main_for(kind: TableKind, argv: Sequence[str]) -> int:
    args = parser(kind).parse_args(list(argv))
    signal.signal(signal.SIGTERM, _interrupt)
    command = "coexplore bench " + " ".join(shlex.quote(a) for a in [kind.name, *argv])
    out_root = Path(args.out) if args.out else REPO / "docs" / "results" / kind.name
    summary: dict[str, Any] = {"command": command, "versions": versions(), "sets": {}}
    plans: list[tuple[str, list[EpisodeSpec]]] = []
    if args.replay:
        data = json.loads(Path(args.replay).read_text(encoding="utf-8"))
        specs = [EpisodeSpec.from_json(r["spec"]) for r in data["records"]]
        specs += [EpisodeSpec.from_json(s) for s in data.get("unfinished", [])]
        plans.append((str(data.get("set", "replay")), specs))
    else:
        methods = [parse_method(m) for m in (args.methods or "").split(",") if m] or [
            parse_method(m) for m in (kind.quick_methods if args.quick else kind.methods)
        ]
        families = [f for f in (args.families or ",".join(kind.families)).split(",") if f]
        unknown = [f for f in families if f not in FAMILIES]
        if unknown:
            print(f"unknown families {unknown}; known: {', '.join(FAMILIES)}", file=sys.stderr)
            return 2
        strategies = set(_strategies())
        bad = [m.name for m in methods if m.strategy not in strategies]
        if bad:
            print(
                f"unknown methods {bad}; strategies: {', '.join(sorted(strategies))}",
                file=sys.stderr,
            )
            return 2
        house_sets = args.houses or ["generated"] + (
            [str(DEFAULT_DEV_HOUSES)] if DEFAULT_DEV_HOUSES.is_dir() else []
        )
        quick = args.quick
        n_houses = args.n_houses or (1 if quick else kind.houses)
        inst = args.instantiations or (1 if quick else kind.instantiations)
        starts = args.starts or (1 if quick else kind.starts)
        max_t = args.max_sim_time or (300.0 if quick else 600.0)
        negative = kind.negative and not args.no_negative
        for houses in house_sets:
            specs = plan_episodes(
                methods, families, houses, n_houses, inst, starts, args.seed, max_t, negative
            )
            plans.append((_set_name(houses), specs))
    all_cells: dict[str, Any] = {}
    started_all = time.monotonic()
    for set_name, specs in plans:
        out = out_root / set_name
        out.mkdir(parents=True, exist_ok=True)
        print(f"{kind.name} on {set_name}: {len(specs)} episodes, {args.jobs} jobs -> {out}")
        pictures = str(out / "pictures") if args.pictures else None
        if pictures:
            Path(pictures).mkdir(parents=True, exist_ok=True)
        revision = summary["versions"]["revision"]
        resumed = Resumed({}, 0.0, 0)
        if args.resume:
            resumed = load_resumed(out, revision, specs)
            print(
                f"resumed {len(resumed.records)} episodes of revision {revision} from {out} "
                f"({resumed.skipped} records not reused: another revision or episode)"
            )
        journal_existed = (out / JOURNAL).exists()
        if journal_existed and not args.resume:  # a fresh run: the old journal kept aside
            (out / JOURNAL).replace(out / (JOURNAL + ".previous"))
            print(f"a fresh run: the earlier {JOURNAL} is now {JOURNAL}.previous")
        journal = Journal(out / JOURNAL, revision, append=args.resume and journal_existed)
        if args.resume and not journal_existed:  # carried over from results.json
            for record in resumed.records.values():
                journal.write(record, run="results.json", wall_s=resumed.wall_s)
        spec_keys = [_spec_key(s) for s in specs]
        to_run = [s for s, k in zip(specs, spec_keys, strict=True) if k not in resumed.records]
        started = time.monotonic()
        try:
            new_records = run_all(to_run, args.jobs, pictures, _Recorder(journal, len(to_run)))
        finally:
            journal.close()
        wall = time.monotonic() - started
        by_key = dict(resumed.records)
        by_key.update((_spec_key(r.spec), r) for r in new_records)
        records = [by_key[k] for k in spec_keys if k in by_key]
        unfinished = [s for s, k in zip(specs, spec_keys, strict=True) if k not in by_key]
        wall_all = wall + resumed.wall_s
        cells = metrics(records)
        table = markdown_table(cells)
        sim = sum(r.sim_time_s for r in records)
        pieces = (
            f" ({len(resumed.records)} of them from earlier runs of {resumed.wall_s:.0f} s)"
            if resumed.records
            else ""
        )
        header = (
            f"# {kind.title}: {set_name}\n\n`{command}`\n\n"
            f"{len(records)} of {len(specs)} episodes{pieces}, wall {wall_all:.0f} s on "
            f"{args.jobs} jobs ({sim / wall_all if wall_all > 0 else 0:.1f}x real time in "
            f"all); revision {revision}\n\n"
        )
        (out / "table.md").write_text(header + table + "\n", encoding="utf-8")
        (out / "episodes.csv").write_text(csv_rows(records), encoding="utf-8")
        (out / "results.json").write_text(
            json.dumps(
                {
                    "command": command,
                    "set": set_name,
                    "versions": summary["versions"],
                    "wall_time_s": wall_all,
                    "records": [r.to_json() for r in records],
                    "unfinished": [s.to_json() for s in unfinished],
                },
                indent=1,
            ),
            encoding="utf-8",
        )
        print(header + table)
        if unfinished:
            print(f"interrupted: {len(unfinished)} episodes did not run (kept what finished)")
        all_cells[set_name] = {
            "wall_time_s": wall_all,
            "episodes": len(records),
            "cells": [c.__dict__ for c in cells],
        }
        if unfinished:
            break
    summary["sets"] = all_cells
    summary["wall_time_s"] = time.monotonic() - started_all
    if args.json:
        Path(args.json).write_text(json.dumps(summary, indent=1), encoding="utf-8")
    return 0


def records_of(path: str | Path) -> list[EpisodeRecord]:
    """The episode records of a ``results.json``."""
    data = json.loads(Path(path).read_text(encoding="utf-8"))
    return [EpisodeRecord.from_json(r) for r in data["records"]]


def main(argv: Sequence[str]) -> int:
    return main_for(table1_kind(), argv)

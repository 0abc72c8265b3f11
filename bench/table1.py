"""``coexplore bench table1``: the paper's Table I (§VI-§VII) judged against the ground
truth; ``table2`` (No hints, Table II) and ``table4`` (value sweeps, Table IV) share it.

    coexplore bench table1 [--quick] [--houses generated|DIR ...] [--methods a,b]
                           [--families f,g] [--jobs N] [--json F] [--out DIR]
                           [--pictures] [--replay RESULTS.json]

Each house set gets its own table. ``--out DIR`` (default ``docs/results/<table>``)
receives, per set, ``results.json`` (the command, seeds, versions, every episode spec and
record: ``--replay`` reads it), ``table.md``, ``episodes.csv`` and, with ``--pictures``,
one PNG per episode. See :mod:`bench.benchmark` for the episodes and the metrics.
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
VERIFIED_MECHANISMS = ("retire", "verify_credit", "belief_values", "look_again", "reorder")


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
    return p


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
        started = time.monotonic()
        records = run_all(specs, args.jobs, pictures, Progress(len(specs)))
        wall = time.monotonic() - started
        finished = {id(r.spec) for r in records}
        keys = {(r.spec.key, r.spec.seed) for r in records}
        unfinished = [s for s in specs if (s.key, s.seed) not in keys and id(s) not in finished]
        cells = metrics(records)
        table = markdown_table(cells)
        sim = sum(r.sim_time_s for r in records)
        header = (
            f"# {kind.title}: {set_name}\n\n`{command}`\n\n"
            f"{len(records)} of {len(specs)} episodes, wall {wall:.0f} s on {args.jobs} "
            f"jobs ({sim / wall if wall > 0 else 0:.1f}x real time in all); "
            f"revision {summary['versions']['revision']}\n\n"
        )
        (out / "table.md").write_text(header + table + "\n", encoding="utf-8")
        (out / "episodes.csv").write_text(csv_rows(records), encoding="utf-8")
        (out / "results.json").write_text(
            json.dumps(
                {
                    "command": command,
                    "set": set_name,
                    "versions": summary["versions"],
                    "wall_time_s": wall,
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
            "wall_time_s": wall,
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

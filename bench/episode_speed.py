"""``coexplore bench episode [--quick] [--json FILE]``: how fast a whole episode runs.

The same episodes (generated and ProcTHOR houses, missions that make the robot move) run
on the two paths of :mod:`bench.episode`, side by side in this process, one at a time:

* **full fidelity** (``fast=False``): rendered PNG frames, the VLM stub over loopback
  HTTP, as ``coexplore up`` runs them (the reference);
* **benchmark path** (``fast=True``): blank frames carrying the ground truth, the stub in
  process, caches; it must give the same trajectory digest, which is checked here too.

Reported per path: the real-time factor (simulated seconds per wall second, and per CPU
second of this process), a breakdown by component (wall and CPU seconds and milliseconds
per simulated second: camera, lidar, each service's tick, the VLM round trip, scene
graph, planner strategy, codec, service start-up; "runtime and bus" is the episode's
wall time outside the services' ticks), and the load average of the machine (other
processes share its two cores). Then the benchmark path's episodes on warm workers
(:func:`bench.pool.run_many`, one per core) for the machine's throughput, and how long a
cold process takes to start and import (what the warm workers save per episode).

Component times come from timers wrapped around the named functions for the duration
of the run (a few microseconds a call). Ticks of different services can interleave
while one awaits (the VLM round trip), so their times may overlap slightly.

Target: >= 100x real time per core on the quick set.
"""

from __future__ import annotations

import argparse
import asyncio
import functools
import importlib
import inspect
import json
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from bench.pool import EpisodeJob, run_many, warm_up_s
from bench.progress import Progress

ROOT = Path(__file__).resolve().parents[1]
PROCTHOR_DEV = ROOT.parent / "shared/data/procthor/dev"
SEQUENTIAL = str(ROOT / "missions/family_sequential.yaml")
SEARCH = str(ROOT / "missions/family_search.yaml")


@dataclass(frozen=True)
class Component:
    """A row of the breakdown: the functions timed under ``label`` ("module:qualname");
    ``parent`` names the row it is part of ("" for a top-level row)."""

    label: str
    targets: tuple[str, ...]
    parent: str = ""


COMPONENTS: tuple[Component, ...] = (
    Component("sim_bridge tick", ("services.sim_bridge.node:SimBridgeService.on_tick",)),
    Component(
        "camera (render, encode)",
        ("services.sim_bridge.simulator:Simulator.camera",),
        "sim_bridge tick",
    ),
    Component("lidar scan", ("services.sim_bridge.simulator:Simulator.scan",), "sim_bridge tick"),
    Component("mapping tick", ("services.mapping.node:MappingService.on_tick",)),
    Component("perception tick", ("services.perception.node:PerceptionService.on_tick",)),
    Component(
        "VLM round trip",
        ("services.perception.vlm_client:VlmClient._ask",),
        "perception tick",
    ),
    Component(
        "scene graph",
        (
            "common.scene.scene_graph:SceneGraphBuilder.add_keyframe",
            "common.scene.scene_graph:SceneGraphBuilder.to_message",
        ),
        "perception tick",
    ),
    Component("mission tick", ("services.mission.node:MissionService.on_tick",)),
    Component("planner tick", ("services.planner.node:PlannerService.on_tick",)),
    Component(
        "strategy decide",
        (
            "services.planner.strategies.coexplore:CoExplore.decide",
            "services.planner.strategies.frontier_then_target:FrontierThenTarget.decide",
        ),
        "planner tick",
    ),
    Component("codec (all callers)", ("common.codec:encode", "common.codec:decode")),
    Component(
        "service start-up",
        tuple(
            f"services.{name}.node:build"
            for name in ("sim_bridge", "mapping", "perception", "mission", "planner")
        ),
    ),
)


@dataclass
class Tally:
    wall_s: float = 0.0
    cpu_s: float = 0.0
    calls: int = 0


@dataclass
class Timers:
    """Wall and CPU time per component label while :meth:`installed`."""

    components: Sequence[Component] = COMPONENTS
    tallies: dict[str, Tally] = field(default_factory=dict)

    def reset(self) -> dict[str, Tally]:
        taken, self.tallies = self.tallies, {c.label: Tally() for c in self.components}
        return taken

    def _wrap(self, label: str, fn: Callable[..., Any]) -> Callable[..., Any]:
        if inspect.iscoroutinefunction(fn):

            @functools.wraps(fn)
            async def timed_async(*args: Any, **kwargs: Any) -> Any:
                w0, c0 = time.perf_counter(), time.process_time()
                try:
                    return await fn(*args, **kwargs)
                finally:
                    self._add(label, w0, c0)

            return timed_async

        @functools.wraps(fn)
        def timed(*args: Any, **kwargs: Any) -> Any:
            w0, c0 = time.perf_counter(), time.process_time()
            try:
                return fn(*args, **kwargs)
            finally:
                self._add(label, w0, c0)

        return timed

    def _add(self, label: str, w0: float, c0: float) -> None:
        tally = self.tallies.setdefault(label, Tally())
        tally.wall_s += time.perf_counter() - w0
        tally.cpu_s += time.process_time() - c0
        tally.calls += 1

    @contextmanager
    def installed(self) -> Iterator[Timers]:
        patched: list[tuple[Any, str, Any]] = []
        self.reset()
        try:
            for component in self.components:
                for target in component.targets:
                    module_name, qualname = target.split(":")
                    owner: Any = importlib.import_module(module_name)
                    *path, name = qualname.split(".")
                    for part in path:
                        owner = getattr(owner, part)
                    original = inspect.getattr_static(owner, name)
                    patched.append((owner, name, original))
                    setattr(owner, name, self._wrap(component.label, original))
            yield self
        finally:
            for owner, name, original in reversed(patched):
                setattr(owner, name, original)


def episodes(quick: bool) -> list[EpisodeJob]:
    """Episodes that move a lot: sequential and search missions on generated houses and,
    when present, the ProcTHOR development houses."""
    cap = 60.0 if quick else 240.0
    sequential = {"mission": SEQUENTIAL, "placeholders": "a=bed,b=sofa,c=fridge"}
    search = {"mission": SEARCH, "placeholders": "a=fridge"}
    specs: list[tuple[str, dict[str, Any]]] = [
        ("generated-3 sequential coexplore", {"seed": 3, "house": "generated", **sequential}),
        (
            "generated-1 sequential frontier",
            {"seed": 1, "house": "generated", "strategy": "frontier_then_target", **sequential},
        ),
    ]
    # houses 2 and 3 run long from seed 2 (some houses stop at start-up)
    procthor = [PROCTHOR_DEV / f"house_{i:02d}.json" for i in (2, 3)]
    for path in procthor[: 1 if quick else 2]:
        if path.exists():
            options = {"seed": 2, "house": str(path), "strategy": "frontier_then_target"}
            specs.append((f"procthor {path.stem} sequential frontier", {**options, **sequential}))
    if not quick:
        specs += [
            ("generated-5 search coexplore", {"seed": 5, "house": "generated", **search}),
            (
                "generated-7 sequential coexplore",
                {"seed": 7, "house": "generated", **sequential},
            ),
            ("two_room-0 search frontier", {"seed": 0, "house": "two_room", **search}),
        ]
    jobs = []
    for key, options in specs:
        options.setdefault("strategy", "coexplore")
        jobs.append(EpisodeJob(key, {**options, "max_sim_time_s": cap}))
    return jobs


def _run_path(jobs: Sequence[EpisodeJob], fast: bool, timers: Timers) -> dict[str, Any]:
    from bench.episode import run_episode

    rows: list[dict[str, Any]] = []
    totals = {label: Tally() for label in (c.label for c in timers.components)}
    with (
        timers.installed(),
        Progress(
            "episodes " + ("fast" if fast else "full"), total=len(jobs), unit="episodes"
        ) as bar,
    ):
        for job in jobs:
            bar.advance(0, detail=job.key)
            timers.reset()
            w0, c0 = time.perf_counter(), time.process_time()
            result = asyncio.run(run_episode(**{**job.options, "fast": fast}))
            wall, cpu = time.perf_counter() - w0, time.process_time() - c0
            bar.advance()
            for label, tally in timers.reset().items():
                totals[label].wall_s += tally.wall_s
                totals[label].cpu_s += tally.cpu_s
                totals[label].calls += tally.calls
            summary = result.summary
            sim = summary.sim_time_s if summary is not None else 0.0
            rows.append(
                {
                    "episode": job.key,
                    "outcome": summary.outcome if summary is not None else "none",
                    "sim_s": sim,
                    "wall_s": wall,
                    "cpu_s": cpu,
                    "rtf_wall": sim / wall if wall > 0 else 0.0,
                    "trajectory": summary.trajectory_sha256 if summary is not None else "",
                }
            )
    sim_total = sum(r["sim_s"] for r in rows)
    wall_total = sum(r["wall_s"] for r in rows)
    cpu_total = sum(r["cpu_s"] for r in rows)
    top = sum(totals[c.label].wall_s for c in timers.components if not c.parent)
    top -= totals["codec (all callers)"].wall_s  # called from ticks and the runtime alike
    breakdown = {
        label: {
            "wall_s": t.wall_s,
            "cpu_s": t.cpu_s,
            "calls": t.calls,
            "ms_per_sim_s": 1e3 * t.wall_s / sim_total if sim_total else 0.0,
            "share": t.wall_s / wall_total if wall_total else 0.0,
        }
        for label, t in totals.items()
    }
    rest = max(0.0, wall_total - top)
    breakdown["runtime and bus (rest)"] = {
        "wall_s": rest,
        "cpu_s": float("nan"),
        "calls": 0,
        "ms_per_sim_s": 1e3 * rest / sim_total if sim_total else 0.0,
        "share": rest / wall_total if wall_total else 0.0,
    }
    return {
        "episodes": rows,
        "sim_s": sim_total,
        "wall_s": wall_total,
        "cpu_s": cpu_total,
        "rtf_wall": sim_total / wall_total if wall_total else 0.0,
        "rtf_cpu": sim_total / cpu_total if cpu_total else 0.0,
        "breakdown": breakdown,
    }


def _pool(jobs: Sequence[EpisodeJob], workers: int) -> dict[str, Any]:
    fast_jobs = [EpisodeJob(j.key, {**j.options, "fast": True}) for j in jobs]
    w0 = time.perf_counter()
    outcomes = list(run_many(fast_jobs, workers=workers))
    wall = time.perf_counter() - w0
    sim = sum(o.summary.sim_time_s for o in outcomes if o.summary is not None)
    return {
        "workers": workers,
        "wall_s": wall,
        "sim_s": sim,
        "episode_wall_s": sum(o.wall_s for o in outcomes),
        "episode_cpu_s": sum(o.cpu_s for o in outcomes),
        "rtf_machine": sim / wall if wall else 0.0,
        "errors": [o.error for o in outcomes if o.error],
        "trajectories": {o.key: o.summary.trajectory_sha256 for o in outcomes if o.summary},
    }


def _print_report(results: dict[str, Any]) -> None:
    full, fast = results["full"], results["fast"]
    print(f"load average at start {results['load_start']}, at end {results['load_end']}")
    print(f"\n{'episode':<40} {'sim s':>7} {'full wall':>10} {'fast wall':>10} {'same':>5}")
    for a, b in zip(full["episodes"], fast["episodes"], strict=True):
        same = "yes" if a["trajectory"] == b["trajectory"] else "NO"
        print(
            f"{a['episode']:<40} {a['sim_s']:>7.1f} {a['wall_s']:>9.2f}s {b['wall_s']:>9.2f}s"
            f" {same:>5}  ({a['outcome']})"
        )
    print(f"\n{'':<26} {'full fidelity':>16} {'benchmark path':>16}")
    for name, key in (("real time x (wall)", "rtf_wall"), ("real time x (CPU)", "rtf_cpu")):
        print(f"{name:<26} {full[key]:>15.1f}x {fast[key]:>15.1f}x")
    print(
        f"{'wall / CPU s':<26} {full['wall_s']:>7.1f}/{full['cpu_s']:<8.1f}"
        f" {fast['wall_s']:>7.1f}/{fast['cpu_s']:<8.1f}"
    )
    print(
        f"speed-up of the benchmark path: {results['speedup_wall']:.2f}x (wall), "
        f"{results['speedup_cpu']:.2f}x (CPU)"
    )
    print(
        f"\n{'component (ms per simulated s)':<34} {'full wall':>10} {'cpu':>8}"
        f" {'fast wall':>10} {'cpu':>8} {'share':>6}"
    )
    sim_full, sim_fast = full["sim_s"] or 1.0, fast["sim_s"] or 1.0
    for label, a in full["breakdown"].items():
        b = fast["breakdown"][label]
        name = ("  " if any(c.label == label and c.parent for c in COMPONENTS) else "") + label
        cpu_a = 1e3 * a["cpu_s"] / sim_full
        cpu_b = 1e3 * b["cpu_s"] / sim_fast
        print(
            f"{name:<34} {a['ms_per_sim_s']:>10.2f} {cpu_a:>8.2f} {b['ms_per_sim_s']:>10.2f}"
            f" {cpu_b:>8.2f} {100 * b['share']:>5.1f}%"
        )
    pool = results["pool"]
    print(
        f"\nwarm workers: {pool['workers']} workers, {pool['sim_s']:.0f} s simulated in"
        f" {pool['wall_s']:.1f} s wall = {pool['rtf_machine']:.1f}x real time for the machine"
        f" (errors: {len(pool['errors'])}); a cold process starts and imports in"
        f" {results['cold_start_s']:.2f} s"
    )


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="coexplore bench episode",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--quick", action="store_true", help="3 episodes of up to 60 s")
    parser.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    args = parser.parse_args(argv)
    jobs = episodes(args.quick)
    results: dict[str, Any] = {"load_start": os.getloadavg(), "quick": args.quick}
    timers = Timers()
    results["full"] = _run_path(jobs, fast=False, timers=timers)
    results["fast"] = _run_path(jobs, fast=True, timers=timers)
    results["speedup_wall"] = results["fast"]["rtf_wall"] / max(results["full"]["rtf_wall"], 1e-9)
    results["speedup_cpu"] = results["fast"]["rtf_cpu"] / max(results["full"]["rtf_cpu"], 1e-9)
    results["same_trajectories"] = all(
        a["trajectory"] == b["trajectory"]
        for a, b in zip(results["full"]["episodes"], results["fast"]["episodes"], strict=True)
    )
    results["pool"] = _pool(jobs, args.workers)
    results["pool_same_trajectories"] = all(
        results["pool"]["trajectories"].get(row["episode"]) == row["trajectory"]
        for row in results["fast"]["episodes"]
    )
    results["cold_start_s"] = warm_up_s(1)
    results["load_end"] = os.getloadavg()
    _print_report(results)
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(results, fh, indent=2)
    ok = results["same_trajectories"] and results["pool_same_trajectories"]
    if not ok:
        print("the benchmark path changed a trajectory", file=sys.stderr)
    return 0 if ok else 1

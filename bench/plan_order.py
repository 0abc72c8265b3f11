"""``coexplore bench plan [--quick] [--json FILE]``: what the bounded 2-opt of
``coexplore_verified`` costs and buys over the greedy order of eq. 10 (paper §IV-D).

On seeded random plans (waypoints uniform in a 12 x 10 m house, Euclidean distances,
values drawn like a planning stage's: a few mission waypoints near v_max, frontiers at
v_g, semantic ones in between), both orders are computed and compared on the objective
2-opt minimises, the value-weighted latency Σ v_i D_i (D_i the path length [m] to
waypoint i along the plan); its time is reported as a ratio against the greedy order's
and against a whole planning cycle's budget (500 ms at 2 Hz) measured in the same run.
Figures: share of plans 2-opt changes (gain >= 2 %), median and best gain, time per
order (µs) and the ratio.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from typing import Any

import numpy as np

from common.settings import Settings
from services.planner.strategies.coexplore import greedy_order
from services.planner.strategies.verified import REORDER_GAIN, plan_latency, two_opt

#: The planning cycle at 2 Hz [s].
CYCLE_S = 0.5


def _plan(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, list[float]]:
    pts = rng.uniform((0.0, 0.0), (12.0, 10.0), size=(n, 2))
    robot = rng.uniform((0.0, 0.0), (12.0, 10.0))
    robot_row = np.hypot(*(pts - robot).T)
    pairwise = np.hypot(*(pts[:, None, :] - pts[None, :, :]).transpose(2, 0, 1))
    p = Settings().planner
    kinds = rng.choice(3, size=n, p=(0.2, 0.2, 0.6))
    values = [
        float(p.v_max * rng.uniform(0.5, 1.0))
        if k == 0
        else float(rng.uniform(0.1, 0.6))
        if k == 1
        else float(p.v_g)
        for k in kinds
    ]
    return robot_row, pairwise, values


def run(quick: bool, seed: int = 0) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    gamma = Settings().planner.gamma_m
    window = Settings().verification.reorder_window
    out: dict[str, Any] = {"window": window, "sizes": {}}
    for n in (8, 20) if quick else (8, 20, 40):
        trials = 60 if quick else 300
        gains, changed = [], 0
        t_greedy = t_two = 0.0
        for _ in range(trials):
            robot_row, pairwise, values = _plan(rng, n)
            t0 = time.perf_counter()
            greedy = [j for j, _ in greedy_order(robot_row, pairwise, values, gamma)]
            t1 = time.perf_counter()
            better = two_opt(greedy, robot_row, pairwise, values, window)
            t2 = time.perf_counter()
            t_greedy += t1 - t0
            t_two += t2 - t1
            before = plan_latency(greedy, robot_row, pairwise, values)
            after = plan_latency(better, robot_row, pairwise, values)
            gain = (before - after) / before if before > 0 else 0.0
            gains.append(gain)
            changed += gain >= REORDER_GAIN
        out["sizes"][str(n)] = {
            "plans": trials,
            "changed_share": changed / trials,
            "median_gain": statistics.median(gains),
            "best_gain": max(gains),
            "greedy_us": 1e6 * t_greedy / trials,
            "two_opt_us": 1e6 * t_two / trials,
            "two_opt_over_greedy": t_two / t_greedy if t_greedy > 0 else float("inf"),
            "two_opt_share_of_cycle": (t_two / trials) / CYCLE_S,
        }
    return out


def report(results: dict[str, Any]) -> str:
    lines = [
        f"2-opt over the first {results['window']} waypoints of eq. 10 "
        "(value-weighted latency; gain kept at >= 2 %)",
        "| waypoints | plans | changed | median gain | best gain | greedy µs | 2-opt µs "
        "| 2-opt / greedy | share of a 500 ms cycle |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for n, r in results["sizes"].items():
        lines.append(
            f"| {n} | {r['plans']} | {100 * r['changed_share']:.0f} % "
            f"| {100 * r['median_gain']:.1f} % | {100 * r['best_gain']:.1f} % "
            f"| {r['greedy_us']:.0f} | {r['two_opt_us']:.0f} | {r['two_opt_over_greedy']:.1f} "
            f"| {100 * r['two_opt_share_of_cycle']:.2f} % |"
        )
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="coexplore bench plan", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer and smaller plans")
    parser.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    args = parser.parse_args(argv)
    results = run(args.quick)
    print(report(results))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(results, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""``coexplore bench NAME [--quick] [--json FILE]``: each benchmark is ``bench/<NAME>.py``
with ``main(argv) -> int``."""

from __future__ import annotations

import importlib
import sys

BENCHMARKS: dict[str, str] = {
    "ltlf": "LTLf compiler against LTLf2DFA and MONA",
    "geometry": "occupancy grid, frontiers, geodesic distances",
    "bus": "ping-pong latency of the Bus against raw zenoh; lockstep overhead",
    "perception": "scene-graph prototypes against ground truth with the VLM stub",
    "world": "simulated sensors and house generation",
    "table1": "the paper's Table I: five mission families x methods, judged on the ground truth",
    "table2": "the paper's Table II: ablation of the semantic hints",
    "table4": "the paper's Table IV: value sensitivity sweeps",
    "plan": "the bounded 2-opt of coexplore_verified against the greedy order of eq. 10",
    "verified": "coexplore_verified against coexplore, and each of its mechanisms turned off",
    "episode": "real-time factor of whole episodes: benchmark path against full fidelity",
}
#: Benchmarks whose module is not ``bench/<NAME>.py``.
MODULES: dict[str, str] = {"episode": "episode_speed", "plan": "plan_order"}


def main(argv: list[str]) -> int:
    if not argv or argv[0] in ("-h", "--help"):
        print("usage: coexplore bench NAME [--quick] [--json FILE]\n\nbenchmarks:")
        for name, text in BENCHMARKS.items():
            print(f"  {name:<10} {text}")
        return 0 if argv else 2
    name = argv[0]
    if name not in BENCHMARKS:
        print(f"coexplore bench: unknown benchmark {name!r}", file=sys.stderr)
        return 2
    module = importlib.import_module(f"bench.{MODULES.get(name, name)}")
    code: int = module.main(argv[1:])
    return code

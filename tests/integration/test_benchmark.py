"""The benchmark harness: seeded episodes, and the same per-episode results in one process
and through the multi-process stack of ``coexplore up``."""

from __future__ import annotations

import math
import re
import shlex
import socket
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from bench.benchmark import (
    MISSIONS,
    EpisodeSpec,
    TrueMap,
    feasible,
    instantiate,
    metrics,
    parse_method,
    plan_episodes,
    run_spec,
)
from common.polygon import polygon_distances
from common.world.load import load_house

REPO = Path(__file__).resolve().parents[2]
DEV = REPO.parent / "shared" / "data" / "procthor" / "dev"


@pytest.mark.skipif(not DEV.is_dir(), reason="the development houses are not beside the project")
def test_an_object_near_only_through_a_wall_is_not_reachable() -> None:
    """Dev house_12's microwave stands at the back of a kitchen counter against the
    bathroom wall: the only spots within r_visit of it are in the bathroom, through the
    wall. No mission is drawn on it; its fridge, in the open, stays."""
    house = load_house(str(DEV / "house_12.json"))
    true_map = TrueMap(house)
    start = (house.start.x_m, house.start.y_m)
    reachable = true_map.reachable_categories(start)
    assert "microwave" not in reachable
    assert {"fridge", "bed", "sofa"} <= reachable
    microwave = next(o for o in house.objects if o.category == "microwave")
    bathroom_side = np.array([[10.2, 10.3]])  # 0.72 m from its footprint
    assert polygon_distances(bathroom_side, microwave.footprint)[0] < 0.75
    assert not true_map.near_mask(["microwave"], 0.75)[house.cell_of(10.2, 10.3)]


@pytest.mark.skipif(not DEV.is_dir(), reason="the development houses are not beside the project")
def test_a_forbidden_range_is_closed_through_walls() -> None:
    """Dev house_09: house plants stand on both sides of the wall along the only corridor
    to the sofa. In sight only, a way past them is open (the judge would count no
    violation); the monitor and the planners measure by distance, through the wall, and
    for them it is shut, so no avoidance mission is drawn that needs it."""
    house = load_house(str(DEV / "house_09.json"))
    true_map = TrueMap(house)
    start = (1.875, 6.475)
    in_sight = true_map.near_mask(["house plant"], 0.8)
    by_distance = true_map.near_mask(["house plant"], 0.8, through_walls=True)
    assert (in_sight <= by_distance).all() and (by_distance & ~in_sight).any()
    assert "sofa" in true_map.reachable_categories(start, in_sight)
    assert "sofa" not in true_map.reachable_categories(start, by_distance)
    cats = {"a": "sofa", "b": "garbage can", "c": "house plant"}
    assert not feasible(true_map, start, "avoidance", cats)
    for placed, pose, *_ in instantiate("avoidance", str(DEV / "house_09.json"), 0, 3, 3):
        assert placed != cats
        assert feasible(true_map, pose[:2], "avoidance", placed)
        named = true_map.near_mask(placed.values(), 0.75 + 0.3, through_walls=True)
        assert not named[house.cell_of(*pose[:2])]


@pytest.mark.skipif(not DEV.is_dir(), reason="the development houses are not beside the project")
def test_episodes_are_seeded_feasible_and_start_apart() -> None:
    methods = [parse_method("coexplore"), parse_method("coexplore@planner.v_g=0.5")]
    args = (["avoidance", "disjunctive"], str(DEV), 1, 3, 3, 7, 600.0)
    specs = plan_episodes(methods, *args)
    assert specs == plan_episodes(methods, *args)  # deterministic
    assert {s.method for s in specs} == {m.name for m in methods}
    assert dict(specs[-1].env)["COEXPLORE_PLANNER__V_G"] == "0.5"
    by_family: dict[str, list[EpisodeSpec]] = {}
    for s in specs:
        if s.method == "coexplore":
            by_family.setdefault(s.family, []).append(s)
    assert set(by_family) == {"avoidance", "disjunctive", "negative"}
    house = load_house(specs[0].house)
    present = {o.category for o in house.objects}
    true_map = TrueMap(house)
    for family, rows in by_family.items():
        for inst in {s.instantiation for s in rows}:
            starts = [s.start for s in rows if s.instantiation == inst]
            assert len(starts) == 3
            assert all(
                math.dist(a[:2], b[:2]) >= 3.0
                for i, a in enumerate(starts)
                for b in starts[i + 1 :]
            )
            for x, y, _ in starts:
                assert true_map.navigable[house.cell_of(x, y)]
        for s in rows:
            cats = dict(s.placeholders)
            if family == "negative":
                assert cats["a"] not in present
            elif family == "disjunctive" and s.instantiation == 2:
                assert cats["d"] not in present  # one branch impossible
            else:
                assert set(cats.values()) <= present


SPEC = EpisodeSpec(
    method="coexplore",
    strategy="coexplore",
    family="search",
    mission=str(MISSIONS / "family_search.yaml"),
    house="two_room",
    placeholders=(("a", "fridge"),),
    start=(1.5, 1.5, 2.0),
    seed=11,
    max_sim_time_s=120.0,
)


@pytest.mark.slow
@pytest.mark.e2e
def test_the_same_episode_in_process_and_through_coexplore_up() -> None:
    record = run_spec(SPEC)
    assert record.outcome == "accepted" and record.gt_satisfied is True
    assert record.causes == ()
    cmd = shlex.split(SPEC.up_command())[2:]  # drop "coexplore up"
    ports = ["--port", str(free_port()), "--vlm-port", str(free_port())]
    out = subprocess.run(
        [sys.executable, "-m", "services.launcher.cli", "up", "--quiet", *ports, *cmd],
        cwd=REPO,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert out.returncode == 0, out.stdout[-2000:] + out.stderr[-2000:]
    digest = re.search(r"trajectory\s+([0-9a-f]{64})", out.stdout)
    assert digest is not None and digest.group(1) == record.trajectory_sha256
    assert "truth       SATISFIED" in out.stdout
    assert record.end_reason in out.stdout


def free_port() -> int:
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
        return port


def test_metrics_count_successes_on_the_ground_truth() -> None:
    from bench.benchmark import EpisodeRecord

    def rec(gt: bool, outcome: str, causes: tuple[str, ...], tts: float | None) -> EpisodeRecord:
        return EpisodeRecord(SPEC, outcome, gt, causes, tts, 10.0, 0.5, 50.0, 1.0, "", "", 0.0, 0)

    cells = metrics(
        [
            rec(True, "accepted", (), 40.0),
            rec(False, "accepted", ("seq", "false_accept"), None),  # believed, not true
            rec(True, "timeout", ("missed",), 30.0),  # true, not noticed
            rec(False, "infeasible", ("expl", "false_infeasible"), None),
        ]
    )
    (cell,) = cells
    assert cell.sr == 50.0
    assert cell.tts_mean == 35.0
    assert cell.counts["seq"] == 1 and cell.counts["expl"] == 1
    assert cell.counts["false_accept"] == 1 and cell.counts["missed"] == 1
    assert cell.rtf == 50.0

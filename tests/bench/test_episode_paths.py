"""The benchmark path of an in-process episode (blank frames carrying the ground truth,
the stub called in process, caches) gives the episode of the full-fidelity path (rendered
frames, the stub over HTTP): the same trajectory, outcome, distance, coverage and
perception counts."""

from __future__ import annotations

from pathlib import Path

import pytest

from bench.episode import run_in_process

pytestmark = pytest.mark.slow

PROCTHOR = Path(__file__).resolve().parents[2].parent / "shared/data/procthor/dev/house_00.json"
SEQUENTIAL = "missions/family_sequential.yaml"

EPISODES = [
    {"seed": 3, "house": "generated", "strategy": "coexplore"},
    {"seed": 1, "house": "generated", "strategy": "frontier_then_target"},
    {"seed": 0, "house": "two_room", "strategy": "coexplore"},
]


@pytest.mark.parametrize("options", EPISODES, ids=lambda o: f"{o['house']}-{o['seed']}")
def test_fast_path_gives_the_full_fidelity_episode(options: dict[str, object]) -> None:
    common = {
        "mission": SEQUENTIAL,
        "placeholders": "a=bed,b=sofa,c=fridge",
        "max_sim_time_s": 25.0,
        **options,
    }
    full = run_in_process(fast=False, **common)
    fast = run_in_process(fast=True, **common)
    assert full.summary is not None and fast.summary is not None
    assert full.summary.sim_time_s > 5.0  # the robot moved: a real comparison
    assert full.summary.distance_m > 0.5
    assert fast.summary.trajectory_sha256 == full.summary.trajectory_sha256
    assert fast.summary.outcome == full.summary.outcome
    assert fast.summary.distance_m == full.summary.distance_m
    assert fast.summary.coverage == full.summary.coverage
    counted = ("frames_sent", "keyframes", "detections_fused", "detections_low_confidence")
    fast_counts = fast.results["perception"].counters
    full_counts = full.results["perception"].counters
    for name in counted:
        assert fast_counts[name] == full_counts[name], name
    assert full.results["perception"].counters["keyframes"] > 0


@pytest.mark.skipif(not PROCTHOR.exists(), reason="no ProcTHOR development houses here")
def test_fast_path_on_a_procthor_house() -> None:
    common = {
        "seed": 2,
        "house": str(PROCTHOR),
        "mission": SEQUENTIAL,
        "placeholders": "a=bed,b=sofa,c=fridge",
        "max_sim_time_s": 20.0,
        "strategy": "frontier_then_target",
    }
    full = run_in_process(fast=False, **common)
    fast = run_in_process(fast=True, **common)
    assert full.summary is not None and fast.summary is not None
    assert fast.summary.trajectory_sha256 == full.summary.trajectory_sha256
    assert fast.summary.outcome == full.summary.outcome

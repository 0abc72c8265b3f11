"""Warm workers: every job's episode is the one it gives in this process, whichever
worker runs it; a failing job is reported and does not stop the others."""

from __future__ import annotations

import os

import pytest

from bench.pool import EpisodeJob, run_job, run_many

pytestmark = pytest.mark.slow


def _job(key: str, seed: int, **extra: object) -> EpisodeJob:
    return EpisodeJob(key, {"seed": seed, "max_sim_time_s": 6.0, **extra})


def test_workers_give_the_episodes_of_this_process() -> None:
    jobs = [
        _job("a", 0),
        _job("bad", 1, house="no-such-house"),
        _job("b", 1, strategy="coexplore"),
        _job("c", 2, house="generated"),
    ]
    outcomes = sorted(run_many(jobs, workers=2), key=lambda o: o.index)
    assert [o.key for o in outcomes] == ["a", "bad", "b", "c"]
    bad = outcomes[1]
    assert bad.summary is None and bad.error is not None and "no-such-house" in bad.error
    good = [o for o in outcomes if o.error is None]
    assert len(good) == 3
    assert all(o.worker_pid not in (0, os.getpid()) for o in outcomes)  # in workers
    here = run_job(3, jobs[3])
    assert here.summary is not None and good[2].summary is not None
    assert good[2].summary.trajectory_sha256 == here.summary.trajectory_sha256
    assert good[2].counters["mapping"]["scans_integrated"] > 0
    for outcome in good:
        assert outcome.summary is not None and outcome.summary.sim_time_s > 1.0
        assert outcome.wall_s > 0.0


def test_one_worker_runs_in_this_process() -> None:
    outcomes = list(run_many([_job("a", 0)], workers=1))
    assert len(outcomes) == 1 and outcomes[0].summary is not None

"""Warm worker processes for many in-process episodes (ARCHITECTURE.md §7: the benchmark).

Interface::

    jobs = [EpisodeJob(key="sequential/3/coexplore", options={"seed": 3, ...}), ...]
    for outcome in run_many(jobs, workers=2):
        outcome.key, outcome.summary, outcome.counters, outcome.wall_s, outcome.error

* ``EpisodeJob.options`` are the keyword arguments of :func:`bench.episode.run_episode`
  (``seed``, ``house``, ``mission``, ``placeholders``, ``max_sim_time_s``, ``strategy``,
  ``fast``, ...): plain picklable values. ``key`` is the caller's name for the job.
* ``run_many`` yields one :class:`EpisodeOutcome` per job as each finishes (completion
  order; ``index`` is the job's position in ``jobs``). An episode depends only on its
  options (lockstep, seeded), never on the worker, the order or the other jobs.
* Workers are *spawned* (never forked: a fork after a zenoh session or a running event
  loop inherits state it must not; in-process episodes use the InMemoryBus and open no
  zenoh session), import the project once, then run their jobs one after another, each in
  a fresh event loop: no per-episode import or start-up.
* A job that raises does not stop the others: its outcome has ``error`` set (the
  exception's type and message) and ``summary`` ``None``.
* Ctrl-C (KeyboardInterrupt while waiting) or closing the generator stops the workers
  and ends the iteration without an exception: what finished has been yielded, the rest
  never runs (fewer outcomes than jobs). A worker that dies (a crash, the OOM killer)
  leaves an outcome with ``error`` for each job it had not finished.
  ``workers <= 1`` runs the jobs in this process instead (the same outcomes; a debugger
  or profiler sees them).
"""

from __future__ import annotations

import asyncio
import logging
import multiprocessing as mp
import os
import queue
import signal
import time
import traceback
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from multiprocessing.process import BaseProcess
from typing import Any

from common.msgs import EpisodeSummary

log = logging.getLogger(__name__)

#: How often the parent looks for dead workers while waiting for results [s].
_POLL_S = 0.5


@dataclass(frozen=True)
class EpisodeJob:
    """One episode to run: the caller's ``key`` and :func:`run_episode`'s options."""

    key: str
    options: Mapping[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class EpisodeOutcome:
    """What one job gave: the summary (``None`` if it failed), per-service counters,
    the wall and CPU time [s] of the episode in its worker, and the worker's pid."""

    index: int
    key: str
    summary: EpisodeSummary | None
    counters: dict[str, dict[str, int]]
    wall_s: float
    cpu_s: float
    worker_pid: int
    error: str | None = None


def run_job(index: int, job: EpisodeJob) -> EpisodeOutcome:
    """Run one job in this process (what a worker does for each of its jobs)."""
    from bench.episode import run_episode

    wall0, cpu0 = time.perf_counter(), time.process_time()
    try:
        result = asyncio.run(run_episode(**dict(job.options)))
    except Exception as exc:
        log.error("episode %s failed:\n%s", job.key, traceback.format_exc())
        return EpisodeOutcome(
            index=index,
            key=job.key,
            summary=None,
            counters={},
            wall_s=time.perf_counter() - wall0,
            cpu_s=time.process_time() - cpu0,
            worker_pid=os.getpid(),
            error=f"{type(exc).__name__}: {exc}",
        )
    return EpisodeOutcome(
        index=index,
        key=job.key,
        summary=result.summary,
        counters={name: dict(r.counters) for name, r in result.results.items()},
        wall_s=time.perf_counter() - wall0,
        cpu_s=time.process_time() - cpu0,
        worker_pid=os.getpid(),
    )


def _worker(tasks: Any, results: Any) -> None:
    """A worker's loop: jobs from ``tasks`` until ``None``; outcomes to ``results``."""
    import bench.episode  # noqa: F401  (imported once, before the first job)

    # Ctrl-C is the parent's to handle: it stops the workers.
    signal.signal(signal.SIGINT, signal.SIG_IGN)

    results.put(("ready", os.getpid()))
    while True:
        item = tasks.get()
        if item is None:
            return
        index, job = item
        results.put(("done", run_job(index, job)))


def warm_up_s(workers: int = 1) -> float:
    """Seconds for ``workers`` spawned processes to start and import the project (what
    a cold process pays before its first episode; warm workers pay it once)."""
    t0 = time.perf_counter()
    ctx = mp.get_context("spawn")
    tasks, results = ctx.Queue(), ctx.Queue()
    procs = [
        ctx.Process(target=_worker, args=(tasks, results), daemon=True) for _ in range(workers)
    ]
    for proc in procs:
        proc.start()
    for _ in procs:
        results.get()
    elapsed = time.perf_counter() - t0
    for _ in procs:
        tasks.put(None)
    for proc in procs:
        proc.join()
    return elapsed


def run_many(jobs: Sequence[EpisodeJob], workers: int = 2) -> Iterator[EpisodeOutcome]:
    """Run ``jobs`` on ``workers`` warm processes; yield outcomes as they finish (see
    the module docstring)."""
    if workers <= 1:
        for index, job in enumerate(jobs):
            yield run_job(index, job)
        return
    ctx = mp.get_context("spawn")
    tasks, results = ctx.Queue(), ctx.Queue()
    for index, job in enumerate(jobs):
        tasks.put((index, job))
    n = min(workers, len(jobs))
    for _ in range(n):
        tasks.put(None)
    procs: list[BaseProcess] = [
        ctx.Process(target=_worker, args=(tasks, results), daemon=True) for _ in range(n)
    ]
    for proc in procs:
        proc.start()
    pending = set(range(len(jobs)))
    try:
        while pending:
            try:
                kind, payload = results.get(timeout=_POLL_S)
            except queue.Empty:
                if any(p.is_alive() for p in procs):
                    continue
                codes = [p.exitcode for p in procs]
                for index in sorted(pending):
                    yield EpisodeOutcome(
                        index=index,
                        key=jobs[index].key,
                        summary=None,
                        counters={},
                        wall_s=0.0,
                        cpu_s=0.0,
                        worker_pid=0,
                        error=f"its worker died (exit codes {codes})",
                    )
                return
            if kind == "done":
                pending.discard(payload.index)
                yield payload
    except KeyboardInterrupt:
        log.warning("interrupted: %d of %d episodes finished", len(jobs) - len(pending), len(jobs))
    finally:
        for proc in procs:
            if proc.is_alive():
                proc.terminate()
        for proc in procs:
            proc.join(timeout=10)
        tasks.close()
        results.close()

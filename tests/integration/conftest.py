"""Shared by the end-to-end tests: the trajectory of the default episode in one process."""

from __future__ import annotations

import pytest

from bench.episode import run_in_process


@pytest.fixture(scope="session")
def one_process_digest() -> str:
    """The trajectory digest of the default episode (seed 0) run in this process: what
    every multi-process or multi-host run of it must reproduce."""
    result = run_in_process(seed=0)
    assert result.summary is not None
    return result.summary.trajectory_sha256

"""State files for restarts: atomic (a kill during a write leaves the previous state),
bound to their service and episode, and a corrupt file means a fresh start, not a crash."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

from common.statefile import StateFile


def test_the_saved_state_comes_back_with_its_stamp(tmp_path: Path) -> None:
    StateFile(tmp_path, "planner", "robot1", "ep1").save({"goal_id": 7}, 12.5)
    resumed = StateFile(tmp_path, "planner", "robot1", "ep1").load()
    assert resumed is not None
    assert resumed.state == {"goal_id": 7} and resumed.stamp_s == 12.5


def test_a_kill_during_a_write_leaves_the_previous_state(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    store = StateFile(tmp_path, "perception", "robot1", "ep1")
    store.save({"n": 1}, 1.0)

    def killed(*_: object) -> None:
        raise KeyboardInterrupt  # the process dies between writing and renaming

    monkeypatch.setattr(os, "replace", killed)
    with pytest.raises(KeyboardInterrupt):
        store.save({"n": 2}, 2.0)
    monkeypatch.undo()
    resumed = StateFile(tmp_path, "perception", "robot1", "ep1").load()
    assert resumed is not None and resumed.state == {"n": 1}


def test_another_episode_or_service_or_a_corrupt_file_starts_afresh(tmp_path: Path) -> None:
    StateFile(tmp_path, "planner", "robot1", "ep1").save({"goal_id": 7}, 1.0)
    assert StateFile(tmp_path, "planner", "robot1", "ep2").load() is None
    # An empty id (a service started by hand) matches any episode.
    assert StateFile(tmp_path, "planner", "robot1", "").load() is not None
    (tmp_path / "perception_robot1.state").write_bytes(b"\x80\x05garbage")
    assert StateFile(tmp_path, "perception", "robot1", "ep1").load() is None
    os.replace(tmp_path / "planner_robot1.state", tmp_path / "mapping_robot1.state")
    assert StateFile(tmp_path, "mapping", "robot1", "ep1").load() is None


def test_an_unchanged_state_is_not_written_again(tmp_path: Path) -> None:
    store = StateFile(tmp_path, "planner", "robot1", "ep1")
    store.save({"goal_id": 7}, 1.0)
    store.save({"goal_id": 7}, 2.0)  # nothing new: the file keeps the first stamp
    resumed = StateFile(tmp_path, "planner", "robot1", "ep1").load()
    assert resumed is not None and resumed.stamp_s == 1.0
    store.save({"goal_id": 8}, 3.0)
    resumed = StateFile(tmp_path, "planner", "robot1", "ep1").load()
    assert resumed is not None and (resumed.state, resumed.stamp_s) == ({"goal_id": 8}, 3.0)

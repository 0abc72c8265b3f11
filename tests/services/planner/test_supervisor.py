"""Start-up look-around and the progress watchdog of the planner."""

from __future__ import annotations

import math

from common.settings import SupervisorParams
from services.planner.supervisor import Supervisor


def test_the_look_around_lasts_one_full_turn() -> None:
    sup = Supervisor(SupervisorParams())
    yaw, t = 0.0, 0.0
    cycles = 0
    while sup.looking_around(yaw, t):
        yaw = (yaw + 0.7 + math.pi) % (2 * math.pi) - math.pi  # 0.7 rad per cycle
        t += 0.5
        cycles += 1
    assert cycles == math.ceil((2 * math.pi - 0.05) / 0.7)
    assert not sup.looking_around(yaw, t)  # once over, it stays over


def test_a_base_that_cannot_turn_ends_the_look_around_by_timeout() -> None:
    sup = Supervisor(SupervisorParams(lookaround_timeout_s=5.0))
    assert sup.looking_around(0.0, 0.0)
    assert sup.looking_around(0.0, 4.5)
    assert not sup.looking_around(0.0, 5.0)


def test_no_look_around_when_turned_off() -> None:
    assert not Supervisor(SupervisorParams(lookaround_rad=0.0)).looking_around(0.0, 0.0)


def test_standing_still_bans_the_goal_then_gives_up() -> None:
    p = SupervisorParams(stuck_s=10.0, max_recoveries=2, ban_s=100.0)
    sup = Supervisor(p)
    goal = (3.0, 0.0)
    recoveries = []
    t = 0.0
    while t < 100.0 and not sup.gave_up:
        if sup.watch((0.0, 0.0), t, 0, goal, 0.0):
            recoveries.append(t)
        t += 0.5
    assert recoveries == [10.0, 20.0]
    assert sup.is_banned(3.2, 0.1, t) and not sup.is_banned(5.0, 0.0, t)
    assert sup.gave_up.startswith("no progress since 0.0 s")


def test_moving_or_advancing_the_mission_is_progress() -> None:
    sup = Supervisor(SupervisorParams(stuck_s=10.0))
    t = 0.0
    for i in range(100):  # crawling 0.1 m per cycle: progress every 5 cycles
        assert not sup.watch((0.1 * i, 0.0), t, 0, (20.0, 0.0), 0.0)
        t += 0.5
    for q in range(10):  # standing, but the DFA state changes every 9 s
        for _ in range(18):
            assert not sup.watch((10.0, 0.0), t, q, (20.0, 0.0), 0.0)
            t += 0.5


def test_a_dwell_at_the_goal_is_not_stuck() -> None:
    sup = Supervisor(SupervisorParams(stuck_s=10.0))
    t = 0.0
    while t < 39.5:  # a 30 s dwell: allowed 30 + 10 s
        assert not sup.watch((1.0, 1.0), t, 0, (1.1, 1.0), 30.0)
        t += 0.5
    assert sup.watch((1.0, 1.0), 40.0, 0, (1.1, 1.0), 30.0)


def test_a_recovery_blocks_the_way_ahead_on_the_path_for_a_while() -> None:
    p = SupervisorParams()
    sup = Supervisor(p)
    path = [(0.0, 0.0), (0.2, 0.0), (0.4, 0.0), (0.8, 0.0)]
    spot = sup.block_ahead((0.0, 0.0), path, now_s=10.0)
    assert spot == (0.4, 0.0)  # the first point at least blocked_ahead_m (0.35 m) ahead
    assert sup.blocked_discs(10.0 + p.ban_s - 1.0) == ((0.4, 0.0, p.blocked_radius_m),)
    assert sup.blocked_discs(10.0 + p.ban_s) == ()
    assert sup.block_ahead((0.0, 0.0), [(0.0, 0.0), (0.1, 0.0)], 20.0) is None
    off = Supervisor(SupervisorParams(blocked_radius_m=0.0))
    assert off.block_ahead((0.0, 0.0), path, 0.0) is None


def test_goals_alternating_far_apart_commit_the_planner_to_one() -> None:
    sup = Supervisor(SupervisorParams(dither_switches=4, dither_window_s=10.0, commit_s=30.0))
    a, b = (12.6, 8.4), (6.5, 6.3)  # two frontiers on either side of the robot
    robot = (9.5, 8.0)
    t = 0.0
    for goal in (a, b, a, b):
        sup.note_goal(goal, t)
        assert sup.commitment(robot, t) is None
        t += 0.5
    sup.note_goal(a, t)  # the fourth jump
    assert sup.commitment(robot, t) == a
    assert sup.commitment(robot, t + 29.0) == a
    assert sup.commitment(robot, t + 30.0) is None  # for commit_s at most
    sup.committed = (a[0], a[1], 100.0)
    assert sup.commitment((12.5, 8.3), t) is None  # ... or until reached


def test_goals_that_change_now_and_then_are_not_dithering() -> None:
    sup = Supervisor(SupervisorParams(dither_switches=4, dither_window_s=10.0))
    t = 0.0
    for i in range(12):  # a new goal every 4 s (each reached, the next one chosen)
        sup.note_goal((2.0 * i, 0.0), t)
        sup.note_goal((2.0 * i + 0.2, 0.0), t + 2.0)  # the same goal, moved a little
        t += 4.0
    assert sup.committed is None
    off = Supervisor(SupervisorParams(commit_s=0.0))
    for i in range(8):
        off.note_goal(((12.6, 8.4), (6.5, 6.3))[i % 2], 0.5 * i)
    assert off.committed is None  # committing switched off

"""What the planner does where the paper is silent: start-up and lack of progress.

The paper's planner (§IV-D) re-solves eq. 10 at 2 Hz and executes the first waypoint; it
says nothing about a robot that starts facing a wall (its 110° lidar sees one frontier,
at its own spot) or one that stops making progress (a goal it cannot reach in practice,
a dwell the monitor does not credit). A robot must not stand still until the time runs
out, and must not give up before it has looked around. So, as a navigation stack's
behaviour tree would:

- **Look around first.** Before the first plan, the robot turns once in place
  (``lookaround_rad``, a full turn by default): the lidar and the camera then cover its
  surroundings, and no plan (hence no infeasibility verdict) is made before.
- **Watch progress.** Progress is the robot moving ``progress_m`` away from where it was,
  or the mission state changing. A stay at a waypoint counts as progress for the
  waypoint's dwell plus ``stuck_s``. With no progress for ``stuck_s`` the goal is
  *banned* (waypoints within ``ban_radius_m`` of it are skipped for ``ban_s``), the spot
  the path led to next (``blocked_ahead_m`` along it) is *blocked* for as long (a disc of
  ``blocked_radius_m`` that paths avoid, as a bumper's mark in a costmap: what stopped the
  robot is often a passage the map shows open, e.g. under a sofa's edge, and every other
  goal behind it would fail the same way), the robot turns in place (a recovery that also
  lets perception look again), and planning goes on.
- **Look where exploration leads.** On reaching a frontier waypoint the robot turns in
  place (``frontier_look_rad``) unless it already looked around within
  ``frontier_look_spacing_m``: with a 110° lidar, what lies beside a frontier is
  otherwise never seen, and the frontier is then used up (the paper's exploration ends
  when no frontier remains).
- **Stop dithering.** Re-solving eq. 10 at 2 Hz can alternate between two goals far
  apart whose order flips as the map changes (frontiers on both sides of the robot), so
  the robot walks back and forth and makes no progress. When the chosen goal has moved
  by more than ``DITHER_JUMP_M`` ``dither_switches`` times within ``dither_window_s``
  (walking back and forth can count as moving, so this does not wait for the watchdog),
  the planner *commits* to the goal it holds then: it keeps that waypoint while it stays
  in the plan and reachable, until reached or for ``commit_s``.
- **Give up for a reason.** After ``max_recoveries`` recoveries with no progress in
  between, the planner reports that it gave up (the plan says why; the mission service
  declares the mission infeasible with that reason).

Pure: the node feeds it poses and times [s]; distances in metres, angles in radians.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

from common.settings import SupervisorParams

#: A new goal farther than this [m] from the last one is a jump (dithering counts them).
DITHER_JUMP_M = 1.0
#: The robot has reached a committed goal within this distance [m].
AT_GOAL_M = 0.45


@dataclass
class Supervisor:
    """The state of the look-around and the watchdog of one episode."""

    params: SupervisorParams
    #: Angle turned so far in the look-around [rad]; None before it started.
    turned_rad: float | None = None
    lookaround_started_s: float = 0.0
    lookaround_done: bool = False
    last_yaw_rad: float = 0.0
    anchor_xy: tuple[float, float] | None = None
    anchor_s: float = 0.0
    anchor_state: int | None = None
    #: When the robot last made progress [s].
    progress_s: float = 0.0
    recoveries: int = 0
    #: (x, y, until [s]) of banned goals.
    banned: list[tuple[float, float, float]] = field(default_factory=list)
    #: (x, y, until [s]) of blocked spots: discs paths avoid.
    blocked: list[tuple[float, float, float]] = field(default_factory=list)
    gave_up: str = ""
    #: A recovery or look-around turn is under way until this time [s].
    recovering_until_s: float = -1.0
    #: Where the robot has turned in place [m].
    looked_at: list[tuple[float, float]] = field(default_factory=list)
    #: The last goal chosen and the times [s] it jumped to another since progress.
    last_goal_xy: tuple[float, float] | None = None
    goal_jumps_s: list[float] = field(default_factory=list)
    #: The committed goal (x, y, until [s]), when dithering was seen.
    committed: tuple[float, float, float] | None = None

    def looking_around(self, yaw_rad: float, now_s: float) -> bool:
        """Whether the start-up look-around is still going on (call once per cycle)."""
        if self.lookaround_done:
            return False
        p = self.params
        if self.turned_rad is None:
            self.turned_rad, self.lookaround_started_s, self.last_yaw_rad = 0.0, now_s, yaw_rad
        else:
            delta = (yaw_rad - self.last_yaw_rad + math.pi) % (2 * math.pi) - math.pi
            self.turned_rad += abs(delta)
            self.last_yaw_rad = yaw_rad
        if (
            p.lookaround_rad <= 0.0
            or self.turned_rad >= p.lookaround_rad - 0.05
            or now_s - self.lookaround_started_s >= p.lookaround_timeout_s
        ):
            self.lookaround_done = True
        return not self.lookaround_done

    def is_banned(self, x_m: float, y_m: float, now_s: float) -> bool:
        self.banned = [b for b in self.banned if b[2] > now_s]
        r = self.params.ban_radius_m
        return any(math.hypot(x_m - bx, y_m - by) < r for bx, by, _ in self.banned)

    def block_ahead(
        self, xy: tuple[float, float], path_xy_m: Sequence[tuple[float, float]], now_s: float
    ) -> tuple[float, float] | None:
        """Block the first point of the path at least ``blocked_ahead_m`` from the robot
        (the way it could not go) until ``now_s + ban_s``; that point, or None."""
        p = self.params
        if p.blocked_radius_m <= 0.0:
            return None
        for x, y in path_xy_m:
            if math.dist(xy, (x, y)) >= p.blocked_ahead_m:
                self.blocked.append((float(x), float(y), now_s + p.ban_s))
                return (float(x), float(y))
        return None

    def blocked_discs(self, now_s: float) -> tuple[tuple[float, float, float], ...]:
        """The blocked spots now, as (x, y, radius) discs [m]."""
        self.blocked = [b for b in self.blocked if b[2] > now_s]
        r = self.params.blocked_radius_m
        return tuple((x, y, r) for x, y, _ in self.blocked)

    def watch(
        self,
        xy: tuple[float, float],
        now_s: float,
        dfa_state: int | None,
        goal_xy: tuple[float, float] | None,
        goal_dwell_s: float,
    ) -> bool:
        """Update with this cycle's pose and goal; True when a recovery starts now (the
        goal is banned; the node turns the robot in place)."""
        p = self.params
        if self.gave_up:
            return False
        moved = self.anchor_xy is None or math.dist(xy, self.anchor_xy) >= p.progress_m
        if moved or dfa_state != self.anchor_state:
            self.anchor_xy, self.anchor_s, self.anchor_state = xy, now_s, dfa_state
            self.progress_s = now_s
            self.recoveries = 0
            return False
        if now_s < self.recovering_until_s:
            return False
        allowance = p.stuck_s
        if goal_xy is not None and math.dist(xy, goal_xy) < p.progress_m:
            allowance += goal_dwell_s  # dwelling there is what it should be doing
        if now_s - self.anchor_s < allowance:
            return False
        self.recoveries += 1
        if goal_xy is not None:
            self.banned.append((goal_xy[0], goal_xy[1], now_s + p.ban_s))
        if self.recoveries > p.max_recoveries:
            self.gave_up = (
                f"no progress since {self.progress_s:.1f} s after {p.max_recoveries} recoveries"
            )
            return False
        self.anchor_s = now_s  # give the recovery its own allowance
        return True

    def note_goal(self, goal_xy: tuple[float, float] | None, now_s: float) -> None:
        """Record this cycle's chosen goal; commit to it when the goals dither (see the
        module docstring)."""
        p = self.params
        if goal_xy is None:
            return
        last = self.last_goal_xy
        self.last_goal_xy = goal_xy
        if last is None or math.dist(last, goal_xy) <= DITHER_JUMP_M:
            return
        self.goal_jumps_s = [t for t in self.goal_jumps_s if t > now_s - p.dither_window_s]
        self.goal_jumps_s.append(now_s)
        if p.commit_s > 0.0 and len(self.goal_jumps_s) >= p.dither_switches:
            self.committed = (goal_xy[0], goal_xy[1], now_s + p.commit_s)
            self.goal_jumps_s = []

    def commitment(self, xy: tuple[float, float], now_s: float) -> tuple[float, float] | None:
        """The goal the planner is committed to now, if any (ended when reached or due)."""
        c = self.committed
        if c is None:
            return None
        if now_s >= c[2] or math.dist(xy, (c[0], c[1])) <= AT_GOAL_M:
            self.committed = None
            return None
        return (c[0], c[1])

    def look_at_frontier(
        self, xy: tuple[float, float], frontier_goal: tuple[float, float] | None
    ) -> bool:
        """Whether to turn in place now: the robot has reached the frontier waypoint it
        was heading for, and has not looked around near there yet."""
        p = self.params
        if frontier_goal is None or p.frontier_look_rad <= 0.0:
            return False
        if math.dist(xy, frontier_goal) > 0.45:
            return False
        if any(math.dist(xy, q) < p.frontier_look_spacing_m for q in self.looked_at):
            return False
        self.looked_at.append(xy)
        return True

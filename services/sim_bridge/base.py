"""Differential-drive base following the planner's path (paper §V "Platform": a Kobuki
base limited to 0.6 m/s and 1.5 rad/s).

The follower is pure pursuit (Coulter, "Implementation of the Pure Pursuit Path Tracking
Algorithm", CMU-RI-TR-92-01, 1992): steer on the arc through the path point one lookahead
distance ahead (along the path) of the robot's projection on it. The robot turns in place
when that point is more than ``turn_in_place_rad`` off its heading, slows down to stop at
the last point, and then stays there ``dwell_s`` seconds. Velocities and accelerations
are clipped to the limits.

The robot is a disc of ``radius_m``. Motion is integrated in sub-steps of at most 20 ms
(1.2 cm at full speed, a quarter of a cell), and a sub-step that would bring the disc's
centre closer than its radius to the centre of a blocked cell of the true occupancy is
refused (the grid convention of navigable space, so a path through navigable cells is
free): the base stops and reports a collision (once per contact), waits
``blocked_retry_s`` and tries again (a different goal is taken at once). Like a local
planner that drops the velocities that would collide (the dynamic window of Fox, Burgard &
Thrun, IEEE RAM 1997), the retry first looks for the heading nearest the way on (within
120°) whose first few centimetres the bumper allows, turns to it and drives
``_ESCAPE_M`` along it,
then follows the path again: a robot touching a corner with the path leading past it
slides off instead of pushing into it for ever (at most ``_ESCAPES`` times per goal). The
robot therefore never passes through a wall. Paths planned with a margin of a few centimetres
over the radius are followed without contact (pure pursuit cuts corners a little).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np
import numpy.typing as npt
from scipy.ndimage import distance_transform_edt

from common.msgs import Pose2D
from common.world.house import House
from common.world.params import BaseParams

BaseStatus = Literal["idle", "turning", "following", "dwelling", "done", "blocked", "stopped"]

_SUBSTEP_S = 0.02
#: A contact ends when the robot is this much farther than its radius from obstacles.
_CONTACT_RELEASE_M = 0.03
#: After a bumper contact the base turns in place until the carrot is this close to ahead.
_ALIGNED_RAD = 0.05
#: Escape headings tried after a contact: this far apart [rad], up to _ESCAPE_MAX_RAD off
#: the way on (smallest first, left before right). As far as 120°: the bumper takes a
#: point's clearance from its cell, so a robot stopped within millimetres of a cell
#: corner in a passage barely wider than itself (dev house_10, 0.41 m corner to corner)
#: has every heading within 60° of the way on start in a cell nearer an obstacle, and
#: one sideways (into the cell beside, farther from it) as the only way out.
_ESCAPE_STEP_RAD = math.radians(15.0)
_ESCAPE_MAX_RAD = math.radians(120.0)
#: An escape drives this far [m] at _ESCAPE_SPEED_MPS; a heading is open when the bumper
#: allows every point _ESCAPE_PROBE_M [m] along it, and along the headings the turn may
#: end at (within _ALIGNED_RAD): from the fractions of a millimetre of the first
#: sub-steps, accelerating from rest, to 4 cm.
_ESCAPE_M = 0.08
_ESCAPE_SPEED_MPS = 0.2
_ESCAPE_PROBE_M = (0.0005, 0.001, 0.002, 0.005, 0.01, 0.02, 0.03, 0.04)
#: Escapes per goal (a goal into a wall must not crawl along it for ever).
_ESCAPES = 3
#: How many segments ahead of the current one the projection may jump.
_PROGRESS_WINDOW = 50


@dataclass(frozen=True, eq=False)
class BaseGoal:
    """A path to follow: float (N, 2) points in metres, map frame, ending at the goal;
    then dwell ``dwell_s`` seconds there. ``stop`` halts the base. A goal with a different
    ``goal_id``, path or dwell replaces the current one; the same goal sent again keeps the
    follower's progress."""

    path_xy_m: npt.NDArray[np.float64]
    dwell_s: float = 0.0
    stop: bool = False
    goal_id: int = 0
    #: first turn in place by this angle [rad] (counter-clockwise positive)
    turn_rad: float = 0.0

    def same_as(self, other: BaseGoal | None) -> bool:
        return (
            other is not None
            and self.goal_id == other.goal_id
            and self.stop == other.stop
            and self.dwell_s == other.dwell_s
            and self.turn_rad == other.turn_rad
            and self.path_xy_m.shape == other.path_xy_m.shape
            and bool(np.array_equal(self.path_xy_m, other.path_xy_m))
        )


def wrap_angle(angle_rad: float) -> float:
    """Angle in [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def clearance_map(house: House) -> npt.NDArray[np.float64]:
    """Per cell, the distance (m) from its centre to the centre of the nearest blocked cell
    (0 on blocked cells): the occupancy-grid convention, in which a disc of radius r fits
    at a cell when no blocked cell centre lies within r (as navigable space is computed
    from a map)."""
    res = house.resolution_m
    free = ~house.occupancy
    return np.asarray(distance_transform_edt(free), dtype=np.float64) * res


@dataclass
class _Follow:
    goal: BaseGoal
    path: npt.NDArray[np.float64]
    tail_m: npt.NDArray[np.float64]  # per point, the path length from it to the end
    progress: int = 0
    arc_m: float = 0.0  # path length from the start to the robot's projection
    blocked_s: float = 0.0
    dwell_elapsed_s: float = 0.0
    status: BaseStatus = "following"
    #: what is left of the turn in place [rad] (its sign is the direction)
    turn_left_rad: float = 0.0
    #: after a bumper contact: turn in place to the carrot before driving again
    align: bool = False
    #: after a bumper contact: the heading [rad] to slide off along, and how far is left
    escape_rad: float | None = None
    escape_left_m: float = 0.0
    escapes: int = 0


@dataclass
class DiffDriveBase:
    """The robot base on a house: state, limits and the path follower."""

    house: House
    params: BaseParams
    x_m: float
    y_m: float
    yaw_rad: float
    v_mps: float = 0.0
    w_radps: float = 0.0
    distance_m: float = 0.0
    collisions: int = 0
    collided_last_step: bool = False
    _follow: _Follow | None = field(default=None, repr=False)
    _clearance: npt.NDArray[np.float64] = field(init=False, repr=False)
    _in_contact: bool = field(default=False, repr=False)

    def __post_init__(self) -> None:
        self._clearance = clearance_map(self.house)

    @property
    def pose(self) -> Pose2D:
        return Pose2D(x_m=self.x_m, y_m=self.y_m, yaw_rad=self.yaw_rad)

    @property
    def status(self) -> BaseStatus:
        return "idle" if self._follow is None else self._follow.status

    @property
    def goal(self) -> BaseGoal | None:
        return None if self._follow is None else self._follow.goal

    def clearance_at(self, x_m: float, y_m: float) -> float:
        """Distance (m) from (x, y) to the nearest blocked cell (negative inside one)."""
        row, col = self.house.cell_of(x_m, y_m)
        if not self.house.in_grid(row, col):
            return -1.0
        return float(self._clearance[row, col])

    def set_goal(self, goal: BaseGoal | None) -> None:
        """Adopt ``goal`` unless it is the one being followed (None keeps the current)."""
        if goal is None or goal.same_as(self.goal):
            return
        path = np.asarray(goal.path_xy_m, dtype=np.float64).reshape(-1, 2)
        steps = np.hypot(*np.diff(path, axis=0).T) if path.shape[0] > 1 else np.zeros(0)
        tail = np.concatenate([np.cumsum(steps[::-1])[::-1], [0.0]])
        status: BaseStatus = "stopped" if goal.stop or path.shape[0] == 0 else "following"
        turn = 0.0 if goal.stop else goal.turn_rad
        if abs(turn) > 1e-9:
            status = "turning"
        self._follow = _Follow(goal=goal, path=path, tail_m=tail, status=status, turn_left_rad=turn)
        if path.shape[0] > 1:
            # Start from the segment nearest the robot (a new path need not start at it).
            self._follow.progress = self._nearest_segment(path, 0, path.shape[0] - 1)[0]

    def step(self, dt_s: float, goal: BaseGoal | None = None) -> None:
        """Advance ``dt_s`` seconds towards ``goal`` (None: keep the current goal)."""
        self.set_goal(goal)
        self.collided_last_step = False
        n = max(1, math.ceil(dt_s / _SUBSTEP_S - 1e-9))
        h = dt_s / n
        for _ in range(n):
            v_cmd, w_cmd = self._command(h)
            self._integrate(h, v_cmd, w_cmd)

    # -- control --------------------------------------------------------------------------
    def _command(self, h_s: float) -> tuple[float, float]:
        follow = self._follow
        if follow is not None and follow.status == "blocked":
            # Like a controller's recovery: try the same goal again after a while.
            follow.blocked_s += h_s
            if follow.blocked_s >= self.params.blocked_retry_s - 1e-9:
                # Then face the way on before moving (an arc from a bad heading hits the
                # same obstacle again), as a local planner rotates in place; or, if the way
                # on itself is refused, slide off along a heading near it that is not.
                follow.status, follow.blocked_s, follow.align = "following", 0.0, True
                follow.escape_rad = self._escape_heading(follow)
                if follow.escape_rad is not None:
                    follow.escape_left_m, follow.escapes = _ESCAPE_M, follow.escapes + 1
        if follow is None or follow.status in ("stopped", "blocked", "done", "idle"):
            return 0.0, 0.0
        p = self.params
        if follow.status == "turning":
            left = abs(follow.turn_left_rad)
            if left > 1e-6:
                # Slow down to end the turn on its angle: w <= sqrt(2 alpha |left|).
                w = min(self._braking_turn_rate(left), left / h_s)
                return 0.0, math.copysign(w, follow.turn_left_rad)
            follow.status = "following"
        if follow.escape_rad is not None:
            return self._escape_command(follow, h_s)
        path = follow.path
        goal_x, goal_y = float(path[-1, 0]), float(path[-1, 1])
        dist_goal = math.hypot(goal_x - self.x_m, goal_y - self.y_m)
        if follow.status == "dwelling":
            follow.dwell_elapsed_s += h_s
            if follow.dwell_elapsed_s >= follow.goal.dwell_s - 1e-9:
                follow.status = "done"
            return 0.0, 0.0
        remaining = self._advance(follow, path)
        follow.arc_m = float(follow.tail_m[0]) - remaining
        if dist_goal <= p.goal_tolerance_m and remaining <= p.goal_tolerance_m + 1e-9:
            # Arrived: brake (the braking profile stops it near the last point), then dwell.
            if abs(self.v_mps) < 1e-9 and abs(self.w_radps) < 1e-9:
                follow.status = "dwelling" if follow.goal.dwell_s > 0.0 else "done"
            return 0.0, 0.0
        tx, ty = self._carrot(follow, path, follow.arc_m + p.lookahead_m)
        dx, dy = tx - self.x_m, ty - self.y_m
        ld = math.hypot(dx, dy)
        if ld < 1e-9:
            return 0.0, 0.0
        alpha = wrap_angle(math.atan2(dy, dx) - self.yaw_rad)
        if follow.align and abs(alpha) <= _ALIGNED_RAD:
            follow.align = False
        if abs(alpha) > p.turn_in_place_rad or follow.align:
            # Slow down to end the turn on the heading: w <= sqrt(2 alpha |alpha|).
            w = self._braking_turn_rate(alpha)
            return 0.0, math.copysign(w if follow.align else p.w_max_radps, alpha)
        # Brake to stop at the goal: v <= sqrt(2 a d), and creep in the last centimetres.
        v = min(p.v_max_mps, math.sqrt(2.0 * p.a_max_mps2 * max(remaining, 0.0)))
        v = max(v, min(0.05, p.v_max_mps))
        v *= max(math.cos(alpha), 0.0)
        curvature = 2.0 * math.sin(alpha) / ld
        w = curvature * v
        if abs(w) > p.w_max_radps:
            w = math.copysign(p.w_max_radps, w)
            v = abs(w / curvature)
        return v, w

    def _braking_turn_rate(self, angle_rad: float) -> float:
        """The turn rate [rad/s] that can still stop within ``angle_rad``:
        w <= sqrt(2 alpha |angle|), at most the limit."""
        p = self.params
        return min(p.w_max_radps, math.sqrt(2.0 * p.alpha_max_radps2 * abs(angle_rad)))

    def _refused(self, now_m: float, new_m: float) -> bool:
        """The bumper: a step from clearance ``now_m`` to ``new_m`` [m] is refused when it
        ends closer than the radius and closer than it started."""
        return new_m < self.params.radius_m - 1e-9 and new_m < now_m - 1e-9

    def _allowed(self, x_m: float, y_m: float) -> bool:
        """Whether the bumper lets the centre move from where it is to (x, y)."""
        return not self._refused(self.clearance_at(self.x_m, self.y_m), self.clearance_at(x_m, y_m))

    def _escape_heading(self, follow: _Follow) -> float | None:
        """After a contact: None when the way on (the carrot's bearing) is open or the
        goal has used its escapes; else the nearest heading to it, within
        _ESCAPE_MAX_RAD, whose first centimetres the bumper allows (None if none)."""
        if follow.escapes >= _ESCAPES or follow.path.shape[0] == 0:
            return None
        path = follow.path
        arc = float(follow.tail_m[0]) - self._advance(follow, path)
        tx, ty = self._carrot(follow, path, arc + self.params.lookahead_m)
        if math.hypot(tx - self.x_m, ty - self.y_m) < 1e-9:
            return None
        bearing = math.atan2(ty - self.y_m, tx - self.x_m)

        def open_along(heading: float) -> bool:
            # Open at the heading the turn may end at too (within _ALIGNED_RAD of it).
            return all(
                self._allowed(self.x_m + d * math.cos(h), self.y_m + d * math.sin(h))
                for h in (heading, heading - _ALIGNED_RAD, heading + _ALIGNED_RAD)
                for d in _ESCAPE_PROBE_M
            )

        if open_along(bearing):
            return None
        steps = round(_ESCAPE_MAX_RAD / _ESCAPE_STEP_RAD)
        for k in range(1, steps + 1):
            for sign in (1.0, -1.0):
                heading = wrap_angle(bearing + sign * k * _ESCAPE_STEP_RAD)
                if open_along(heading):
                    return heading
        return None

    def _escape_command(self, follow: _Follow, h_s: float) -> tuple[float, float]:
        """Turn in place to the escape heading, then drive straight along it."""
        assert follow.escape_rad is not None
        p = self.params
        alpha = wrap_angle(follow.escape_rad - self.yaw_rad)
        if abs(alpha) > _ALIGNED_RAD and follow.escape_left_m >= _ESCAPE_M:
            return 0.0, math.copysign(self._braking_turn_rate(alpha), alpha)
        follow.escape_left_m -= abs(self.v_mps) * h_s
        if follow.escape_left_m <= 0.0:
            follow.escape_rad, follow.align = None, True  # then face the way on again
            return 0.0, 0.0
        return min(_ESCAPE_SPEED_MPS, p.v_max_mps), 0.0

    def _advance(self, follow: _Follow, path: npt.NDArray[np.float64]) -> float:
        """Move ``progress`` to the segment nearest the robot (never backwards, within a
        window ahead) and return the path length remaining from the projection (m)."""
        n = path.shape[0]
        if n == 1:
            return math.hypot(path[0, 0] - self.x_m, path[0, 1] - self.y_m)
        lo = follow.progress
        k, s, seg_len = self._nearest_segment(path, lo, min(n - 1, lo + _PROGRESS_WINDOW))
        follow.progress = k
        return seg_len * (1.0 - s) + float(follow.tail_m[k + 1])

    def _nearest_segment(
        self, path: npt.NDArray[np.float64], lo: int, hi: int
    ) -> tuple[int, float, float]:
        """Among segments lo..hi-1, the one nearest the robot (the first of equals), the
        robot's projection on it (0..1) and its length (m)."""
        a = path[lo:hi]
        seg = path[lo + 1 : hi + 1] - a
        seg2 = np.einsum("ij,ij->i", seg, seg)
        rel = np.array([self.x_m, self.y_m]) - a
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(seg2 > 1e-18, np.einsum("ij,ij->i", rel, seg) / seg2, 0.0)
        s = np.clip(s, 0.0, 1.0)
        d = np.hypot(rel[:, 0] - s * seg[:, 0], rel[:, 1] - s * seg[:, 1])
        k = int(np.argmin(d))
        return lo + k, float(s[k]), math.sqrt(float(seg2[k]))

    def _carrot(
        self, follow: _Follow, path: npt.NDArray[np.float64], arc_m: float
    ) -> tuple[float, float]:
        """The path point ``arc_m`` along the path from its start (the last point beyond)."""
        total = float(follow.tail_m[0])
        if path.shape[0] == 1 or arc_m >= total:
            return float(path[-1, 0]), float(path[-1, 1])
        cum = total - follow.tail_m  # path length from the start to each point
        i = int(np.searchsorted(cum, arc_m, side="right")) - 1
        i = min(max(i, 0), path.shape[0] - 2)
        seg = cum[i + 1] - cum[i]
        t = 0.0 if seg < 1e-12 else (arc_m - cum[i]) / seg
        return (
            float(path[i, 0] + t * (path[i + 1, 0] - path[i, 0])),
            float(path[i, 1] + t * (path[i + 1, 1] - path[i, 1])),
        )

    # -- motion ---------------------------------------------------------------------------
    def _integrate(self, h_s: float, v_cmd: float, w_cmd: float) -> None:
        p = self.params
        dv = p.a_max_mps2 * h_s
        dw = p.alpha_max_radps2 * h_s
        v = min(max(v_cmd, self.v_mps - dv), self.v_mps + dv)
        w = min(max(w_cmd, self.w_radps - dw), self.w_radps + dw)
        v = min(max(v, -p.v_max_mps), p.v_max_mps)
        w = min(max(w, -p.w_max_radps), p.w_max_radps)
        mid = self.yaw_rad + 0.5 * w * h_s
        nx = self.x_m + v * h_s * math.cos(mid)
        ny = self.y_m + v * h_s * math.sin(mid)
        if v != 0.0:
            now = self.clearance_at(self.x_m, self.y_m)
            new = self.clearance_at(nx, ny)
            if self._refused(now, new):
                # Bumper: refuse the step, stop, report once per contact.
                if not self._in_contact:
                    self.collisions += 1
                self._in_contact = True
                self.collided_last_step = True
                self.v_mps = 0.0
                self.w_radps = 0.0
                if self._follow is not None:
                    self._follow.status = "blocked"
                return
            if new >= p.radius_m + _CONTACT_RELEASE_M:
                self._in_contact = False  # clear of the obstacle: the next touch counts
            self.distance_m += math.hypot(nx - self.x_m, ny - self.y_m)
            self.x_m, self.y_m = nx, ny
        self.yaw_rad = wrap_angle(self.yaw_rad + w * h_s)
        self.v_mps, self.w_radps = v, w
        follow = self._follow
        if follow is not None and follow.status == "turning" and w != 0.0:
            turned = w * h_s
            if turned * follow.turn_left_rad > 0:
                left = follow.turn_left_rad - turned
                follow.turn_left_rad = 0.0 if left * follow.turn_left_rad <= 0 else left

"""The one settings object every process reads (ARCHITECTURE.md §6).

Defaults are the paper's numbers. Any field can be overridden from the environment with
the ``COEXPLORE_`` prefix and ``__`` between levels, e.g.
``COEXPLORE_PLANNER__GAMMA_M=6`` or ``COEXPLORE_CLOCK__MODE=realtime``.
"""

from __future__ import annotations

import math
from typing import Literal

from pydantic import BaseModel, ConfigDict, Field
from pydantic_settings import BaseSettings, SettingsConfigDict

from common.grid.params import GridParams
from common.ltlf.params import MissionParams
from common.scene.params import PerceptionParams, VerificationParams, VlmParams, VlmStubParams
from common.world.params import WorldParams


class SupervisorParams(BaseModel):
    """Start-up look-around and progress watchdog of the planner
    (``services/planner/supervisor.py``)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: Turn in place this much before the first plan [rad] (0: no look-around).
    lookaround_rad: float = Field(default=2 * math.pi, ge=0.0, le=4 * math.pi)
    #: The look-around ends after this long at most [s] (a base that cannot turn).
    lookaround_timeout_s: float = Field(default=15.0, gt=0.0)
    #: Moving this far from the last progress point is progress [m].
    progress_m: float = Field(default=0.5, gt=0.0)
    #: No progress for this long [s] is being stuck.
    stuck_s: float = Field(default=15.0, gt=0.0)
    #: A stuck goal bans waypoints within this distance [m] of it ...
    ban_radius_m: float = Field(default=0.6, ge=0.0)
    #: ... for this long [s]; so is the spot the path led to next, this far [m] ahead of
    #: the robot, as a disc of this radius [m] paths avoid (0: none).
    ban_s: float = Field(default=60.0, ge=0.0)
    blocked_ahead_m: float = Field(default=0.35, gt=0.0)
    blocked_radius_m: float = Field(default=0.15, ge=0.0)
    #: Recoveries without progress in between before giving up.
    max_recoveries: int = Field(default=3, ge=1)
    #: On reaching a frontier waypoint, turn in place this much [rad] (the lidar sees
    #: 110°: what lies beside or behind the frontier is seen too) ...
    frontier_look_rad: float = Field(default=2 * math.pi, ge=0.0, le=4 * math.pi)
    #: ... unless it looked around within this distance [m] already.
    frontier_look_spacing_m: float = Field(default=1.5, ge=0.0)
    #: Dithering: the chosen goal jumping this many times [count] (by more than 1 m each
    #: time) within ``dither_window_s`` [s] ...
    dither_switches: int = Field(default=4, ge=2)
    dither_window_s: float = Field(default=10.0, gt=0.0)
    #: ... commits the planner to the goal it holds then for up to this long [s] (while
    #: that waypoint stays in the plan and reachable), instead of re-choosing every cycle
    #: (0: never commit).
    commit_s: float = Field(default=30.0, ge=0.0)


class PlannerParams(BaseModel):
    """Waypoint values and the greedy order (paper eqs. 5-10, §V "Values", "Planning")."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    rate_hz: float = 2.0
    v_g: float = 0.1
    v_h: float = 0.4
    v_max: float = 1.0
    #: Scales every semantic value: v_s of eq. 6 (so v_s^max = semantic_scale) and v_h
    #: (the "semantic" group of the paper's Table IV).
    semantic_scale: float = 1.0
    n_ref: float = 3.0
    beta_total: float = 0.15
    lambda_penalty: float = 50.0
    gamma_m: float = 4.0
    cluster_radius_m: float = 2.0
    #: One robot model (``grid.robot_radius_m``, equal to ``world.base.radius_m``): routes
    #: keep this much clearance [m] beyond the robot radius where they can (the path
    #: follower cuts corners) ...
    clearance_margin_m: float = 0.12
    #: ... and at least this much [m] through narrow passages: a 0.18 m robot then passes
    #: the gaps the houses' 0.2 m agent walks (0.4 m, 8 cells of 5 cm). A cell is blocked
    #: when its centre lies within the inflation radius of an occupied cell's centre,
    #: boundary included, so along the grid's axes the radius is in effect rounded up to
    #: the next whole cell: 0.19 m keeps 0.20 m from the nearest occupied cell's centre
    #: and leaves two cells of an 8-cell gap navigable, where 0.20 m (0.25 m in effect)
    #: closed it. The lidar marks a cell occupied when a beam ends anywhere in it, so a
    #: mapped obstacle is up to a cell wider than the true one on each side.
    min_clearance_margin_m: float = 0.01
    supervisor: SupervisorParams = SupervisorParams()


class ClockParams(BaseModel):
    """Time (ARCHITECTURE.md §4): lockstep ticks of ``dt_s`` or real time at ``rate``."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    mode: Literal["lockstep", "realtime"] = "lockstep"
    #: One tick [s] of sim time.
    dt_s: float = Field(default=0.1, gt=0.0, le=1.0)
    #: Sim seconds per wall second in real time (a service's timer period is
    #: dt_s / rate; beyond 100 the timers would spin).
    realtime_rate: float = Field(default=1.0, gt=0.0, le=100.0)
    #: The episode ends as a timeout at this sim time [s].
    max_sim_time_s: float = Field(default=600.0, gt=0.0, le=1_000_000.0)
    watermark_timeout_s: float = Field(default=60.0, gt=0.0)
    #: Services the clock master waits for at every tick (lockstep).
    participants: tuple[str, ...] = ("mapping", "perception", "mission", "planner")


class BusParams(BaseModel):
    """How a process reaches the zenoh network (ARCHITECTURE.md §3)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    connect: tuple[str, ...] = ("tcp/127.0.0.1:7447",)
    listen: tuple[str, ...] = ()
    mode: Literal["peer", "client", "router"] = "client"
    #: A zenoh JSON5 configuration file (``deploy/zenoh/*.json5``: TLS, user/password,
    #: access control). What it sets wins; ``mode``, ``connect`` and ``listen`` above fill
    #: only what it leaves unset.
    config_file: str | None = None
    shared_memory: bool = False
    connect_timeout_s: float = 10.0
    close_timeout_s: float = 5.0


#: Strategies that use the existence belief (``services/planner/strategies/verified.py``).
VERIFIED_STRATEGIES = frozenset({"coexplore_verified"})


class Settings(BaseSettings):
    """All parameters of a run, in one object."""

    model_config = SettingsConfigDict(
        env_prefix="COEXPLORE_", env_nested_delimiter="__", frozen=True, extra="forbid"
    )

    robot_id: str = "robot1"
    #: The episode every message is stamped with (``coexplore up`` draws one per run);
    #: services drop messages of another episode. Empty: accept any.
    episode_id: str = Field(default="", max_length=64)
    seed: int = Field(default=0, ge=0)
    #: Where the planner and perception keep what they resume from after a restart
    #: (``common/statefile.py``; mapping and mission use ``grid.state_dir`` and
    #: ``mission.state_dir``). None: nothing is kept.
    state_dir: str | None = None
    clock: ClockParams = ClockParams()
    bus: BusParams = BusParams()
    world: WorldParams = WorldParams()
    grid: GridParams = GridParams()
    perception: PerceptionParams = PerceptionParams()
    vlm: VlmParams = VlmParams()
    vlm_stub: VlmStubParams = VlmStubParams()
    mission: MissionParams = MissionParams()
    planner: PlannerParams = PlannerParams()
    verification: VerificationParams = VerificationParams()
    #: The planner strategy of the run (``coexplore up --strategy``); the other services
    #: read it only to know whether the existence belief is in use.
    strategy: str = "frontier_then_target"

    @property
    def verified(self) -> bool:
        """Whether the existence belief and the checks built on it are on: forced by
        ``verification.enabled``, else on for the strategies built on it."""
        forced = self.verification.enabled
        if forced is not None:
            return forced
        return self.strategy in VERIFIED_STRATEGIES

    @property
    def credit_walk_up(self) -> bool:
        """Whether a needed atom is credited only where the robot could walk up to the
        object on its map (``verification.credit_walk_up``, under the existence belief)."""
        return self.verified and self.verification.credit_walk_up

    @property
    def credit_radius_m(self) -> float:
        """The distance [m] within which an atom the mission needs true is credited:
        r_visit (the paper), less ``verification.credit_margin_m`` under verify before
        credit."""
        r_visit = self.mission.r_visit_m
        v = self.verification
        if self.verified and v.verify_credit and v.credit_margin_m > 0:
            return max(0.0, r_visit - v.credit_margin_m)
        return r_visit

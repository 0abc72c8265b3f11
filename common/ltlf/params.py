"""Parameters of mission monitoring (paper §V "Mission monitoring")."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict, Field


class MissionParams(BaseModel):
    """A proposition holds within r_visit of an instance after tau_visit (0 under negation)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: Distance [m] from an object instance within which the robot is "at" it.
    r_visit_m: float = Field(default=0.75, gt=0.0)
    #: Default dwell τ [s] of an atom that occurs positively and gives no ``dwell_s``.
    tau_visit_s: float = Field(default=5.0, ge=0.0)
    #: The monitor credits a dwell τ > 0 only after τ + this [s] in range of the estimate:
    #: an estimated footprint is crossed up to ~0.5 m (at 0.6 m/s, < 1 s) before the true
    #: one, and the stay must last τ at the true object too (τ = 0 stays immediate).
    dwell_margin_s: float = Field(default=1.0, ge=0.0)
    #: Directory [path] where the mission service persists its state after each change and
    #: resumes from on start; ``None``: no persistence. One file per robot id.
    state_dir: str | None = None
    #: Consecutive plans [count] with nothing left to do (no frontier, no reachable
    #: target) after which a running mission is declared infeasible: the objects it still
    #: needs are mapped but cannot be reached (often a misdetection). At 2 Hz, 10 is 5 s.
    stuck_plans: int = Field(default=10, ge=1)

"""Parameters of mission monitoring (paper §V "Mission monitoring")."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class MissionParams(BaseModel):
    """A proposition holds within r_visit of an instance after tau_visit (0 under negation)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    r_visit_m: float = 0.75
    tau_visit_s: float = 5.0

"""Parameters of the occupancy grid and the geometric engine (paper §IV-A, §V "Mapping")."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class GridParams(BaseModel):
    """Occupancy grid at 0.05 m with log-odds updates; frontier and geodesic settings."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    resolution_m: float = 0.05
    log_odds_hit: float = 0.85
    log_odds_miss: float = -0.4
    log_odds_min: float = -2.0
    log_odds_max: float = 3.5
    occupied_threshold: float = 0.6
    free_threshold: float = -0.6
    robot_radius_m: float = 0.18
    frontier_min_cells: int = 8
    frontier_split_m: float = 2.0
    geodesic_resolution_m: float = 0.1
    snapshot_period_s: float = 2.0
    tile_cells: int = 32

"""Parameters of the simulated world: sensors and robot base (ARCHITECTURE.md §1, §6)."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class LidarParams(BaseModel):
    """2D lidar (paper §V "Mapping"): 110° forward field of view, 4 m range."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    fov_deg: float = 110.0
    range_max_m: float = 4.0
    beams: int = 220
    range_noise_std_m: float = 0.01


class CameraParams(BaseModel):
    """RGB-D camera rendered from the 2D world."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    width_px: int = 320
    height_px: int = 240
    hfov_deg: float = 79.0
    height_m: float = 0.9
    range_max_m: float = 6.0
    period_s: float = 0.3


class BaseParams(BaseModel):
    """Differential-drive base (paper §V "Platform"): 0.6 m/s, 1.5 rad/s."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    v_max_mps: float = 0.6
    w_max_radps: float = 1.5
    radius_m: float = 0.18
    lookahead_m: float = 0.4
    goal_tolerance_m: float = 0.15
    pose_noise_std_m: float = 0.0
    yaw_noise_std_rad: float = 0.0


class WorldParams(BaseModel):
    """Everything sim_bridge needs to simulate a house and a robot."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    lidar: LidarParams = LidarParams()
    camera: CameraParams = CameraParams()
    base: BaseParams = BaseParams()
    resolution_m: float = 0.05

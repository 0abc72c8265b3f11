"""Parameters of the simulated world: sensors and robot base (ARCHITECTURE.md §1, §6)."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict


class LidarParams(BaseModel):
    """2D lidar (paper §V "Mapping"): 110° forward field of view, 4 m range."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: field of view, centred on the heading [deg]
    fov_deg: float = 110.0
    #: maximum range; beyond it a beam reads ``inf`` [m]
    range_max_m: float = 4.0
    #: number of beams spread evenly over the field of view
    beams: int = 220
    #: standard deviation of the Gaussian range noise [m]
    range_noise_std_m: float = 0.01


class CameraParams(BaseModel):
    """RGB-D camera rendered from the 2D world."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: image size [px]
    width_px: int = 320
    height_px: int = 240
    #: horizontal field of view [deg] (square pixels: fy = fx)
    hfov_deg: float = 79.0
    #: height of the optical centre above the floor [m]; the camera looks along the heading
    height_m: float = 0.9
    #: depth beyond this reads ``inf`` [m]
    range_max_m: float = 6.0
    #: time between rendered frames [s]
    period_s: float = 0.3
    #: "image" for a (H, W) depth image, "row" for the (W,) row at the optical axis
    depth: Literal["image", "row"] = "image"
    #: paint the category name on large boxes (helps a real VLM; the stub ignores pixels)
    draw_labels: bool = True
    #: draw the image; False sends a blank image of the same size with the same depth and
    #: ground truth: only for the VLM stub, which reads nothing else (the benchmark path)
    pixels: bool = True


class BaseParams(BaseModel):
    """Differential-drive base (paper §V "Platform"): 0.6 m/s, 1.5 rad/s."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: linear speed limit [m/s]
    v_max_mps: float = 0.6
    #: angular speed limit [rad/s]
    w_max_radps: float = 1.5
    #: linear acceleration limit [m/s²]
    a_max_mps2: float = 1.0
    #: angular acceleration limit [rad/s²]
    alpha_max_radps2: float = 4.0
    #: robot footprint radius (a disc) [m]
    radius_m: float = 0.18
    #: pure-pursuit lookahead, along the path from the robot's projection on it [m]
    lookahead_m: float = 0.2
    #: turn in place when the lookahead point is further off the heading than this [rad]
    turn_in_place_rad: float = 0.5
    #: after a collision, try the same goal again after this long [s]
    blocked_retry_s: float = 1.0
    #: the goal is reached within this distance of the path's last point [m]
    goal_tolerance_m: float = 0.15
    #: standard deviation of the noise on the reported pose, per axis [m]
    pose_noise_std_m: float = 0.0
    #: standard deviation of the noise on the reported heading [rad]
    yaw_noise_std_rad: float = 0.0


class GeneratorParams(BaseModel):
    """The procedural house generator (``common.world.generator``)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: range of the total floor area, drawn uniformly per house [m²]
    area_min_m2: float = 60.0
    area_max_m2: float = 250.0
    #: categories (lower-case words, e.g. "washing machine") never placed
    exclude_categories: tuple[str, ...] = ()
    #: categories placed at least once (where their prior is highest) unless excluded
    require_categories: tuple[str, ...] = ()
    #: wall thickness [m] and height [m]
    wall_thickness_m: float = 0.1
    wall_height_m: float = 2.6
    #: every room must be reachable by a disc of this radius [m] (robot plus margin)
    reach_radius_m: float = 0.25


class WorldParams(BaseModel):
    """Everything sim_bridge needs to simulate a house and a robot."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    lidar: LidarParams = LidarParams()
    camera: CameraParams = CameraParams()
    base: BaseParams = BaseParams()
    #: resolution of the true occupancy grid [m]
    resolution_m: float = 0.05
    #: the procedural houses (``load_house(..., generator=...)``)
    generator: GeneratorParams = GeneratorParams()
    #: the robot's start pose (x [m], y [m], yaw [rad]) instead of the house's own
    #: (benchmark episodes start from seeded poses); None: the house's start
    start: tuple[float, float, float] | None = None
    #: the seed of a ``generated`` house; None: the episode's seed
    house_seed: int | None = None
    #: how lidar and camera rays are marched: "numpy" (chunks of samples) or "compiled"
    #: (the same arithmetic one ray at a time, compiled with numba on first use: the same
    #: hits, faster; the benchmark path)
    raycast: Literal["numpy", "compiled"] = "numpy"

"""Simulated 2D lidar (paper §V "Mapping": 110° forward field of view, 4 m range).

Beams are spread evenly over the field of view, centred on the heading; beam i points at
``angle_min_rad + i * angle_increment_rad`` relative to the heading (counter-clockwise
positive). A range is the distance to the first wall or blocking object of the true
occupancy, plus Gaussian noise; ``inf`` where nothing is hit within ``range_max_m``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from common.world.house import House
from common.world.params import LidarParams
from services.sim_bridge.raycast import GridRayCaster

F32Array = npt.NDArray[np.float32]


@dataclass(frozen=True)
class Scan:
    """One scan: beam geometry (rad, relative to the heading), maximum range (m), and the
    float32 ranges (m, ``inf`` = no return). ``swept_flat`` are the flat indices (row-major)
    of the grid cells the beams crossed, hit cells included: what a mapper observed."""

    angle_min_rad: float
    angle_increment_rad: float
    range_max_m: float
    ranges_m: F32Array
    swept_flat: npt.NDArray[np.intp]


class Lidar:
    """A planar lidar on the robot's centre, casting against ``house.occupancy``."""

    def __init__(self, house: House, params: LidarParams, *, compiled: bool = False) -> None:
        if params.beams < 2:
            raise ValueError("a lidar needs at least 2 beams")
        self.params = params
        fov = math.radians(params.fov_deg)
        self.angle_min_rad = -fov / 2.0
        self.angle_increment_rad = fov / (params.beams - 1)
        self._relative = self.angle_min_rad + self.angle_increment_rad * np.arange(
            params.beams, dtype=np.float64
        )
        self._caster = GridRayCaster(
            house.occupancy,
            house.origin_x_m,
            house.origin_y_m,
            house.resolution_m,
            compiled=compiled,
        )

    def scan(self, x_m: float, y_m: float, yaw_rad: float, rng: np.random.Generator) -> Scan:
        """A scan from pose (x, y, yaw), with range noise drawn from ``rng``."""
        p = self.params
        hits = self._caster.cast(x_m, y_m, yaw_rad + self._relative, p.range_max_m, want_swept=True)
        ranges = hits.distance_m
        if p.range_noise_std_m > 0.0:
            noise = rng.normal(0.0, p.range_noise_std_m, size=ranges.shape)
            finite = np.isfinite(ranges)
            ranges = np.where(finite, np.clip(ranges + noise, 0.0, p.range_max_m), np.inf)
        return Scan(
            angle_min_rad=self.angle_min_rad,
            angle_increment_rad=self.angle_increment_rad,
            range_max_m=p.range_max_m,
            ranges_m=ranges.astype(np.float32),
            swept_flat=hits.swept_flat,
        )

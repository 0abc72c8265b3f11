"""The simulated robot in its house (ARCHITECTURE.md §1, sim mode): base, lidar, RGB-D
camera and the coverage of what the lidar has seen (the paper's coverage metric, §VI).

Pure and deterministic: one seed gives the same trajectory and the same sensor noise.
Separate random streams (spawned from the seed) feed the lidar and the pose noise, so the
sequence of one does not depend on how often the other is sampled.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from common.msgs import CameraIntrinsics, NavGoal, Pose2D
from common.world.house import House
from common.world.params import WorldParams
from services.sim_bridge.base import BaseGoal, BaseStatus, DiffDriveBase, wrap_angle
from services.sim_bridge.camera import Camera, Frame
from services.sim_bridge.lidar import Lidar, Scan


def goal_from_msg(msg: NavGoal) -> BaseGoal:
    """The base goal of a ``nav/goal`` message."""
    path = np.asarray(msg.path_xy_m.to_array(), dtype=np.float64).reshape(-1, 2)
    if path.shape[0] == 0 and not msg.stop:
        path = np.array([[msg.goal.x_m, msg.goal.y_m]], dtype=np.float64)
    return BaseGoal(
        path_xy_m=path,
        dwell_s=msg.dwell_s,
        stop=msg.stop,
        goal_id=msg.goal_id,
        turn_rad=msg.turn_rad,
    )


class Simulator:
    """A robot in ``house`` with the sensors and base of ``world_params``."""

    def __init__(self, house: House, world_params: WorldParams, seed: int) -> None:
        self.house = house
        self.params = world_params
        lidar_seq, pose_seq = np.random.SeedSequence(seed).spawn(2)
        self._lidar_rng = np.random.default_rng(lidar_seq)
        self._pose_rng = np.random.default_rng(pose_seq)
        start = house.start
        self.base = DiffDriveBase(
            house=house,
            params=world_params.base,
            x_m=start.x_m,
            y_m=start.y_m,
            yaw_rad=start.yaw_rad,
        )
        compiled = world_params.raycast == "compiled"
        self.lidar = Lidar(house, world_params.lidar, compiled=compiled)
        self.camera_model = Camera(house, world_params.camera, compiled=compiled)
        self.time_s = 0.0
        self._observed = np.zeros(house.occupancy.size, dtype=bool)
        self._free_flat = house.free_mask.ravel()
        self._n_free = max(1, int(self._free_flat.sum()))
        self._n_seen_free = 0
        self.last_scan: Scan | None = None
        self.last_frame: Frame | None = None

    # -- motion ---------------------------------------------------------------------------
    def step(self, dt_s: float, goal: BaseGoal | None = None) -> None:
        """Advance the base ``dt_s`` seconds; ``goal`` replaces the current one unless it is
        the same goal (None keeps following the current one)."""
        self.base.step(dt_s, goal)
        self.time_s += dt_s

    @property
    def pose(self) -> Pose2D:
        """The true pose."""
        return self.base.pose

    def reported_pose(self) -> Pose2D:
        """The pose as odometry/localization reports it (true pose plus the configured
        Gaussian noise; equal to :attr:`pose` with the default zero noise)."""
        p = self.params.base
        pose = self.base.pose
        if p.pose_noise_std_m <= 0.0 and p.yaw_noise_std_rad <= 0.0:
            return pose
        dx, dy = self._pose_rng.normal(0.0, p.pose_noise_std_m, size=2)
        dyaw = float(self._pose_rng.normal(0.0, p.yaw_noise_std_rad))
        return Pose2D(
            x_m=pose.x_m + float(dx),
            y_m=pose.y_m + float(dy),
            yaw_rad=wrap_angle(pose.yaw_rad + dyaw),
        )

    @property
    def velocity(self) -> tuple[float, float]:
        """(linear m/s, angular rad/s)."""
        return self.base.v_mps, self.base.w_radps

    @property
    def distance_m(self) -> float:
        return self.base.distance_m

    @property
    def collisions(self) -> int:
        return self.base.collisions

    @property
    def collided(self) -> bool:
        """True when the last step was stopped by a collision."""
        return self.base.collided_last_step

    @property
    def base_status(self) -> BaseStatus:
        return self.base.status

    # -- sensors --------------------------------------------------------------------------
    def scan(self) -> tuple[float, float, float, npt.NDArray[np.float32]]:
        """A lidar scan from the true pose: (angle_min_rad, angle_increment_rad,
        range_max_m, ranges float32 with inf where nothing was hit). Marks the swept cells
        as observed."""
        pose = self.base.pose
        scan = self.lidar.scan(pose.x_m, pose.y_m, pose.yaw_rad, self._lidar_rng)
        swept = scan.swept_flat
        new = np.unique(swept[~self._observed[swept]])
        self._observed[new] = True
        self._n_seen_free += int(np.count_nonzero(self._free_flat[new]))
        self.last_scan = scan
        return scan.angle_min_rad, scan.angle_increment_rad, scan.range_max_m, scan.ranges_m

    def camera(self) -> tuple[bytes, npt.NDArray[np.float32], CameraIntrinsics]:
        """A camera frame from the true pose: (PNG bytes with the embedded ground truth,
        blank with ``CameraParams.pixels`` off; depth float32 (H, W) or (W,) in metres per
        ``CameraParams.depth``; intrinsics)."""
        pose = self.base.pose
        frame = self.camera_model.render(
            pose.x_m, pose.y_m, pose.yaw_rad, pixels=self.params.camera.pixels
        )
        self.last_frame = frame
        png = self.camera_model.encode(frame)
        if self.params.camera.depth == "row":
            depth = self.camera_model.depth_row(frame)
        else:
            depth = frame.depth_m
        return png, depth, self.camera_model.intrinsics

    def observed_free_fraction(self) -> float:
        """Coverage: the fraction of the true free cells that some scan has swept."""
        return self._n_seen_free / self._n_free

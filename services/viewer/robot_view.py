"""The robot and its sensors in Foxglove: pose, trajectory, the path it follows, the lidar
scan (paper §V: 110°, 4 m), the camera frame and the VLM's boxes on it (paper §IV-A)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import numpy.typing as npt
from foxglove.messages import (
    CompressedImage,
    ImageAnnotations,
    LaserScan,
    Point2,
    PointsAnnotation,
    PointsAnnotationType,
    PoseInFrame,
    PosesInFrame,
    TextAnnotation,
)

from common.msgs import CameraFrame, Detection2D, Pose2D
from common.msgs import LaserScan as ScanMsg
from services.viewer.primitives import name_colour, pose, rgba, timestamp
from services.viewer.topics import FRAME_ID

#: The frame of camera images (they are not placed in the 3D scene).
CAMERA_FRAME_ID = "camera"


def robot_pose(stamp_s: float, p: Pose2D) -> PoseInFrame:
    return PoseInFrame(
        timestamp=timestamp(stamp_s), frame_id=FRAME_ID, pose=pose(p.x_m, p.y_m, p.yaw_rad)
    )


def poses_in_frame(stamp_s: float, poses: Sequence[Pose2D]) -> PosesInFrame:
    """A sequence of planar poses (a trajectory or a path) in the map frame."""
    return PosesInFrame(
        timestamp=timestamp(stamp_s),
        frame_id=FRAME_ID,
        poses=[pose(p.x_m, p.y_m, p.yaw_rad) for p in poses],
    )


def path_poses(path_xy_m: npt.NDArray[np.float64]) -> list[Pose2D]:
    """The (N, 2) path [m] as poses heading along each segment (the last keeps the heading
    of the segment before it)."""
    pts = np.asarray(path_xy_m, dtype=np.float64).reshape(-1, 2)
    n = len(pts)
    out: list[Pose2D] = []
    for i in range(n):
        a, b = (i, i + 1) if i + 1 < n else (i - 1, i)
        yaw = 0.0
        if a >= 0:
            dx, dy = pts[b] - pts[a]
            yaw = math.atan2(float(dy), float(dx))
        out.append(Pose2D(x_m=float(pts[i, 0]), y_m=float(pts[i, 1]), yaw_rad=yaw))
    return out


class Trajectory:
    """The robot's poses since the start, kept when it moved ``min_step_m`` or turned
    ``min_turn_rad`` (bounded by ``max_poses``: past it, every other pose is dropped)."""

    def __init__(
        self, min_step_m: float = 0.02, min_turn_rad: float = 0.1, max_poses: int = 20_000
    ) -> None:
        self.min_step_m = min_step_m
        self.min_turn_rad = min_turn_rad
        self.max_poses = max_poses
        self.poses: list[Pose2D] = []

    def add(self, p: Pose2D) -> bool:
        """Add a pose; whether it was kept."""
        if self.poses:
            last = self.poses[-1]
            turn = abs(math.remainder(p.yaw_rad - last.yaw_rad, math.tau))
            if (
                math.hypot(p.x_m - last.x_m, p.y_m - last.y_m) < self.min_step_m
                and turn < self.min_turn_rad
            ):
                return False
        self.poses.append(p)
        if len(self.poses) > self.max_poses:
            self.poses = self.poses[::2]
        return True


def laser_scan(msg: ScanMsg) -> LaserScan:
    """The scan from the robot's pose: beam i at ``angle_min + i * increment`` from the
    heading; beams that hit nothing keep their ``inf`` range."""
    ranges = msg.ranges_m.to_array().astype(np.float64).ravel()
    end = msg.angle_min_rad + msg.angle_increment_rad * max(0, len(ranges) - 1)
    return LaserScan(
        timestamp=timestamp(msg.header.stamp_s),
        frame_id=FRAME_ID,
        pose=pose(msg.pose.x_m, msg.pose.y_m, msg.pose.yaw_rad, 0.05),
        start_angle=msg.angle_min_rad,
        end_angle=end,
        ranges=ranges.tolist(),
    )


def camera_image(frame: CameraFrame) -> CompressedImage:
    """The frame's encoded RGB image, stamped with the frame's stamp (the VLM's boxes
    carry the same stamp, so Foxglove draws them on this image)."""
    return CompressedImage(
        timestamp=timestamp(frame.header.stamp_s),
        frame_id=CAMERA_FRAME_ID,
        data=frame.rgb,
        format=frame.rgb_encoding,
    )


def box_annotations(
    frame_stamp_s: float, room_type: str, boxes: Sequence[Detection2D]
) -> ImageAnnotations:
    """Each box as a closed outline in its category's colour with ``label confidence``;
    the room type the VLM gave at the top-left corner."""
    stamp = timestamp(frame_stamp_s)
    outlines = []
    texts = [
        TextAnnotation(
            timestamp=stamp,
            position=Point2(x=4.0, y=4.0),
            text=f"room: {room_type}",
            font_size=14.0,
            text_color=rgba(1.0, 1.0, 1.0),
            background_color=rgba(0.0, 0.0, 0.0, 0.6),
        )
    ]
    for d in boxes:
        colour = name_colour(d.label)
        outlines.append(
            PointsAnnotation(
                timestamp=stamp,
                type=PointsAnnotationType.LineLoop,
                points=[
                    Point2(x=d.x0_px, y=d.y0_px),
                    Point2(x=d.x1_px, y=d.y0_px),
                    Point2(x=d.x1_px, y=d.y1_px),
                    Point2(x=d.x0_px, y=d.y1_px),
                ],
                outline_color=colour,
                thickness=2.0,
            )
        )
        texts.append(
            TextAnnotation(
                timestamp=stamp,
                position=Point2(x=d.x0_px, y=max(0.0, d.y0_px - 14.0)),
                text=f"{d.label} {d.confidence:.2f}",
                font_size=12.0,
                text_color=rgba(0.0, 0.0, 0.0),
                background_color=colour,
            )
        )
    return ImageAnnotations(timestamp=stamp, points=outlines, texts=texts)

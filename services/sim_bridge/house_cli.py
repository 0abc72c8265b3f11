"""``coexplore house show [--house H] [--seed N] --png P``: draw a house from above.
``coexplore house frame [--house H] [--seed N] [--look-at CATEGORY | --pose X,Y,YAW] --png P``:
render what the robot's camera sees.

Rooms are filled by type, walls dark, doors green (light green: open passages, dotted:
the closed front door), objects as their footprints coloured by category (the colours of
the camera) with labels, and the start pose as a red arrow.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from common.world.house import House
from common.world.load import load_house
from services.sim_bridge.camera import category_rgb

#: Room fill colours for the top view (lighter than the camera's floors).
ROOM_FILL: dict[str, str] = {
    "living room": "#f6d7a7",
    "kitchen": "#c9e4c5",
    "bedroom": "#c6d8f0",
    "bathroom": "#b8ecec",
    "hallway": "#e6e0d4",
    "laundry": "#e8d2ee",
    "office": "#f0e6a8",
    "dining room": "#f3c1b4",
}


def draw_walls(ax: Any, house: House) -> None:
    """The house's structural walls on a matplotlib axis, in map coordinates [m]."""
    x0, x1, y0, y1 = house.extent_m
    walls = house.walls.astype(float)
    ax.imshow(
        walls,
        origin="lower",
        extent=(x0, x1, y0, y1),
        cmap="Greys",
        vmin=0.0,
        vmax=1.2,
        alpha=walls,
        interpolation="nearest",
        zorder=2,
    )


def draw_house(
    house: House, png: str | Path, *, title: str | None = None, labels: str = "floor"
) -> None:
    """Write a top view of ``house`` to ``png``; ``labels`` is ``"floor"`` (objects on the
    floor), ``"all"`` or ``"none"``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import FancyArrow
    from matplotlib.patches import Polygon as MplPolygon

    x0, x1, y0, y1 = house.extent_m
    width_in = min(16.0, max(6.0, (x1 - x0) * 0.75))
    height_in = width_in * (y1 - y0) / max(x1 - x0, 1e-6)
    fig, ax = plt.subplots(figsize=(width_in, height_in + 0.6), dpi=110)
    for room in house.rooms:
        fill = ROOM_FILL.get(room.room_type, "#dddddd")
        ax.add_patch(MplPolygon(room.polygon, closed=True, facecolor=fill, edgecolor="none"))
        cx, cy = room.centroid
        ax.text(
            cx,
            cy,
            f"{room.room_type}\n#{room.room_id}",
            ha="center",
            va="center",
            fontsize=9,
            color="#555555",
            alpha=0.8,
            style="italic",
            zorder=5,
        )
    draw_walls(ax, house)
    for door in house.doors:
        colour = "#1b9e3a" if door.kind == "door" else "#7fc97f"
        style = "-" if door.room_b >= 0 else ":"
        ax.plot(
            [door.a[0], door.b[0]],
            [door.a[1], door.b[1]],
            style,
            color=colour,
            lw=3,
            solid_capstyle="butt",
            zorder=3,
        )
    for obj in sorted(house.objects, key=lambda o: o.base_m):
        r, g, b = category_rgb(obj.category)
        on_floor = obj.base_m < 0.3
        ax.add_patch(
            MplPolygon(
                obj.footprint,
                closed=True,
                facecolor=(r / 255, g / 255, b / 255, 0.85 if on_floor else 0.5),
                edgecolor="black",
                lw=0.6 if obj.blocks else 0.3,
                ls="-" if obj.blocks else "--",
                zorder=4,
            )
        )
        if labels == "all" or (labels == "floor" and on_floor):
            ax.text(
                obj.x_m,
                obj.y_m,
                obj.category,
                ha="center",
                va="center",
                fontsize=6.5,
                bbox={"boxstyle": "round,pad=0.15", "fc": "white", "ec": "none", "alpha": 0.7},
                zorder=6,
            )
    s = house.start
    ax.add_patch(
        FancyArrow(
            s.x_m,
            s.y_m,
            0.5 * math.cos(s.yaw_rad),
            0.5 * math.sin(s.yaw_rad),
            width=0.08,
            head_width=0.3,
            head_length=0.2,
            color="#d62728",
            zorder=7,
        )
    )
    ax.plot([s.x_m], [s.y_m], "o", color="#d62728", ms=6, zorder=7)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    n_obj = len(house.objects)
    ax.set_title(
        title
        or f"{house.name}: {len(house.rooms)} rooms, {house.floor_area_m2:.0f} m², {n_obj} objects",
        fontsize=11,
    )
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)


def look_at_pose(
    house: House, category: str, distance_m: float = 2.6
) -> tuple[float, float, float]:
    """A free pose ``distance_m`` from an instance of ``category``, facing it, from which
    it is fully visible and the most other objects are in view."""
    import numpy as np

    from common.world.params import CameraParams
    from common.world.reachability import robot_free_mask
    from services.sim_bridge.camera import Camera

    targets = house.objects_of(category)
    if not targets:
        raise ValueError(f"no {category!r} in {house.name}")
    cam = Camera(house, CameraParams(draw_labels=False))
    free = robot_free_mask(house, 0.3)
    best: tuple[int, tuple[float, float, float]] | None = None
    for target in targets:
        for angle in np.linspace(-math.pi, math.pi, 72, endpoint=False):
            x = target.x_m + distance_m * math.cos(angle)
            y = target.y_m + distance_m * math.sin(angle)
            row, col = house.cell_of(x, y)
            if not (house.in_grid(row, col) and free[row, col]):
                continue
            yaw = math.atan2(target.y_m - y, target.x_m - x)
            truth = cam.render(x, y, yaw).truth
            seen = [i for i in truth.instances if i.instance_id == target.instance_id]
            if seen and seen[0].visible_fraction > 0.9:
                score = len(truth.instances)
                if best is None or score > best[0]:
                    best = (score, (x, y, yaw))
    if best is None:
        raise ValueError(f"no clear view of a {category!r} in {house.name}")
    return best[1]


def save_frame(house: House, pose: tuple[float, float, float], png: str | Path) -> int:
    """Render the camera at ``pose`` (x m, y m, yaw rad) to ``png``; the number of
    visible instances."""
    from common.world.params import CameraParams
    from services.sim_bridge.camera import Camera

    cam = Camera(house, CameraParams())
    frame = cam.render(*pose)
    Path(png).write_bytes(cam.encode(frame))
    return len(frame.truth.instances)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="coexplore house", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    show = sub.add_parser("show", help="draw a house to PNG")
    show.add_argument(
        "--house", default="generated", help="'two_room', 'generated' or a ProcTHOR house JSON path"
    )
    show.add_argument("--seed", type=int, default=0, help="seed of the generated house")
    show.add_argument("--png", required=True, help="output PNG path")
    show.add_argument("--labels", choices=("floor", "all", "none"), default="floor")
    frame = sub.add_parser("frame", help="render a camera frame to PNG")
    frame.add_argument("--house", default="generated")
    frame.add_argument("--seed", type=int, default=0)
    frame.add_argument("--png", required=True)
    where = frame.add_mutually_exclusive_group()
    where.add_argument("--look-at", metavar="CATEGORY", help="face an object of this category")
    where.add_argument("--pose", metavar="X,Y,YAW", help="camera pose (m, m, rad)")
    args = parser.parse_args(argv)
    try:
        house = load_house(args.house, args.seed)
    except (OSError, ValueError, KeyError) as exc:
        print(f"coexplore house: cannot load {args.house!r}: {exc}", file=sys.stderr)
        return 1
    if args.command == "frame":
        try:
            if args.look_at:
                pose = look_at_pose(house, args.look_at)
            elif args.pose:
                x, y, yaw = (float(v) for v in args.pose.split(","))
                pose = (x, y, yaw)
            else:
                pose = (house.start.x_m, house.start.y_m, house.start.yaw_rad)
        except ValueError as exc:
            print(f"coexplore house frame: {exc}", file=sys.stderr)
            return 1
        n = save_frame(house, pose, args.png)
        print(
            f"{args.png}: {house.name} from x={pose[0]:.2f} y={pose[1]:.2f} "
            f"yaw={pose[2]:.2f}, {n} instances in view"
        )
        return 0
    draw_house(house, args.png, labels=args.labels)
    print(
        f"{args.png}: {house.name}, {len(house.rooms)} rooms, {house.floor_area_m2:.1f} m², "
        f"{len(house.objects)} objects"
    )
    return 0

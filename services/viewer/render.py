"""``coexplore render RUN.mcap --png OUT.png``: a picture of a recording's Foxglove view,
drawn from the Foxglove channels alone (decoded against their schemas, as Foxglove
decodes them), laid out like ``deploy/foxglove_layout.json``: the map panel (occupancy
grid, inflated band, frontiers, true objects in green, object prototypes in their
category's colour, the trajectory, the current path and plan) beside the camera panel
(the frame with the most VLM boxes, with them drawn on it) and the mission state.
"""

from __future__ import annotations

import argparse
import io
import sys
import textwrap
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from services.viewer import topics
from services.viewer.readback import read_view


@dataclass
class ViewState:
    """The newest message of every channel up to a time, and the camera frame with the
    most VLM boxes (the newest of those)."""

    latest: dict[str, Any] = field(default_factory=dict)
    image: Any = None
    annotations: Any = None
    messages: int = 0


def _stamp(ts: Any) -> tuple[int, int]:
    return (int(ts.seconds), int(ts.nanos))


def collect(path: str | Path, until_ns: int | None = None) -> ViewState:
    """The view of ``path`` at log time ``until_ns`` (the end when None)."""
    state = ViewState()
    images: dict[tuple[int, int], Any] = {}
    for m in read_view(path):
        if until_ns is not None and m.log_time_ns > until_ns:
            break
        state.messages += 1
        if m.topic == topics.IMAGE.name:
            images[_stamp(m.message.timestamp)] = m.message
            continue
        if m.topic == topics.DETECTIONS.name and m.message.points:
            frame = images.get(_stamp(m.message.points[0].timestamp))
            shown = len(state.annotations.points) if state.annotations is not None else 0
            if frame is not None and len(m.message.points) >= shown:
                state.image, state.annotations = frame, m.message
            continue
        state.latest[m.topic] = m.message
    return state


def grid_cells(grid: Any) -> tuple[npt.NDArray[np.int8], tuple[float, float, float, float]]:
    """The int8 ``occupancy`` field of a ``foxglove.Grid`` and its extent (x0, x1, y0, y1)
    [m]."""
    cols = int(grid.column_count)
    (offset,) = [f.offset for f in grid.fields if f.name == "occupancy"]
    raw = np.frombuffer(grid.data, dtype=np.int8).reshape(-1, int(grid.row_stride))
    cells = raw[:, offset :: int(grid.cell_stride)][:, :cols]
    x0, y0 = grid.pose.position.x, grid.pose.position.y
    res = grid.cell_size.x
    return cells, (x0, x0 + cols * res, y0, y0 + cells.shape[0] * res)


def _colour(c: Any) -> tuple[float, float, float, float]:
    return (c.r, c.g, c.b, c.a)


def draw(state: ViewState, png: str | Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Circle
    from PIL import Image

    fig = plt.figure(figsize=(13, 6.2), dpi=110, facecolor="#1b1d23")
    ax = fig.add_axes((0.01, 0.03, 0.55, 0.9))
    cam = fig.add_axes((0.58, 0.36, 0.41, 0.57))
    text = fig.add_axes((0.58, 0.03, 0.41, 0.3))
    for a in (ax, cam, text):
        a.set_facecolor("#1b1d23")
        a.set_xticks([])
        a.set_yticks([])
        for spine in a.spines.values():
            spine.set_color("#444")
    latest = state.latest
    grid = latest.get(topics.GRID.name)
    if grid is not None:
        cells, extent = grid_cells(grid)
        shade = np.full(cells.shape, 0.22)
        shade[cells == 0] = 0.85
        shade[cells == 100] = 0.02
        ax.imshow(shade, cmap="gray", vmin=0, vmax=1, origin="lower", extent=extent)
        band = latest.get(topics.INFLATED.name)
        if band is not None:
            mask = np.frombuffer(band.data, dtype=np.uint8).reshape(cells.shape)
            overlay = np.zeros((*cells.shape, 4))
            overlay[mask == 1] = (0.95, 0.3, 0.9, 0.22)
            ax.imshow(overlay, origin="lower", extent=extent)
        rows, cols = np.nonzero(cells != -1)
        if rows.size:
            res, margin = grid.cell_size.x, 0.5
            ax.set_xlim(
                extent[0] + cols.min() * res - margin, extent[0] + (cols.max() + 1) * res + margin
            )
            ax.set_ylim(
                extent[2] + rows.min() * res - margin, extent[2] + (rows.max() + 1) * res + margin
            )
    mission = latest.get(topics.MISSION.name)
    # Labels only for the mission's categories: a house has dozens of objects.
    focus = {a["object"] for a in mission["atoms"].values()} if mission is not None else set()
    for entity in getattr(latest.get(topics.TRUTH.name), "entities", []):
        pts = [(p.x, p.y) for p in entity.lines[0].points]
        xs, ys = zip(*(pts + pts[:1]), strict=True)
        ax.plot(xs, ys, color="#3ee65a", lw=1.2)
        name = entity.texts[0].text.removeprefix("true ")
        if name in focus:
            ax.annotate(
                entity.texts[0].text,
                (min(xs), min(ys)),
                xytext=(0, -10),
                textcoords="offset points",
                color="#3ee65a",
                fontsize=8,
            )
    for entity in getattr(latest.get(topics.FRONTIERS.name), "entities", []):
        s = entity.spheres[0].pose.position
        ax.plot(s.x, s.y, "o", color="#19d9f2", ms=5)
    for entity in getattr(latest.get(topics.FORBIDDEN.name), "entities", []):
        c = entity.cylinders[0]
        ax.add_patch(
            Circle(
                (c.pose.position.x, c.pose.position.y), c.size.x / 2, color=(0.95, 0.1, 0.1, 0.3)
            )
        )
    for entity in getattr(latest.get(topics.OBJECTS.name), "entities", []):
        cube = entity.cubes[0]
        p = cube.pose.position
        ax.plot(p.x, p.y, "s", ms=7, color=_colour(cube.color), mec="white", mew=0.5)
        if entity.texts[0].text.split(" #")[0] in focus:
            ax.annotate(
                entity.texts[0].text,
                (p.x, p.y),
                xytext=(6, 5),
                textcoords="offset points",
                color="white",
                fontsize=8,
            )
    trajectory = latest.get(topics.TRAJECTORY.name)
    if trajectory is not None and trajectory.poses:
        tx = [q.position.x for q in trajectory.poses]
        ty = [q.position.y for q in trajectory.poses]
        ax.plot(tx, ty, color="#ffb000", lw=1.6)
    path = latest.get(topics.PATH.name)
    if path is not None and path.poses:
        ax.plot(
            [q.position.x for q in path.poses],
            [q.position.y for q in path.poses],
            "--",
            color="#ffffff",
            lw=1.0,
        )
    for entity in getattr(latest.get(topics.PLAN.name), "entities", []):
        if entity.spheres:
            s = entity.spheres[0]
            ax.plot(
                s.pose.position.x,
                s.pose.position.y,
                "o",
                ms=3 + 14 * s.size.x,
                color=_colour(s.color),
            )
    pose = latest.get(topics.POSE.name)
    if pose is not None:
        p, q = pose.pose.position, pose.pose.orientation
        yaw = 2 * np.arctan2(q.z, q.w)
        ax.arrow(p.x, p.y, 0.45 * np.cos(yaw), 0.45 * np.sin(yaw), width=0.07, color="#ff4040")
    ax.set_aspect("equal")
    ax.set_title(
        "3D panel, top view: /map/grid, /truth/objects, /scene/objects, /robot/trajectory",
        color="#ddd",
        fontsize=8,
    )
    if state.image is not None:
        picture = np.asarray(Image.open(io.BytesIO(bytes(state.image.data))).convert("RGB"))
        cam.imshow(picture)
        for outline in state.annotations.points:
            pts = [(p.x, p.y) for p in outline.points]
            xs, ys = zip(*(pts + pts[:1]), strict=True)
            cam.plot(xs, ys, color=_colour(outline.outline_color), lw=1.5)
        for t in state.annotations.texts:
            cam.text(
                t.position.x,
                t.position.y,
                t.text,
                fontsize=7,
                va="top",
                color="black",
                bbox={"facecolor": _colour(t.background_color), "pad": 1, "lw": 0},
            )
        cam.set_xlim(0, picture.shape[1])
        cam.set_ylim(picture.shape[0], 0)
    cam.set_title("Image panel: /camera/image + /camera/detections", color="#ddd", fontsize=8)
    lines = ["/mission/state"]
    if mission is not None:
        lines += [
            f"{mission['mission_name']}:  {mission['formula']}",
            f"q{mission['dfa_state']} of {mission['n_states']} (accepting {mission['accepting']})"
            f"   status {mission['status'].upper()}",
            f"true: {', '.join(mission['true_atoms']) or '-'}",
            "dwell: " + ", ".join(f"{k} {v:.1f} s" for k, v in mission["dwell_progress_s"].items()),
        ]
        credits = mission.get("credits") or []
        if credits:
            lines.append(
                "near: "
                + ", ".join(
                    f"{c['atom']} #{c['object_id']} b={c['belief']:.2f}"
                    + ("" if c["credited"] else " (doubted)")
                    for c in credits
                )
            )
    log = latest.get(topics.MISSION_LOG.name)
    if log is not None:
        lines += ["", *textwrap.wrap("/mission/log (last): " + log.message, 72)]
    text.text(
        0.02,
        0.95,
        "\n".join(lines),
        color="#ddd",
        fontsize=8,
        va="top",
        family="monospace",
        wrap=True,
        transform=text.transAxes,
    )
    fig.savefig(png, facecolor=fig.get_facecolor())
    plt.close(fig)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="coexplore render",
        description="draw a recording's Foxglove view (coexplore record) to a PNG",
    )
    parser.add_argument("recording", help="an .mcap file written by coexplore record")
    parser.add_argument("--png", required=True, help="output PNG")
    parser.add_argument(
        "--at", type=float, default=None, help="seconds from the start (default: the end)"
    )
    args = parser.parse_args(argv)
    try:
        until = None
        if args.at is not None:
            first = next(iter(read_view(args.recording)), None)
            until = None if first is None else first.log_time_ns + round(args.at * 1e9)
        state = collect(args.recording, until)
    except (OSError, ValueError) as exc:
        print(f"coexplore render: {exc}", file=sys.stderr)
        return 1
    if state.messages == 0:
        print(f"coexplore render: {args.recording} has no Foxglove channels", file=sys.stderr)
        return 1
    draw(state, args.png)
    print(f"{args.png}: {state.messages} messages drawn from {args.recording}")
    return 0

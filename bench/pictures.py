"""A picture of one benchmark episode (``coexplore bench table1 --pictures``).

Top: the true house (walls, object footprints, the mission's objects labelled, the ranges
of the objects a negated atom names in red), the robot's true trajectory coloured by
time, the waypoints it chose by kind, its estimated objects (crosses) and rooms at the
end. Bottom: the DFA state over time and the robot's verdict. The title gives the
episode, the robot's outcome, the ground truth and why the run ended.
"""

from __future__ import annotations

import math
import textwrap
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from common import keys
from common.msgs import EpisodeSummary, MissionState, Plan, PoseStamped, SceneGraph
from common.world.house import House

ROBOT = "robot1"
RECORDED_TOPICS: tuple[str, ...] = (
    keys.pose(ROBOT),
    keys.plan(ROBOT),
    keys.mission_state(ROBOT),
    keys.scene_graph(ROBOT),
)
KIND_STYLE = {
    "frontier": ("#1f77b4", "^"),
    "semantic_object": ("#9467bd", "D"),
    "semantic_room": ("#e377c2", "s"),
    "mission": ("#2ca02c", "*"),
    "look": ("#bcbd22", "o"),
}


def draw_episode(
    spec: Any, summary: EpisodeSummary, recorded: Mapping[str, Sequence[Any]], png: str
) -> None:
    """Write the picture of an episode (``spec``: a :class:`bench.benchmark.EpisodeSpec`)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle
    from matplotlib.patches import Polygon as MplPolygon

    from bench.benchmark import load_spec_house
    from services.sim_bridge.house_cli import draw_walls

    house_spec = spec.house
    for k, v in spec.env:
        if k == "COEXPLORE_WORLD__HOUSE_SEED":
            house_spec = f"generated:{v}"
    house: House = load_spec_house(house_spec)[0]
    poses = [m for m in recorded.get(keys.pose(ROBOT), []) if isinstance(m, PoseStamped)]
    plans = [m for m in recorded.get(keys.plan(ROBOT), []) if isinstance(m, Plan)]
    states = [m for m in recorded.get(keys.mission_state(ROBOT), []) if isinstance(m, MissionState)]
    graphs = [m for m in recorded.get(keys.scene_graph(ROBOT), []) if isinstance(m, SceneGraph)]
    cats = dict(spec.placeholders)
    mission_cats = set(cats.values())

    x0, x1, y0, y1 = house.extent_m
    width_in = min(14.0, max(7.0, (x1 - x0) * 0.7))
    map_h = width_in * (y1 - y0) / max(x1 - x0, 1e-6)
    fig, (ax, axq) = plt.subplots(
        2,
        1,
        figsize=(width_in, map_h + 3.2),
        dpi=90,
        gridspec_kw={"height_ratios": [max(map_h, 1.0), 1.6]},
    )
    draw_walls(ax, house)
    negated = _negated_categories(spec)
    for obj in house.objects:
        named = obj.category in mission_cats
        ax.add_patch(
            MplPolygon(
                obj.footprint,
                closed=True,
                facecolor="#ff7f0e" if named else "#cccccc",
                edgecolor="black",
                lw=0.8 if named else 0.3,
                alpha=0.8 if named else 0.5,
                zorder=3,
            )
        )
        if named:
            ax.text(obj.x_m, obj.y_m, obj.category, fontsize=7, ha="center", zorder=8)
        if obj.category in negated:
            ring = np.asarray(obj.footprint)
            cx, cy = ring.mean(axis=0)
            radius = float(np.max(np.hypot(ring[:, 0] - cx, ring[:, 1] - cy))) + 0.75
            ax.add_patch(Circle((cx, cy), radius, fill=False, color="red", ls="--", lw=1, zorder=4))
    if poses:
        xy = np.array([[p.pose.x_m, p.pose.y_m] for p in poses])
        t = np.array([p.header.stamp_s for p in poses])
        segs = np.stack([xy[:-1], xy[1:]], axis=1)
        lc = LineCollection(list(segs), cmap="viridis", lw=2, zorder=6)
        lc.set_array(t[:-1])
        ax.add_collection(lc)
        fig.colorbar(lc, ax=ax, fraction=0.025, label="time [s]")
        ax.plot(*xy[0], "o", color="#d62728", ms=7, zorder=7)
    chosen: dict[tuple[str, float, float], None] = {}
    for plan in plans:
        if plan.waypoints:
            w = plan.waypoints[0]
            chosen[(w.kind, round(w.x_m, 1), round(w.y_m, 1))] = None
    for kind, (colour, marker) in KIND_STYLE.items():
        pts = [(x, y) for k, x, y in chosen if k == kind]
        if pts:
            arr = np.array(pts)
            ax.scatter(arr[:, 0], arr[:, 1], c=colour, marker=marker, s=40, label=kind, zorder=7)
    if graphs:
        g = graphs[-1]
        for o in g.objects:
            colour = "#2ca02c" if o.category in mission_cats else "#7f7f7f"
            if o.retired:
                colour = "#ff7f0e"  # doubted and retired by the existence belief
            ax.plot(o.x_m, o.y_m, "x", color=colour, ms=6 if o.category in mission_cats else 3)
            if o.category in mission_cats:
                belief = "" if o.existence >= 1.0 else f" b={o.existence:.2f}"
                gone = " retired" if o.retired else ""
                ax.text(
                    o.x_m,
                    o.y_m - 0.25,
                    f"{o.category}? n={o.times_seen}{belief}{gone}",
                    fontsize=6,
                    color=colour,
                )
        for room in g.rooms:
            ax.text(room.x_m, room.y_m, room.room_type, fontsize=7, color="#9467bd", style="italic")
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.legend(loc="upper right", fontsize=7)
    truth = {True: "GT satisfied", False: "GT not satisfied", None: "no GT"}[summary.gt_satisfied]
    title = (
        f"{spec.method} · {spec.family} · {spec.placeholder_text()} · {house.name}\n"
        f"robot: {summary.outcome.upper()}  ·  {truth}  ·  "
        f"causes: {', '.join(summary.causes) or '-'}"
        f"  ·  {summary.distance_m:.1f} m, {summary.sim_time_s:.0f} s"
    )
    ax.set_title(title, fontsize=9)
    if states:
        ts = [s.header.stamp_s for s in states]
        q = [s.dfa_state for s in states]
        axq.step(ts, q, where="post", color="black")
        axq.set_ylabel("DFA state q")
        axq.set_xlabel("time [s]")
        axq.set_yticks(sorted(set(q)))
    axq.set_title("\n".join(textwrap.wrap(summary.end_reason, 140)), fontsize=8)
    fig.tight_layout()
    fig.savefig(png)
    plt.close(fig)


def _negated_categories(spec: Any) -> set[str]:
    """Categories of atoms that only bind on entry (dwell 0: the constraints)."""
    from common.ltlf.mission_file import effective_atoms, load_mission

    mission = load_mission(spec.mission, dict(spec.placeholders))
    atoms = effective_atoms(mission, 5.0)
    return {a.object for a in atoms.values() if not a.dwell_s or math.isclose(a.dwell_s, 0.0)}

"""``coexplore bench perception [--quick] [--json FILE]``: scene-graph quality against truth.

In generated houses, the simulator's camera tours every room (at viewpoints on a grid of
free space in each room it turns a full circle, one frame per ``--step-deg``), the frames
go through the perception service (keyframes, the VLM client over HTTP, fusion, rooms)
and the VLM stub answers them with its error model. The resulting prototypes are matched
one-to-one to the true instances of the same category within ``--match-m`` (nearest
first), which gives:

- precision: matched prototypes / prototypes;
- recall: matched instances / instances seen by the camera (``recall_all``: / all);
- category recall: categories of the house with a prototype within 2.5 m of an instance;
- position error: mean (and median) distance of matched pairs (m);
- footprint overreach (beyond the paper, which keeps a point): how far the estimated
  footprint of a matched prototype reaches beyond the true footprint, the largest
  distance [m] from a vertex of the estimate to the true polygon (0 inside). The monitor
  credits a visit within r_visit of the estimate, so an overreach of d lets it credit a
  robot up to r_visit + d from the true object. Mean, 90th percentile and the share of
  matched prototypes over 0.25 m; and the footprint missed: the largest distance [m]
  from a true vertex to the estimate (what a forbidden disc leaves out);
- the same of the footprint grown behind its faces (``ObjectNode.behind_xy_m``, what the
  planner's forbidden discs cover): missed, the share missed by more than 0.25 m (the
  clearance kept beyond r_visit) and the overreach (space the discs close for nothing).

Houses: ``--houses N`` generated ones (seeds ``--seed``...), or with ``--houses-dir DIR``
the first N ProcTHOR house JSON files of that folder in name order from index ``--seed``.

Each house is run with the default error model and with an ideal VLM (every visible
instance, true names and boxes, no hallucinations), which isolates what projection and
fusion cost. Timing: wall time per keyframe, as a ratio to one HTTP round trip to the stub
measured in the same run.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import math
import statistics
import sys
import time
from collections import Counter
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import httpx
import numpy as np

from bench.progress import Progress
from common import keys
from common.bus.service import TickContext
from common.msgs import (
    CameraFrame,
    Header,
    Message,
    NDArray,
    ObjectNode,
    Pose2D,
    PoseStamped,
    SceneGraph,
)
from common.polygon import polygon_distances
from common.scene.params import VlmParams, VlmStubParams
from common.settings import Settings
from common.world.generator import generate_house
from common.world.house import House, WorldObject, point_in_polygon
from common.world.load import load_house
from common.world.reachability import robot_free_mask
from services.perception.node import PerceptionService
from services.perception.vlm_client import VlmClient
from services.sim_bridge.camera import Camera
from services.vlm_stub import server

ROBOT = "robot1"

IDEAL = VlmStubParams(
    port=0,
    p_detect_near=1.0,
    detect_scale_m=1e9,
    occlusion_exponent=0.0,
    false_positive_rate=0.0,
    synonym_rate=0.0,
    near_category_rate=0.0,
    box_jitter_frac=0.0,
    room_confusion_rate=0.0,
    true_conf_alpha=50.0,
    true_conf_beta=1.0,
    conf_distance_drop_per_m=0.0,
)


def tour(house: House, spacing_m: float, step_deg: float, radius_m: float = 0.2) -> list[Pose2D]:
    """Viewpoints room by room: free cells on a ``spacing_m`` grid inside each room (the
    room's most central free cell if none), a full turn at each."""
    free = robot_free_mask(house, radius_m)
    poses: list[Pose2D] = []
    steps = max(1, round(360.0 / step_deg))
    for room in house.rooms:
        xs = [p[0] for p in room.polygon]
        ys = [p[1] for p in room.polygon]
        points: list[tuple[float, float]] = []
        x = min(xs) + spacing_m / 2
        while x < max(xs):
            y = min(ys) + spacing_m / 2
            while y < max(ys):
                row, col = house.cell_of(x, y)
                if (
                    point_in_polygon(x, y, room.polygon)
                    and house.in_grid(row, col)
                    and free[row, col]
                ):
                    points.append((x, y))
                y += spacing_m
            x += spacing_m
        if not points:
            cx, cy = room.centroid
            cells = np.argwhere(free & (house.room_index == house.rooms.index(room)))
            if len(cells) == 0:
                continue
            centres = [house.cell_centre(int(r), int(c)) for r, c in cells]
            points.append(min(centres, key=lambda p: math.hypot(p[0] - cx, p[1] - cy)))
        for px, py in points:
            poses += [
                Pose2D(x_m=px, y_m=py, yaw_rad=math.radians(i * step_deg)) for i in range(steps)
            ]
    return poses


@dataclass(frozen=True)
class Quality:
    """Scene-graph quality of one run (see the module docstring)."""

    prototypes: int
    instances: int
    instances_seen: int
    matched: int
    precision: float
    #: precision over the prototypes seen at least twice (a downstream filter the paper
    #: does not use; single sightings are where hallucinations end up)
    precision_seen2: float
    prototypes_seen2: int
    recall: float
    recall_all: float
    category_recall: float
    mean_error_m: float
    median_error_m: float
    footprint_overreach_mean_m: float
    footprint_overreach_p90_m: float
    #: share of matched prototypes whose footprint reaches over 0.25 m beyond the truth
    footprint_overreach_over_25cm: float
    footprint_missed_mean_m: float
    #: The same of the footprint grown behind the faces seen (what forbidden discs cover):
    #: the footprint missed, the share missed by more than 0.25 m (the planner's clearance
    #: beyond r_visit) and the overreach (what the discs close for nothing).
    grown_missed_mean_m: float
    grown_missed_over_25cm: float
    grown_overreach_mean_m: float
    rooms: int
    true_rooms: int
    keyframes: int
    frames: int


def evaluate(
    house: House, graph: SceneGraph, seen: set[str], match_m: float, keyframes: int, frames: int
) -> Quality:
    """Match prototypes to true instances one-to-one, nearest pairs first."""
    pairs: list[tuple[float, int, int]] = []
    for i, proto in enumerate(graph.objects):
        for j, obj in enumerate(house.objects):
            if obj.category == proto.category:
                d = math.hypot(proto.x_m - obj.x_m, proto.y_m - obj.y_m)
                if d <= match_m:
                    pairs.append((d, i, j))
    used_p: set[int] = set()
    used_o: set[int] = set()
    errors: list[float] = []
    overreach: list[float] = []
    missed: list[float] = []
    grown_missed: list[float] = []
    grown_overreach: list[float] = []
    for d, i, j in sorted(pairs):
        if i not in used_p and j not in used_o:
            used_p.add(i)
            used_o.add(j)
            errors.append(d)
            over, miss = footprint_errors(graph.objects[i], house.objects[j])
            overreach.append(over)
            missed.append(miss)
            grown_over, grown_miss = footprint_errors(graph.objects[i], house.objects[j], True)
            grown_overreach.append(grown_over)
            grown_missed.append(grown_miss)
    seen_idx = {j for j, o in enumerate(house.objects) if o.instance_id in seen}
    categories = {o.category for o in house.objects}
    found = {
        o.category
        for o in house.objects
        if any(
            p.category == o.category and math.hypot(p.x_m - o.x_m, p.y_m - o.y_m) <= 2.5
            for p in graph.objects
        )
    }
    n_p = len(graph.objects)
    twice = {i for i, p in enumerate(graph.objects) if p.times_seen >= 2}
    return Quality(
        prototypes=n_p,
        instances=len(house.objects),
        instances_seen=len(seen_idx),
        matched=len(errors),
        precision=len(errors) / n_p if n_p else 0.0,
        precision_seen2=len(used_p & twice) / len(twice) if twice else 0.0,
        prototypes_seen2=len(twice),
        recall=len(used_o & seen_idx) / len(seen_idx) if seen_idx else 0.0,
        recall_all=len(used_o) / len(house.objects) if house.objects else 0.0,
        category_recall=len(found) / len(categories) if categories else 0.0,
        mean_error_m=statistics.fmean(errors) if errors else math.nan,
        median_error_m=statistics.median(errors) if errors else math.nan,
        footprint_overreach_mean_m=statistics.fmean(overreach) if overreach else math.nan,
        footprint_overreach_p90_m=float(np.percentile(overreach, 90)) if overreach else math.nan,
        footprint_overreach_over_25cm=(
            sum(o > 0.25 for o in overreach) / len(overreach) if overreach else math.nan
        ),
        footprint_missed_mean_m=statistics.fmean(missed) if missed else math.nan,
        grown_missed_mean_m=statistics.fmean(grown_missed) if grown_missed else math.nan,
        grown_missed_over_25cm=(
            sum(m > 0.25 for m in grown_missed) / len(grown_missed) if grown_missed else math.nan
        ),
        grown_overreach_mean_m=(statistics.fmean(grown_overreach) if grown_overreach else math.nan),
        rooms=len(graph.rooms),
        true_rooms=len(house.rooms),
        keyframes=keyframes,
        frames=frames,
    )


def footprint_errors(
    proto: ObjectNode, obj: WorldObject, grown: bool = False
) -> tuple[float, float]:
    """(overreach, missed) [m] of a prototype's footprint estimate against the true one
    (module docstring); a prototype without a footprint counts as its point. ``grown``:
    of the footprint grown behind the faces seen (``behind_xy_m``, which the planner's
    forbidden discs cover), when there is one."""
    estimate = list((grown and proto.behind_xy_m) or proto.footprint_xy_m) or [
        (proto.x_m, proto.y_m)
    ]
    over = max(obj.distance_to(x, y) for x, y in estimate)
    true_xy = np.asarray(obj.footprint, dtype=np.float64).reshape(-1, 2)
    if len(estimate) >= 3:
        miss = float(polygon_distances(true_xy, estimate).max())
    else:
        miss = float(np.hypot(*(true_xy - np.asarray(estimate[0])).T).max())
    return over, miss


async def run_house(
    house: House,
    stub_params: VlmStubParams,
    settings: Settings,
    poses: list[Pose2D],
    match_m: float,
) -> tuple[Quality, float, int]:
    """Perception + stub over one tour: (quality, wall seconds, keyframes)."""
    camera = Camera(house, settings.world.camera)
    stub = await server.start(stub_params)
    client = VlmClient(VlmParams(url=stub.url))
    categories = sorted({o.category for o in house.objects})[:3]
    service = PerceptionService(settings, categories, client)
    seen: set[str] = set()
    graph: SceneGraph | None = None
    start = time.perf_counter()
    try:
        for n, pose in enumerate(poses):
            tick = 3 * n
            frame = camera.render(pose.x_m, pose.y_m, pose.yaw_rad)
            seen |= {i.instance_id for i in frame.truth.instances if i.visible_fraction >= 0.1}
            header = Header(robot_id=ROBOT, stamp_s=tick * 0.1, seq=n, tick=tick)
            msg = CameraFrame(
                header=header,
                pose=pose,
                rgb=camera.encode(frame),
                depth_m=NDArray.from_array(frame.depth_m),
                intrinsics=camera.intrinsics,
                camera_height_m=settings.world.camera.height_m,
            )
            inbox: dict[str, list[Message]] = {
                keys.camera(ROBOT): [msg],
                keys.pose(ROBOT): [PoseStamped(header=header, pose=pose)],
            }
            ctx = TickContext(
                robot_id=ROBOT,
                tick=tick,
                stamp_s=tick * 0.1,
                dt_s=0.1,
                inbox=inbox,
                counters=Counter(),
                _next_seq={},
            )
            await service.on_tick(ctx)
            out = ctx.outbox[-1][1]
            assert isinstance(out, SceneGraph)
            graph = out
        elapsed = time.perf_counter() - start
    finally:
        await client.aclose()
        await stub.stop()
    assert graph is not None
    keyframes = service.counters["keyframes"]
    return evaluate(house, graph, seen, match_m, keyframes, len(poses)), elapsed, keyframes


async def reference_round_trip_s(n: int = 50) -> float:
    """Median wall time of one ``GET /v1/models`` to the stub (the timing reference)."""
    stub = await server.start(VlmStubParams(port=0))
    try:
        async with httpx.AsyncClient(base_url=stub.url) as http:
            await http.get("/models")
            times = []
            for _ in range(n):
                t0 = time.perf_counter()
                await http.get("/models")
                times.append(time.perf_counter() - t0)
    finally:
        await stub.stop()
    return statistics.median(times)


def _mean(rows: list[Quality], field: str) -> float:
    values = [getattr(r, field) for r in rows if not math.isnan(getattr(r, field))]
    return statistics.fmean(values) if values else math.nan


def house_names(args: argparse.Namespace) -> list[str]:
    """The houses of the run: ``generated:SEED`` or paths of ProcTHOR house JSON files."""
    if not args.houses_dir:
        return [f"generated:{seed}" for seed in range(args.seed, args.seed + args.houses)]
    files = sorted(Path(args.houses_dir).glob("*.json"))[args.seed : args.seed + args.houses]
    if not files:
        raise SystemExit(f"no house JSON in {args.houses_dir} from index {args.seed}")
    return [str(f) for f in files]


async def _main(args: argparse.Namespace) -> dict[str, Any]:
    settings = Settings()
    names = house_names(args)
    models = {"default": VlmStubParams(port=0, seed=args.seed)}
    if not args.quick:
        models["ideal"] = IDEAL
    reference_s = await reference_round_trip_s()
    results: dict[str, Any] = {"reference_round_trip_s": reference_s, "models": {}}
    bar = Progress("perception", total=len(models) * len(names), unit="houses")
    for name, stub_params in models.items():
        rows: list[Quality] = []
        per_kf: list[float] = []
        for spec in names:
            seed = spec.split(":", 1)[1] if spec.startswith("generated:") else Path(spec).stem
            bar.advance(0, detail=f"{name} house {seed}")
            house = generate_house(int(seed)) if spec.startswith("generated:") else load_house(spec)
            poses = tour(house, args.spacing_m, args.step_deg)
            quality, elapsed, keyframes = await run_house(
                house, stub_params, settings, poses, args.match_m
            )
            rows.append(quality)
            per_kf.append(elapsed / max(1, keyframes))
            bar.advance()
            print(
                f"{name:<8} house {seed}: {quality.prototypes:3d} prototypes, "
                f"{quality.instances_seen:3d}/{quality.instances:3d} instances seen, "
                f"P {quality.precision:.2f} (n>=2: {quality.precision_seen2:.2f}) "
                f"R {quality.recall:.2f} "
                f"(all {quality.recall_all:.2f}, categories {quality.category_recall:.2f}), "
                f"error {quality.mean_error_m:.2f} m, footprint overreach "
                f"{quality.footprint_overreach_mean_m:.2f} m (p90 "
                f"{quality.footprint_overreach_p90_m:.2f}, "
                f"{100 * quality.footprint_overreach_over_25cm:.0f} % > 0.25 m), "
                f"rooms {quality.rooms}/{quality.true_rooms}, "
                f"{keyframes}/{quality.frames} keyframes"
            )
        summary = {
            f: _mean(rows, f)
            for f in (
                "precision",
                "precision_seen2",
                "recall",
                "recall_all",
                "category_recall",
                "mean_error_m",
                "median_error_m",
                "footprint_overreach_mean_m",
                "footprint_overreach_p90_m",
                "footprint_overreach_over_25cm",
                "footprint_missed_mean_m",
                "grown_missed_mean_m",
                "grown_missed_over_25cm",
                "grown_overreach_mean_m",
            )
        }
        summary["keyframe_s"] = statistics.fmean(per_kf)
        summary["keyframe_per_round_trip"] = summary["keyframe_s"] / reference_s
        results["models"][name] = {"summary": summary, "houses": [asdict(r) for r in rows]}
        print(
            f"{name:<8} mean over {len(rows)} houses: P {summary['precision']:.3f} "
            f"(n>=2: {summary['precision_seen2']:.3f}) "
            f"R {summary['recall']:.3f} (all {summary['recall_all']:.3f}, categories "
            f"{summary['category_recall']:.3f}), position error {summary['mean_error_m']:.3f} m "
            f"(median {summary['median_error_m']:.3f}), footprint overreach "
            f"{summary['footprint_overreach_mean_m']:.3f} m (p90 "
            f"{summary['footprint_overreach_p90_m']:.3f}, "
            f"{100 * summary['footprint_overreach_over_25cm']:.1f} % > 0.25 m), missed "
            f"{summary['footprint_missed_mean_m']:.3f} m (grown "
            f"{summary['grown_missed_mean_m']:.3f} m, "
            f"{100 * summary['grown_missed_over_25cm']:.1f} % > 0.25 m, overreach "
            f"{summary['grown_overreach_mean_m']:.3f} m); {summary['keyframe_s'] * 1e3:.1f} ms "
            f"per keyframe = {summary['keyframe_per_round_trip']:.1f} stub round trips"
        )
    bar.close()
    results["config"] = {
        "houses": names,
        "spacing_m": args.spacing_m,
        "step_deg": args.step_deg,
        "match_m": args.match_m,
        "quick": args.quick,
    }
    return results


async def _episode(args: argparse.Namespace) -> dict[str, Any]:
    """Score the scene graph of a whole mission run across processes (over zenoh)."""
    import socket
    import subprocess

    from common import codec
    from common.bus.zenoh_bus import open_bus
    from common.settings import BusParams

    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        port = int(probe.getsockname()[1])
    proc = await asyncio.create_subprocess_exec(
        sys.executable,
        "-m",
        "services.launcher.cli",
        "up",
        "--house",
        "generated",
        "--seed",
        str(args.seed),
        "--port",
        str(port),
        "--vlm-port",
        str(port + 1),
        "--quiet",
        stdout=subprocess.PIPE,
    )
    bus = None
    for _ in range(100):
        try:
            bus = await open_bus(
                BusParams(connect=(f"tcp/127.0.0.1:{port}",), connect_timeout_s=1.0)
            )
            break
        except Exception:
            await asyncio.sleep(0.2)  # the router is starting
    if bus is None:
        raise RuntimeError("could not reach the run's router")
    sub = bus.subscribe(keys.scene_graph(Settings().robot_id))
    latest: list[SceneGraph] = []

    async def pump() -> None:
        async for sample in sub:
            latest[:] = [codec.decode(sample.payload, SceneGraph)]

    task = asyncio.create_task(pump())
    out, _ = await proc.communicate()
    task.cancel()
    await bus.close()
    summary = [ln for ln in out.decode().splitlines() if ln.startswith("  ")]
    print("\n".join(summary[:6]))
    if not latest:
        raise RuntimeError("no scene graph seen")
    house = load_house("generated", args.seed)
    quality = evaluate(
        house, latest[-1], {o.instance_id for o in house.objects}, args.match_m, 0, 0
    )
    print(
        f"episode over zenoh, house generated {args.seed}: {quality.prototypes} prototypes for "
        f"{quality.instances} instances, P {quality.precision:.3f} "
        f"(n>=2: {quality.precision_seen2:.3f}), R (all instances) {quality.recall_all:.3f}, "
        f"categories {quality.category_recall:.3f}, error {quality.mean_error_m:.3f} m "
        f"(median {quality.median_error_m:.3f})"
    )
    return {"episode": asdict(quality), "seed": args.seed, "summary": summary}


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="coexplore bench perception", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="one house, default model only")
    parser.add_argument("--json", help="write the figures to this file")
    parser.add_argument("--houses", type=int, default=None, help="generated houses (default 3)")
    parser.add_argument("--seed", type=int, default=0, help="first house seed (or file index)")
    parser.add_argument(
        "--houses-dir", help="a folder of ProcTHOR house JSON instead of generated houses"
    )
    parser.add_argument("--spacing-m", type=float, default=2.0, help="viewpoint grid spacing")
    parser.add_argument("--step-deg", type=float, default=15.0, help="turn between frames")
    parser.add_argument(
        "--match-m", type=float, default=1.0, help="prototype-instance match radius"
    )
    parser.add_argument(
        "--episode",
        action="store_true",
        help="instead of the camera tour: run `coexplore up` (every service over zenoh) in "
        "generated house --seed with the default mission and score its final scene graph",
    )
    args = parser.parse_args(argv)
    if args.houses is None:
        args.houses = 1 if args.quick else 3
    results = asyncio.run(_episode(args) if args.episode else _main(args))
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(results, handle, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

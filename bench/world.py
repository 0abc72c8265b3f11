"""``coexplore bench world [--quick] [--json FILE]``: speed of the simulated world.

Figures, each with a reference measured in the same run on the same houses and poses:

* lidar scans/s (220 beams, 110°, 4 m) against a per-beam Python ray march;
* camera frames/s at 320x240 (render, and render + PNG with the embedded truth) against
  a per-column Python ray march of the walls only;
* the 0.1 s base step (pure pursuit) and a whole simulator tick (step, scan, coverage);
* house generation ms (procedural, seeded) against loading the shared ProcTHOR house.

Targets: a scan < 1 ms, a 320x240 frame < 15 ms.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from collections.abc import Callable
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from bench.progress import Progress
from common.world.generator import generate_house
from common.world.house import House
from common.world.params import CameraParams, LidarParams, WorldParams
from common.world.procthor import load_procthor
from common.world.reachability import robot_free_mask
from services.sim_bridge.base import BaseGoal
from services.sim_bridge.camera import Camera
from services.sim_bridge.lidar import Lidar
from services.sim_bridge.simulator import Simulator

PROCTHOR_HOUSE = (
    Path(__file__).resolve().parents[1] / "tests/common/world/data/procthor_train_1.json"
)


def _poses(house: House, n: int, seed: int) -> list[tuple[float, float, float]]:
    free = robot_free_mask(house, 0.25)
    rows, cols = np.nonzero(free)
    rng = np.random.default_rng(seed)
    pick = rng.choice(rows.size, n, replace=rows.size < n)
    out = []
    for k in pick:
        x, y = house.cell_centre(int(rows[k]), int(cols[k]))
        out.append((x, y, float(rng.uniform(-math.pi, math.pi))))
    return out


def _time_per_call(fn: Callable[[], object], calls: int, blocks: int = 5) -> float:
    """Seconds per call: the best of ``blocks`` blocks of ``calls`` calls (after a
    warm-up). The best block is the estimate least disturbed by other load."""
    fn()
    best = math.inf
    for _ in range(blocks):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - t0) / calls)
    return best


def _cycling(items: list[Any]) -> Callable[[], Any]:
    """A function returning the items in turn, forever."""
    state = {"i": 0}

    def nxt() -> Any:
        item = items[state["i"] % len(items)]
        state["i"] += 1
        return item

    return nxt


def _naive_march(house: House, x: float, y: float, angle: float, range_max: float) -> float:
    """The reference: one ray stepped a quarter cell at a time in Python."""
    step = house.resolution_m / 4.0
    c, s = math.cos(angle), math.sin(angle)
    t = 0.0
    while t < range_max:
        row, col = house.cell_of(x + t * c, y + t * s)
        if not house.in_grid(row, col) or house.occupancy[row, col]:
            return t
        t += step
    return math.inf


def _scan(lidar: Lidar, pose: Callable[[], Any], rng: np.random.Generator) -> object:
    x, y, yaw = pose()
    return lidar.scan(x, y, yaw, rng)


def _render(cam: Camera, pose: Callable[[], Any]) -> object:
    return cam.render(*pose())


def _render_png(cam: Camera, pose: Callable[[], Any]) -> object:
    return cam.encode(cam.render(*pose()))


def _naive_rays(
    house: House, pose: Callable[[], Any], rel: npt.NDArray[np.float64], range_max: float
) -> object:
    x, y, yaw = pose()
    return [_naive_march(house, x, y, yaw + a, range_max) for a in rel]


def _tick(sim: Simulator, goal: BaseGoal) -> None:
    sim.step(0.1, goal)
    sim.scan()
    sim.observed_free_fraction()


def _circle_goal(house: House) -> BaseGoal:
    """A long path round a circle of 1 m in the most open spot, so the follower works
    all the time."""
    clearance = np.asarray(ndimage.distance_transform_edt(~house.occupancy)) * house.resolution_m
    row, col = np.unravel_index(int(np.argmax(clearance)), clearance.shape)
    cx, cy = house.cell_centre(int(row), int(col))
    radius = min(1.0, float(clearance[row, col]) - 0.4)
    a = np.linspace(0.0, 40.0 * math.pi, 2000)
    path = np.stack([cx + radius * np.cos(a), cy + radius * np.sin(a)], axis=1)
    return BaseGoal(path, goal_id=1)


def bench(quick: bool) -> dict[str, Any]:
    n_houses = 5 if quick else 20
    n_poses = 20 if quick else 100
    houses = [generate_house(seed) for seed in range(n_houses)]
    lidar_params = LidarParams()
    cam_params = CameraParams()

    scan_s, scan_ref_s, frame_s, frame_png_s, frame_ref_s = [], [], [], [], []
    rng = np.random.default_rng(0)
    fov = math.radians(lidar_params.fov_deg)
    beams = -fov / 2 + np.arange(lidar_params.beams) * fov / (lidar_params.beams - 1)
    measured = houses[: 3 if quick else 8]
    bar = Progress("world", total=len(measured), unit="houses")
    for i, house in enumerate(measured):
        bar.advance(detail=house.name)
        lidar = Lidar(house, lidar_params)
        cam = Camera(house, cam_params)
        pose = _cycling(_poses(house, n_poses, i))
        columns = -np.arctan(
            (np.arange(cam_params.width_px) + 0.5 - cam_params.width_px / 2) / cam.intrinsics.fx_px
        )
        scan_s.append(_time_per_call(partial(_scan, lidar, pose, rng), n_poses))
        frame_s.append(_time_per_call(partial(_render, cam, pose), n_poses // 4))
        frame_png_s.append(_time_per_call(partial(_render_png, cam, pose), n_poses // 4))
        scan_ref_s.append(_time_per_call(partial(_naive_rays, house, pose, beams, 4.0), 2, 2))
        frame_ref_s.append(_time_per_call(partial(_naive_rays, house, pose, columns, 30.0), 1, 2))

    bar.close()
    sim = Simulator(houses[0], WorldParams(), 0)
    goal = _circle_goal(houses[0])
    sim.base.x_m, sim.base.y_m = float(goal.path_xy_m[0, 0]), float(goal.path_xy_m[0, 1])
    step_s = _time_per_call(partial(sim.step, 0.1, goal), 20 if quick else 100)
    tick_s = _time_per_call(partial(_tick, sim, goal), 20 if quick else 100)

    gen_s = []
    for seed in range(100, 100 + (10 if quick else 50)):
        t0 = time.perf_counter()
        generate_house(seed)
        gen_s.append(time.perf_counter() - t0)
    procthor_s = (
        _time_per_call(lambda: load_procthor(PROCTHOR_HOUSE), 3 if quick else 10)
        if PROCTHOR_HOUSE.exists()
        else float("nan")
    )
    areas = [h.floor_area_m2 for h in houses]
    scan = statistics.median(scan_s)
    frame = statistics.median(frame_s)
    frame_png = statistics.median(frame_png_s)
    return {
        "quick": quick,
        "houses": n_houses,
        "area_m2_median": statistics.median(areas),
        "scan_ms": scan * 1e3,
        "scans_per_s": 1.0 / scan,
        "scan_reference_ms": statistics.median(scan_ref_s) * 1e3,
        "scan_speedup": statistics.median(scan_ref_s) / scan,
        "frame_ms": frame * 1e3,
        "frames_per_s": 1.0 / frame,
        "frame_png_ms": frame_png * 1e3,
        "frames_png_per_s": 1.0 / frame_png,
        "frame_reference_ms": statistics.median(frame_ref_s) * 1e3,
        "frame_speedup": statistics.median(frame_ref_s) / frame,
        "sim_step_ms": step_s * 1e3,
        "sim_tick_ms": tick_s * 1e3,
        "generate_ms_median": statistics.median(gen_s) * 1e3,
        "generate_ms_max": max(gen_s) * 1e3,
        "procthor_load_ms": procthor_s * 1e3,
        "generate_vs_procthor_load": statistics.median(gen_s) / procthor_s,
        "targets_met": scan < 1e-3 and frame_png < 15e-3,
    }


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="coexplore bench world", description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer houses and poses")
    parser.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    args = parser.parse_args(argv)
    r = bench(args.quick)
    lines = [
        f"houses: {r['houses']} generated (median {r['area_m2_median']:.0f} m²)",
        f"lidar scan      {r['scan_ms']:7.3f} ms  {r['scans_per_s']:8.0f} scans/s   "
        f"(per-beam Python march {r['scan_reference_ms']:.1f} ms: x{r['scan_speedup']:.0f})",
        f"camera render   {r['frame_ms']:7.2f} ms  {r['frames_per_s']:8.0f} frames/s  "
        f"(per-column Python march, walls only {r['frame_reference_ms']:.1f} ms: "
        f"x{r['frame_speedup']:.1f})",
        f"render + PNG    {r['frame_png_ms']:7.2f} ms  {r['frames_png_per_s']:8.0f} frames/s",
        f"base step 0.1 s {r['sim_step_ms']:7.3f} ms (pure pursuit, 20 ms sub-steps)",
        f"sim tick        {r['sim_tick_ms']:7.3f} ms (base step + scan + coverage)",
        f"generate house  {r['generate_ms_median']:7.1f} ms median, {r['generate_ms_max']:.1f} max "
        f"(ProcTHOR load {r['procthor_load_ms']:.1f} ms: x{r['generate_vs_procthor_load']:.1f})",
        f"targets (scan < 1 ms, frame + PNG < 15 ms): {'met' if r['targets_met'] else 'MISSED'}",
    ]
    print("\n".join(lines))
    if args.json:
        Path(args.json).write_text(json.dumps(r, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

"""``coexplore bench geometry [--quick] [--json FILE]``: the geometric layer against
references measured side by side on the same synthetic houses (paper §IV-A, §IV-C, §IV-D).

Figures, each with its reference:

* scan integration (scans/s of 220-beam 110° scans, 4 m) against a per-beam loop;
* frontier extraction (ms) against a plain scipy version (label + centre of mass, no
  splitting, no snapping);
* the planning-side distance step: navigable space, coarse graph, the robot row and the
  pairwise matrix for 60 waypoints (ms), against exact per-source scipy Dijkstra on the
  full-resolution grid, with the ratio, the distance errors, whether the greedy order of
  eq. 10 is unchanged, and the plain one-pass labelling of the waypoints alone on the
  0.1 m grid (no lattice, no corner seeds) for its error;
* peak memory (tracemalloc) of both; at 500x500 and 800x800 cells; and how the cost grows
  with the grid size and the number of waypoints.

Targets: distance step <= 25 ms at 500x500 and <= 60 ms at 800x800; >= 2000 scans/s.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import sys
import time
import tracemalloc
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TypeVar

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from bench.progress import Progress
from common.grid.frontiers import extract_frontiers
from common.grid.geodesic import components, exact_pairwise, grid_graph, voronoi_pairwise
from common.grid.geometric_map import GeometricMap, distance_step
from common.grid.inflation import navigable
from common.grid.occupancy import FREE, UNKNOWN, OccupancyGrid, cell_of
from common.grid.params import GridParams
from common.grid.synthetic import SyntheticHouse, explore, simulate_scan, synthetic_house
from common.msgs import GridInfo

T = TypeVar("T")
FloatArray = npt.NDArray[np.float64]
PARAMS = GridParams()
GAMMA_M = 4.0


@dataclass
class Case:
    """An explored house: the wire grid (exactly n x n cells), the robot and waypoints."""

    n: int
    seed: int
    house: SyntheticHouse
    cells: npt.NDArray[np.int8]
    info: GridInfo
    robot: tuple[float, float]
    waypoints: FloatArray
    values: FloatArray


def make_case(n: int, seed: int, k: int = 60) -> Case:
    house = synthetic_house(n, n, seed=seed)
    grid = explore(house, PARAMS, n_poses=max(30, n * n // 2500), seed=seed, fraction=0.65)
    r0, c0 = cell_of(grid.info, 1e-6, 1e-6)
    cells = np.array(grid.cells[r0 : r0 + n, c0 : c0 + n])
    info = GridInfo(
        resolution_m=PARAMS.resolution_m, origin_x_m=0.0, origin_y_m=0.0, rows=n, cols=n
    )
    gmap = GeometricMap(cells, info, PARAMS)
    rng = np.random.default_rng(seed)
    labels, _ = components(gmap.nav)
    biggest = int(np.argmax(np.bincount(labels.ravel())[1:])) + 1
    rr, cc = np.nonzero(labels == biggest)
    pick = rng.choice(rr.size, k + 1, replace=False)
    pts = np.stack([(cc[pick] + 0.5) * info.resolution_m, (rr[pick] + 0.5) * info.resolution_m], 1)
    robot = (float(pts[0, 0]), float(pts[0, 1]))
    frontiers = np.array([f.waypoint_xy_m for f in gmap.frontiers(robot)]).reshape(-1, 2)
    wps = np.vstack([frontiers, pts[1:]])[:k]
    values = np.where(np.arange(wps.shape[0]) < frontiers.shape[0], 0.1, 0.0)
    semantic = values == 0.0
    values[semantic] = rng.uniform(0.2, 1.0, int(semantic.sum()))
    return Case(n, seed, house, cells, info, robot, wps, values)


def timed(
    fn: Callable[[], T], repeat: int, clock: Callable[[], float] = time.perf_counter
) -> tuple[T, float]:
    """The result and the best time [ms] over ``repeat`` runs (wall clock by default;
    the machine is shared: the minimum is the least disturbed run)."""
    times = []
    result: T | None = None
    for _ in range(repeat):
        t0 = clock()
        result = fn()
        times.append((clock() - t0) * 1e3)
    assert result is not None
    return result, min(times)


def peak_kib(fn: Callable[[], object]) -> float:
    tracemalloc.start()
    tracemalloc.reset_peak()
    fn()
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return peak / 1024.0


# ---------------------------------------------------------------------- references


def reference_integrate(
    grid_lo: FloatArray,
    info: GridInfo,
    x: float,
    y: float,
    yaw: float,
    amin: float,
    inc: float,
    rmax: float,
    ranges: FloatArray,
) -> None:
    """One beam at a time: cells along the beam, then the end cell (the plain way)."""
    res = info.resolution_m
    p = PARAMS
    for i, r in enumerate(ranges):
        a = yaw + amin + i * inc
        hit = bool(np.isfinite(r) and r <= rmax)
        length = float(r) if hit else rmax
        t = np.arange(0.0, length, res)
        cols = np.floor((x + np.cos(a) * t - info.origin_x_m) / res).astype(int)
        rows = np.floor((y + np.sin(a) * t - info.origin_y_m) / res).astype(int)
        flat = np.unique(rows * info.cols + cols)
        grid_lo.reshape(-1)[flat] += p.log_odds_miss
        if hit:
            hc = math.floor((x + math.cos(a) * length - info.origin_x_m) / res)
            hr = math.floor((y + math.sin(a) * length - info.origin_y_m) / res)
            grid_lo[hr, hc] += p.log_odds_hit - p.log_odds_miss * (hr * info.cols + hc in flat)
    np.clip(grid_lo, p.log_odds_min, p.log_odds_max, out=grid_lo)


def reference_frontiers(cells: npt.NDArray[np.int8]) -> list[tuple[float, float]]:
    unknown = np.pad(cells == UNKNOWN, 1, constant_values=True)
    near = ndimage.binary_dilation(unknown, structure=np.ones((3, 3), bool))[1:-1, 1:-1]
    mask = (cells == FREE) & near
    labels, n = ndimage.label(mask, structure=np.ones((3, 3), bool))
    sizes = np.bincount(labels.ravel())
    keep = [i for i in range(1, n + 1) if sizes[i] >= PARAMS.frontier_min_cells]
    centres = ndimage.center_of_mass(mask, labels, keep)
    return [(float(c[1]), float(c[0])) for c in centres]


def exact_step(case: Case) -> FloatArray:
    """Exact full-resolution distances between robot + waypoints (one Dijkstra each)."""
    nav = navigable(case.cells, case.info.resolution_m, PARAMS.robot_radius_m)
    labels, _ = components(nav)
    graph = grid_graph(labels, case.info)
    pts = np.vstack([[case.robot], case.waypoints])
    return exact_pairwise(graph, graph.nodes_near(pts, 1.0))


def our_step(case: Case) -> tuple[FloatArray, FloatArray]:
    gmap = GeometricMap(case.cells, case.info, PARAMS)
    step = distance_step(gmap, case.robot, case.waypoints)
    return step.robot_row, step.pairwise


def greedy(row: FloatArray, pairwise: FloatArray, values: FloatArray) -> list[int]:
    """The greedy order of eq. 10 (unreachable waypoints are left out)."""
    left = set(np.flatnonzero(np.isfinite(row)).tolist())
    order: list[int] = []
    d = row
    while left:
        best = min(left, key=lambda w: (d[w] - GAMMA_M * values[w], w))
        order.append(best)
        left.remove(best)
        d = pairwise[best]
    return order


def errors(approx: FloatArray, exact: FloatArray) -> dict[str, float]:
    """Absolute errors over the reachable pairs; relative ones over those >= 1 m apart
    (on shorter ones the block size dominates any ratio)."""
    ok = np.isfinite(exact) & (exact > 0)
    if not np.any(ok):
        return {}
    diff = approx[ok] - exact[ok]
    far = exact[ok] >= 1.0
    rel = diff[far] / exact[ok][far] if np.any(far) else np.zeros(1)
    return {
        "abs_mean_m": float(np.mean(np.abs(diff))),
        "abs_max_m": float(np.max(np.abs(diff))),
        "rel_mean": float(np.mean(rel)),
        "rel_p95": float(np.percentile(np.abs(rel), 95)),
        "rel_max": float(np.max(np.abs(rel))),
        "reachability_agrees": bool(np.array_equal(np.isfinite(approx), np.isfinite(exact))),
    }


def pairwise_within_bound(approx: FloatArray, exact: FloatArray) -> float:
    """Share of the reachable pairs within the documented bound of
    common/grid/geodesic.py (s = pairwise_resolution_m)."""
    ok = np.isfinite(exact)
    s = PARAMS.pairwise_resolution_m
    d, e = approx[ok], exact[ok]
    inside = (d >= e - (2 * s + 0.03 * e)) & (d <= 1.25 * e + 2 * s)
    return float(np.mean(inside)) if inside.size else 1.0


# ---------------------------------------------------------------------- figures


def bench_scans(case: Case, n_scans: int) -> dict[str, Any]:
    rng = np.random.default_rng(case.seed)
    free = ndimage.distance_transform_edt(case.house.free) * PARAMS.resolution_m > 0.3
    rr, cc = np.nonzero(free)
    pick = rng.choice(rr.size, n_scans)
    scans = []
    for k in pick:
        x, y = (cc[k] + 0.5) * PARAMS.resolution_m, (rr[k] + 0.5) * PARAMS.resolution_m
        yaw = float(rng.uniform(-math.pi, math.pi))
        amin, inc, ranges = simulate_scan(case.house, x, y, yaw)
        scans.append((x, y, yaw, amin, inc, ranges))
    n = case.n * PARAMS.resolution_m
    grid = OccupancyGrid.sized(PARAMS, 0.0, 0.0, n, n)
    t0 = time.perf_counter()
    for x, y, yaw, amin, inc, ranges in scans:
        grid.integrate_ranges(x, y, yaw, amin, inc, 4.0, ranges)
    ours = len(scans) / (time.perf_counter() - t0)
    info = grid.info
    lo = np.zeros((info.rows, info.cols))
    few = scans[: max(20, len(scans) // 10)]
    t0 = time.perf_counter()
    for x, y, yaw, amin, inc, ranges in few:
        reference_integrate(lo, info, x, y, yaw, amin, inc, 4.0, ranges.astype(np.float64))
    ref = len(few) / (time.perf_counter() - t0)
    return {"scans_per_s": ours, "reference_scans_per_s": ref, "speedup": ours / ref}


def bench_frontiers(case: Case, repeat: int) -> dict[str, Any]:
    gmap = GeometricMap(case.cells, case.info, PARAMS)
    reach = gmap.reachable(case.robot)
    clusters, ours = timed(lambda: extract_frontiers(case.cells, case.info, PARAMS, reach), repeat)
    _, with_nav = timed(
        lambda: GeometricMap(case.cells, case.info, PARAMS).frontiers(case.robot), repeat
    )
    ref_out, ref = timed(lambda: reference_frontiers(case.cells), repeat)
    return {
        "ms": ours,
        "ms_with_navigable_space": with_nav,
        "reference_ms": ref,
        "ratio_to_reference": ours / ref,
        "pieces": len(clusters),
        "reference_clusters": len(ref_out),
    }


def bench_distances(case: Case, repeat: int, exact: FloatArray | None = None) -> dict[str, Any]:
    (row, pw), ours = timed(lambda: our_step(case), repeat)
    _, cpu = timed(lambda: our_step(case), repeat, time.process_time)
    ours_kib = peak_kib(lambda: our_step(case))
    out: dict[str, Any] = {
        "waypoints": int(case.waypoints.shape[0]),
        "ms": ours,
        "cpu_ms": cpu,
        "peak_kib": ours_kib,
    }
    if exact is None:
        return out
    t0 = time.perf_counter()
    exact_step(case)
    ref_ms = (time.perf_counter() - t0) * 1e3
    ref_kib = peak_kib(lambda: exact_step(case))
    gmap = GeometricMap(case.cells, case.info, PARAMS)
    coarse = gmap.coarse  # the plain one-pass labelling of the waypoints on the 0.1 m grid
    plain = voronoi_pairwise(
        coarse.graph, coarse.nodes_for(case.waypoints, 1.0), seed_spacing_m=0.0, corners=False
    )
    o_exact = greedy(exact[0, 1:], exact[1:, 1:], case.values)
    o_ours = greedy(row, pw, case.values)
    o_plain = greedy(row, plain, case.values)

    def prefix(a: list[int], b: list[int]) -> int:
        return next(
            (i for i, (x, y) in enumerate(zip(a, b, strict=False)) if x != y), min(len(a), len(b))
        )

    out.update(
        {
            "exact_ms": ref_ms,
            "speedup": ref_ms / ours,
            "exact_peak_kib": ref_kib,
            "robot_row_error": errors(row, exact[0, 1:]),
            "pairwise_error": errors(pw, exact[1:, 1:]),
            "pairwise_within_bound": pairwise_within_bound(pw, exact[1:, 1:]),
            "plain_labelling_pairwise_error": errors(plain, exact[1:, 1:]),
            "greedy_first_same": o_exact[:1] == o_ours[:1],
            "greedy_order_same": o_exact == o_ours,
            "greedy_common_prefix": prefix(o_exact, o_ours),
            "plain_labelling_greedy_common_prefix": prefix(o_exact, o_plain),
        }
    )
    return out


def run(quick: bool) -> dict[str, Any]:
    houses = 1 if quick else 3
    repeat = 3 if quick else 7
    results: dict[str, Any] = {
        "quick": quick,
        "sizes": {},
        "growth_size": {},
        "growth_waypoints": {},
    }
    sizes = (300, 500, 800) if quick else (300, 500, 800, 1000)
    bar = Progress("geometry", total=2 * houses + len(sizes) + 4, unit="cases")
    for n in (500, 800):
        per_house = []
        for seed in range(houses):
            bar.advance(detail=f"{n}x{n} house {seed}")
            case = make_case(n, seed)
            exact = exact_step(case)
            per_house.append(
                {
                    "seed": seed,
                    "scans": bench_scans(case, 200 if quick else 1000),
                    "frontiers": bench_frontiers(case, repeat),
                    "distances": bench_distances(case, repeat, exact),
                }
            )
        results["sizes"][str(n)] = per_house
    for n in sizes:
        bar.advance(detail=f"growth {n}x{n}")
        case = make_case(n, 11)
        results["growth_size"][str(n)] = bench_distances(case, repeat)
    for k in (15, 30, 60, 120):
        bar.advance(detail=f"growth {k} waypoints")
        case = make_case(500, 12, k=k)
        results["growth_waypoints"][str(k)] = bench_distances(case, repeat)
    bar.close()
    return results


def _median(items: list[dict[str, Any]], *path: str) -> float:
    vals = []
    for item in items:
        v: Any = item
        for p in path:
            v = v[p]
        vals.append(float(v))
    return statistics.median(vals)


def report(results: dict[str, Any]) -> str:
    lines = [
        "geometry benchmark (best of N runs, medians over houses; references measured in the"
        " same run)",
        "",
    ]
    for n, items in results["sizes"].items():
        lines.append(f"{n}x{n} cells ({len(items)} houses)")
        lines.append(
            f"  scan integration    {_median(items, 'scans', 'scans_per_s'):8.0f} scans/s"
            f"   per-beam loop {_median(items, 'scans', 'reference_scans_per_s'):7.0f} scans/s"
            f"   x{_median(items, 'scans', 'speedup'):.1f}"
        )
        lines.append(
            f"  frontiers           {_median(items, 'frontiers', 'ms'):8.1f} ms"
            f"      plain scipy   {_median(items, 'frontiers', 'reference_ms'):7.1f} ms"
            f"   (+navigable space {_median(items, 'frontiers', 'ms_with_navigable_space'):.1f} ms)"
        )
        lines.append(
            f"  distance step (60)  {_median(items, 'distances', 'ms'):8.1f} ms"
            f"      exact Dijkstra {_median(items, 'distances', 'exact_ms'):7.0f} ms"
            f"   x{_median(items, 'distances', 'speedup'):.0f}"
            f"   (CPU {_median(items, 'distances', 'cpu_ms'):.1f} ms)"
        )
        lines.append(
            f"  peak memory         {_median(items, 'distances', 'peak_kib') / 1024:8.1f} MiB"
            f"     exact          {_median(items, 'distances', 'exact_peak_kib') / 1024:7.1f} MiB"
        )
        lines.append(
            "  robot row error     mean {:.3f} m, max {:.3f} m (rel max {:.3f})".format(
                _median(items, "distances", "robot_row_error", "abs_mean_m"),
                _median(items, "distances", "robot_row_error", "abs_max_m"),
                _median(items, "distances", "robot_row_error", "rel_max"),
            )
        )
        lines.append(
            "  pairwise error      rel mean {:+.3f}, p95 {:.3f}, max {:.3f} (pairs >= 1 m);"
            " plain labelling rel mean {:+.3f}, max {:.3f}".format(
                _median(items, "distances", "pairwise_error", "rel_mean"),
                _median(items, "distances", "pairwise_error", "rel_p95"),
                _median(items, "distances", "pairwise_error", "rel_max"),
                _median(items, "distances", "plain_labelling_pairwise_error", "rel_mean"),
                _median(items, "distances", "plain_labelling_pairwise_error", "rel_max"),
            )
        )
        bound = _median(items, "distances", "pairwise_within_bound")
        lines.append(f"  pairs within the documented pairwise bound: {100 * bound:.2f} %")
        first = sum(bool(i["distances"]["greedy_first_same"]) for i in items)
        plain_key = "plain_labelling_greedy_common_prefix"
        same = sum(bool(i["distances"]["greedy_order_same"]) for i in items)
        lines.append(
            f"  greedy order (eq.10) first waypoint same {first}/{len(items)}, whole order same "
            f"{same}/{len(items)}, common prefix "
            f"{[i['distances']['greedy_common_prefix'] for i in items]}"
            f" (plain labelling {[i['distances'][plain_key] for i in items]})"
        )
        lines.append("")
    lines.append(
        "growth with grid size (60 waypoints): "
        + ", ".join(f"{n}: {v['ms']:.1f} ms" for n, v in results["growth_size"].items())
    )
    lines.append(
        "growth with waypoints (500x500):      "
        + ", ".join(f"{k}: {v['ms']:.1f} ms" for k, v in results["growth_waypoints"].items())
    )
    d500 = _median(results["sizes"]["500"], "distances", "ms")
    d800 = _median(results["sizes"]["800"], "distances", "ms")
    scans = min(_median(v, "scans", "scans_per_s") for v in results["sizes"].values())
    lines.append("")
    lines.append(f"load average at the end: {os.getloadavg()[0]:.2f} (2 cores, shared)")
    lines.append(
        f"targets: distance step 500x500 {d500:.1f} ms (<= 25) {'ok' if d500 <= 25 else 'MISSED'}; "
        f"800x800 {d800:.1f} ms (<= 60) {'ok' if d800 <= 60 else 'MISSED'}; "
        f"scans {scans:.0f}/s (>= 2000) {'ok' if scans >= 2000 else 'MISSED'}"
    )
    return "\n".join(lines)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(
        prog="coexplore bench geometry",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--quick", action="store_true", help="one house per size, fewer repeats")
    parser.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    args = parser.parse_args(argv)
    results = run(args.quick)
    print(report(results))
    if args.json:
        with open(args.json, "w", encoding="utf-8") as fh:
            json.dump(results, fh, indent=2)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))

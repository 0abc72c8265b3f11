"""The paper's evaluation (§VI "Setup", "Metrics", Tables I, II and IV) as a library:
episodes, their instantiation, running them in parallel, and the tables.

**Episodes** (§VI "Setup": "Each mission type is evaluated over four scenes, with three
variations of the formula and three initial poses per scene"): per family, ``houses`` x
``instantiations`` x ``starts`` episodes. A house set is ``generated`` (procedural, seeded)
or a folder of ProcTHOR house JSON. Per house and family, from the episode seed:

- categories are drawn from :data:`TARGET_CATEGORIES` present in the house and reachable
  from the start (a true-map check with the robot's radius); for the avoidance and
  disjunctive families the mission must be feasible on the true map with the forbidden
  objects' ranges closed, by distance alone as the monitor measures them, through walls
  (:func:`feasible`); the third disjunctive instantiation takes ``d`` absent from the
  house, so that one branch is impossible;
- start poses are seeded free cells with clearance, at least ``min_start_separation_m``
  apart, outside r_visit + 0.3 m of every object the mission names (through walls too);
- the **negative set**: ``F a`` with ``a`` absent from the house; the right outcome is
  INFEASIBLE, never ACCEPTED.

Everything is a function of the seeds: the list of :class:`EpisodeSpec` is printed and
saved with the results, and ``--replay RESULTS.json`` runs exactly those episodes again.

**Outcome** of an episode: the robot's verdict (accepted, violated, infeasible, timeout)
and the ground truth's (:mod:`common.world.judge`, in the episode summary), with the
failure causes. **Metrics** per method x family (§VI "Metrics"): SR (ground truth), TTS
from the first motion [s] and Dist. [m] (mean ± std over successes), Cov. (% of the true
free space observed, over all episodes), the causes Expl./Seq./Avoid. counted over failed
episodes, false accepts and the other causes over all episodes, mean wall time [s] and the
real-time factor (simulated over wall time).
"""

from __future__ import annotations

import dataclasses
import json
import math
import multiprocessing
import os
import random
import time
import zlib
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import ndimage

from bench.progress import Progress as ProgressLine
from common.polygon import polygon_distances
from common.world.house import House
from common.world.load import load_house

REPO = Path(__file__).resolve().parents[1]
MISSIONS = REPO / "missions"
DEFAULT_DEV_HOUSES = REPO.parent / "shared" / "data" / "procthor" / "dev"

#: The families of Table III: mission file and placeholders.
FAMILIES: dict[str, tuple[str, tuple[str, ...]]] = {
    "search": ("family_search.yaml", ("a",)),
    "sequential": ("family_sequential.yaml", ("a", "b", "c")),
    "avoidance": ("family_avoidance.yaml", ("a", "b", "c")),
    "conjunctive": ("family_conjunctive.yaml", ("a", "b", "c", "d")),
    "disjunctive": ("family_disjunctive.yaml", ("a", "b", "c", "d")),
}
FAMILY_TITLES = {
    "search": "Object search",
    "sequential": "Sequentiality",
    "avoidance": "Avoidance",
    "conjunctive": "Conjunction",
    "disjunctive": "Disjunction",
    "negative": "Absent object (negative set)",
}
#: Objects a household mission names: large, floor-standing or fixed landmarks, as the
#: paper's HM3D categories (bed, sofa, toilet, TV, ...).
TARGET_CATEGORIES: tuple[str, ...] = (
    "arm chair",
    "bed",
    "coffee table",
    "counter top",
    "desk",
    "dining table",
    "dresser",
    "floor lamp",
    "fridge",
    "garbage can",
    "house plant",
    "microwave",
    "shelving unit",
    "sink",
    "sofa",
    "television",
    "toilet",
    "tv stand",
    "washing machine",
)
R_VISIT_M = 0.75
#: Radius [m] of the robot for the true-map checks (the simulated base).
ROBOT_RADIUS_M = 0.18


@dataclass(frozen=True)
class EpisodeSpec:
    """One episode: method x family x house x instantiation x start pose."""

    method: str
    strategy: str
    family: str
    mission: str
    house: str
    placeholders: tuple[tuple[str, str], ...]
    start: tuple[float, float, float]
    seed: int
    max_sim_time_s: float = 600.0
    env: tuple[tuple[str, str], ...] = ()
    instantiation: int = 0
    start_index: int = 0

    @property
    def key(self) -> str:
        """A stable name for the episode (its picture, its row)."""
        house = Path(self.house).stem if self.house.endswith(".json") else self.house
        seed = dict(self.env).get("COEXPLORE_WORLD__HOUSE_SEED")
        if seed is not None and not self.house.endswith(".json"):
            house = f"{house}_{seed}"  # generated houses differ by their seed
        return (
            (f"{self.method}-{self.family}-{house}-i{self.instantiation}-s{self.start_index}")
            .replace("/", "_")
            .replace("=", "")
            .replace(",", "_")
        )

    def up_command(self) -> str:
        """The ``coexplore up`` command that runs this episode through all services."""
        env = dict(self.env)
        parts = [
            "coexplore up",
            f"--mission {self.mission}",
            f"--placeholders '{self.placeholder_text()}'",
            f"--house {self.house}",
            f"--seed {self.seed}",
            f"--strategy {self.strategy}",
            f"--start={self.start[0]},{self.start[1]},{self.start[2]}",
            f"--max-sim-time {self.max_sim_time_s:g}",
        ]
        if "COEXPLORE_WORLD__HOUSE_SEED" in env:
            parts.append(f"--house-seed {env.pop('COEXPLORE_WORLD__HOUSE_SEED')}")
        prefix = " ".join(f"{k}={v}" for k, v in env.items())
        return (prefix + " " if prefix else "") + " ".join(parts)

    def placeholder_text(self) -> str:
        return ",".join(f"{k}={v}" for k, v in self.placeholders)

    def to_json(self) -> dict[str, Any]:
        return dataclasses.asdict(self)

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> EpisodeSpec:
        return cls(
            method=str(data["method"]),
            strategy=str(data["strategy"]),
            family=str(data["family"]),
            mission=str(data["mission"]),
            house=str(data["house"]),
            placeholders=tuple((str(k), str(v)) for k, v in data["placeholders"]),
            start=(float(data["start"][0]), float(data["start"][1]), float(data["start"][2])),
            seed=int(data["seed"]),
            max_sim_time_s=float(data["max_sim_time_s"]),
            env=tuple((str(k), str(v)) for k, v in data.get("env", ())),
            instantiation=int(data.get("instantiation", 0)),
            start_index=int(data.get("start_index", 0)),
        )


@dataclass(frozen=True)
class Method:
    """A row of the table: a strategy name and settings overrides (a value sweep)."""

    name: str
    strategy: str
    env: tuple[tuple[str, str], ...] = ()


def parse_method(text: str) -> Method:
    """``coexplore`` or ``coexplore@planner.v_g=0.5,planner.v_h=0.2`` (a sweep point)."""
    name, _, overrides = text.partition("@")
    env: list[tuple[str, str]] = []
    for item in filter(None, overrides.split(",")):
        path, eq, value = item.partition("=")
        if not eq:
            raise ValueError(f"method {text!r}: expected FIELD=VALUE in {item!r}")
        env.append(("COEXPLORE_" + path.strip().upper().replace(".", "__"), value.strip()))
    return Method(text, name, tuple(env))


# -- the true map -------------------------------------------------------------------------


@dataclass
class TrueMap:
    """Reachability on the house's true occupancy for a disc robot (for instantiation)."""

    house: House
    navigable: npt.NDArray[np.bool_] = field(init=False)
    _near: dict[tuple[str, float, bool], npt.NDArray[np.bool_]] = field(
        init=False, default_factory=dict
    )

    def __post_init__(self) -> None:
        h = self.house
        clearance = ndimage.distance_transform_edt(~h.occupancy) * h.resolution_m
        self.navigable = clearance >= ROBOT_RADIUS_M + 0.02

    def cells_xy(self, mask: npt.NDArray[np.bool_]) -> npt.NDArray[np.float64]:
        rows, cols = np.nonzero(mask)
        res = self.house.resolution_m
        return np.stack(
            [
                self.house.origin_x_m + (cols + 0.5) * res,
                self.house.origin_y_m + (rows + 0.5) * res,
            ],
            axis=1,
        )

    def near_mask(
        self, categories: Iterable[str], radius_m: float, through_walls: bool = False
    ) -> npt.NDArray[np.bool_]:
        """Cells within ``radius_m`` of the footprint of an instance of the categories
        with no wall between the cell and the instance's centre (computed once per
        category and radius): a spot 0.7 m from a microwave through the kitchen wall is
        near it by distance, but no one would call it a visit.

        ``through_walls``: by distance alone, the range the mission monitor and every
        planner give a *forbidden* object (a robot's occupancy grid cannot tell a wall
        from furniture, so they measure no sight). A mission whose only way passes behind
        a wall within r_visit of a forbidden object is satisfiable for the judge, which
        counts a violation only in sight, and for no method (dev house_09: four house
        plants along both sides of the only corridor to the sofa, the known-map planner
        INFEASIBLE at 4 s)."""
        out = np.zeros(self.house.occupancy.shape, dtype=bool)
        for category in set(categories):
            key = (category, radius_m, through_walls)
            if key not in self._near:
                self._near[key] = self._near_one(category, radius_m, through_walls)
            out |= self._near[key]
        return out

    def _near_one(
        self, category: str, radius_m: float, through_walls: bool
    ) -> npt.NDArray[np.bool_]:
        wanted = {category}
        rows, cols = self.house.occupancy.shape
        out = np.zeros((rows, cols), dtype=bool)
        res = self.house.resolution_m
        walls = self.house.wall_cells()
        for obj in self.house.objects:
            if obj.category not in wanted:
                continue
            xs = [p[0] for p in obj.footprint]
            ys = [p[1] for p in obj.footprint]
            c0 = max(0, math.floor((min(xs) - radius_m - self.house.origin_x_m) / res))
            c1 = min(cols, math.ceil((max(xs) + radius_m - self.house.origin_x_m) / res))
            r0 = max(0, math.floor((min(ys) - radius_m - self.house.origin_y_m) / res))
            r1 = min(rows, math.ceil((max(ys) + radius_m - self.house.origin_y_m) / res))
            if r1 <= r0 or c1 <= c0:
                continue
            rr, cc = np.mgrid[r0:r1, c0:c1]
            pts = np.stack(
                [
                    self.house.origin_x_m + (cc.ravel() + 0.5) * res,
                    self.house.origin_y_m + (rr.ravel() + 0.5) * res,
                ],
                axis=1,
            )
            near = polygon_distances(pts, obj.footprint) <= radius_m
            if not through_walls:
                near[near] = walls.clear(pts[near], self.house.sight_point(obj))
            out[rr.ravel()[near], cc.ravel()[near]] = True
        return out

    def component(
        self, start_xy: tuple[float, float], closed: npt.NDArray[np.bool_] | None = None
    ) -> npt.NDArray[np.bool_]:
        """Navigable cells connected to the start (outside ``closed``)."""
        free = self.navigable.copy()
        if closed is not None:
            free &= ~closed
        labels, _ = ndimage.label(free)
        row, col = self.house.cell_of(*start_xy)
        if not (0 <= row < free.shape[0] and 0 <= col < free.shape[1]) or not free[row, col]:
            return np.zeros_like(free)
        out: npt.NDArray[np.bool_] = labels == labels[row, col]
        return out

    def reachable_categories(
        self, start_xy: tuple[float, float], closed: npt.NDArray[np.bool_] | None = None
    ) -> set[str]:
        """Categories with an instance the robot can stand within 0.6 r_visit of."""
        comp = self.component(start_xy, closed)
        out = set()
        for category in {o.category for o in self.house.objects}:
            if (self.near_mask([category], 0.6 * R_VISIT_M) & comp).any():
                out.add(category)
        return out


def feasible(
    true_map: TrueMap, start_xy: tuple[float, float], family: str, cats: Mapping[str, str]
) -> bool:
    """Whether the instantiated mission can be satisfied on the true map from the start."""
    present = {o.category for o in true_map.house.objects}

    def branch(visit: Sequence[str], avoid: Sequence[str]) -> bool:
        if any(c not in present for c in visit):
            return False
        closed = true_map.near_mask(avoid, R_VISIT_M + 0.05, through_walls=True) if avoid else None
        if closed is not None:
            row, col = true_map.house.cell_of(*start_xy)
            if closed[row, col]:
                return False
        return set(visit) <= true_map.reachable_categories(start_xy, closed)

    if family == "avoidance":
        return branch((cats["a"], cats["b"]), (cats["c"],))
    if family == "disjunctive":
        return branch((cats["a"], cats["b"]), (cats["c"],)) or branch(
            (cats["c"], cats["d"]), (cats["a"],)
        )
    return branch(tuple(cats.values()), ())


def start_poses(
    true_map: TrueMap, rng: random.Random, n: int, separation_m: float, avoid: Iterable[str]
) -> list[tuple[float, float, float]]:
    """``n`` seeded start poses on the largest navigable component, ``separation_m`` apart
    (relaxed when the house is too small), outside r_visit of the ``avoid`` categories."""
    labels, count = ndimage.label(true_map.navigable)
    if count == 0:
        raise ValueError(f"{true_map.house.name}: no navigable cell")
    sizes = ndimage.sum(true_map.navigable, labels, range(1, count + 1))
    main = labels == (int(np.argmax(sizes)) + 1)
    clearance = (
        ndimage.distance_transform_edt(~true_map.house.occupancy) * true_map.house.resolution_m
    )
    avoid = list(avoid)
    ok = main & (clearance >= 0.35) & ~true_map.near_mask(avoid, R_VISIT_M + 0.3)
    candidates = true_map.cells_xy(ok)
    if candidates.shape[0] == 0:
        candidates = true_map.cells_xy(main)
    order = list(range(candidates.shape[0]))
    rng.shuffle(order)
    # Nor behind a wall within that range: the monitor, measuring by distance alone, would
    # credit (or find violated) at the start what the judge does not. Skipped in the
    # shuffled order rather than left out of it, so that every other draw stays as it was.
    skip = ok & true_map.near_mask(avoid, R_VISIT_M + 0.3, through_walls=True)
    chosen: list[tuple[float, float]] = []
    for sep in (separation_m, separation_m / 2, 0.0):
        for i in order:
            xy = (float(candidates[i, 0]), float(candidates[i, 1]))
            if skip[true_map.house.cell_of(*xy)]:
                continue
            if all(math.dist(xy, c) >= sep for c in chosen):
                chosen.append(xy)
            if len(chosen) == n:
                break
        if len(chosen) == n:
            break
    return [(round(x, 3), round(y, 3), round(rng.uniform(-math.pi, math.pi), 4)) for x, y in chosen]


def house_sets(houses: str, n: int, seed: int) -> list[str]:
    """``n`` house specs of a set: ``generated`` (seeds seed+1..) or the JSON files of a
    folder (a seeded choice, in name order when it has no more than ``n``)."""
    if houses == "generated":
        return [f"generated:{seed + i + 1}" for i in range(n)]
    folder = Path(houses)
    files = sorted(str(p) for p in folder.glob("*.json") if p.name != "index.json")
    if not files:
        raise ValueError(f"{houses}: no house JSON files")
    if len(files) <= n:
        return files
    return sorted(random.Random(seed).sample(files, n))


def load_spec_house(spec: str) -> tuple[House, str, int | None]:
    """(house, the ``--house`` value for the services, the house seed for generated)."""
    if spec.startswith("generated:"):
        house_seed = int(spec.split(":", 1)[1])
        return load_house("generated", house_seed), "generated", house_seed
    return load_house(spec), spec, None


def instantiate(
    family: str,
    house_spec: str,
    seed: int,
    instantiations: int,
    starts: int,
    separation_m: float = 3.0,
) -> list[tuple[dict[str, str], tuple[float, float, float], int, int, str, int]]:
    """Per instantiation and start: (categories, start pose, instantiation, start index,
    house value, episode seed). Deterministic in (family, house, seed)."""
    house, house_value, _house_seed = load_spec_house(house_spec)
    true_map = TrueMap(house)
    rng = random.Random(f"{seed}:{family}:{house_spec}")
    present = sorted({o.category for o in house.objects} & set(TARGET_CATEGORIES))
    absent = sorted(set(TARGET_CATEGORIES) - {o.category for o in house.objects})
    names = FAMILIES[family][1] if family != "negative" else ("a",)
    out = []
    for inst in range(instantiations):
        for _attempt in range(200):
            cats: dict[str, str] = {}
            if family == "negative":
                if not absent:
                    break
                cats = {"a": rng.choice(absent)}
            else:
                pool = list(present)
                rng.shuffle(pool)
                need = len(names)
                one_absent = family == "disjunctive" and inst % 3 == 2 and absent
                if len(pool) < need - (1 if one_absent else 0):
                    break
                picks = [*pool[: need - 1], rng.choice(absent)] if one_absent else pool[:need]
                cats = dict(zip(names, picks, strict=True))
            poses = start_poses(true_map, rng, starts, separation_m, cats.values())
            if family == "negative" or all(
                feasible(true_map, (x, y), family, cats) for x, y, _ in poses
            ):
                break
        else:
            continue
        if not cats:
            continue
        for index, pose in enumerate(poses):
            episode_seed = zlib.crc32(f"{seed}:{family}:{house_spec}:{inst}:{index}".encode())
            out.append((cats, pose, inst, index, house_value, episode_seed % 1_000_000))
    return out


def plan_episodes(
    methods: Sequence[Method],
    families: Sequence[str],
    houses: str,
    n_houses: int,
    instantiations: int,
    starts: int,
    seed: int,
    max_sim_time_s: float,
    negative: bool = True,
) -> list[EpisodeSpec]:
    """Every episode of a benchmark, in a deterministic order: house by house, and within
    a house family by family with every method, so that a run cut short still compares
    every method on the same episodes."""
    specs: list[EpisodeSpec] = []
    order: list[tuple[int, int, int, int]] = []
    house_list = house_sets(houses, n_houses, seed)
    groups = list(families) + (["negative"] if negative else [])
    for family in groups:
        mission_file = FAMILIES["search" if family == "negative" else family][0]
        for house_spec in house_list:
            rows = instantiate(family, house_spec, seed, instantiations, starts)
            for cats, pose, inst, index, house_value, episode_seed in rows:
                for m in methods:
                    env = list(m.env)
                    if house_value == "generated":
                        env.append(("COEXPLORE_WORLD__HOUSE_SEED", house_spec.split(":", 1)[1]))
                    order.append((house_list.index(house_spec), inst, index, len(specs)))
                    specs.append(
                        EpisodeSpec(
                            method=m.name,
                            strategy=m.strategy,
                            family=family,
                            mission=str(MISSIONS / mission_file),
                            house=house_value,
                            placeholders=tuple(sorted(cats.items())),
                            start=pose,
                            seed=episode_seed,
                            max_sim_time_s=max_sim_time_s,
                            env=tuple(env),
                            instantiation=inst,
                            start_index=index,
                        )
                    )
    return [specs[k[-1]] for k in sorted(order)]


# -- running --------------------------------------------------------------------------------


@dataclass(frozen=True)
class EpisodeRecord:
    """One finished episode: its spec and what its summary says (JSON-ready)."""

    spec: EpisodeSpec
    outcome: str
    gt_satisfied: bool | None
    causes: tuple[str, ...]
    tts_s: float | None
    distance_m: float
    coverage: float
    sim_time_s: float
    wall_time_s: float
    trajectory_sha256: str
    end_reason: str
    stuck_s: float
    collisions: int
    picture: str = ""

    def to_json(self) -> dict[str, Any]:
        data = dataclasses.asdict(self)
        data["spec"] = self.spec.to_json()
        return data

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> EpisodeRecord:
        fields = {f.name for f in dataclasses.fields(cls)}
        values = {k: v for k, v in data.items() if k in fields and k != "spec"}
        values["causes"] = tuple(values.get("causes", ()))
        return cls(spec=EpisodeSpec.from_json(data["spec"]), **values)


def run_spec(spec: EpisodeSpec, pictures_dir: str | None = None) -> EpisodeRecord:
    """Run one episode in this process (lockstep, in-memory bus) and judge it."""
    from bench.episode import run_in_process

    env = dict(spec.env)
    env["COEXPLORE_WORLD__START"] = json.dumps(list(spec.start))
    record_keys: tuple[str, ...] = ()
    if pictures_dir:
        from bench.pictures import RECORDED_TOPICS

        record_keys = RECORDED_TOPICS
    started = time.monotonic()
    result = run_in_process(
        seed=spec.seed,
        house=spec.house,
        mission=spec.mission,
        placeholders=spec.placeholder_text(),
        strategy=spec.strategy,
        max_sim_time_s=spec.max_sim_time_s,
        extra_env=env,
        record_keys=record_keys,
    )
    wall = time.monotonic() - started
    s = result.summary
    if s is None:
        return aborted(spec, "no episode summary", wall)
    picture = ""
    if pictures_dir:
        from bench.pictures import draw_episode

        picture = str(Path(pictures_dir) / f"{spec.key}.png")
        draw_episode(spec, s, result.recorded, picture)
    return EpisodeRecord(
        spec=spec,
        outcome=s.outcome,
        gt_satisfied=s.gt_satisfied,
        causes=tuple(s.causes),
        tts_s=s.tts_s,
        distance_m=s.distance_m,
        coverage=s.coverage,
        sim_time_s=s.sim_time_s,
        wall_time_s=wall,
        trajectory_sha256=s.trajectory_sha256,
        end_reason=s.end_reason,
        stuck_s=s.stuck_s,
        collisions=s.collisions,
        picture=picture,
    )


def aborted(spec: EpisodeSpec, reason: str, wall_time_s: float = 0.0) -> EpisodeRecord:
    """The record of an episode that did not finish."""
    return EpisodeRecord(
        spec, "aborted", None, ("aborted",), None, 0.0, 0.0, 0.0, wall_time_s, "", reason, 0.0, 0
    )


def _worker(args: tuple[EpisodeSpec, str | None]) -> EpisodeRecord:
    spec, pictures = args
    try:
        return run_spec(spec, pictures)
    except Exception as exc:  # one broken episode must not lose the others
        return aborted(spec, f"the episode raised {type(exc).__name__}: {exc}")


def run_all(
    specs: Sequence[EpisodeSpec],
    jobs: int,
    pictures_dir: str | None = None,
    on_done: Callable[[EpisodeRecord, int, int], None] | None = None,
) -> list[EpisodeRecord]:
    """Run the episodes over ``jobs`` spawned worker processes (each imports once and runs
    episodes in sequence); the result is in the order of ``specs``. Ctrl-C stops the pool
    and returns the episodes that finished."""
    done: dict[int, EpisodeRecord] = {}
    if jobs <= 1:
        try:
            for i, spec in enumerate(specs):
                done[i] = _worker((spec, pictures_dir))
                if on_done:
                    on_done(done[i], len(done), len(specs))
        except KeyboardInterrupt:
            pass
        return [done[i] for i in sorted(done)]
    ctx = multiprocessing.get_context("spawn")
    pool = ctx.Pool(jobs, maxtasksperchild=None)
    try:
        work = [(spec, pictures_dir) for spec in specs]
        for i, record in pool.imap_unordered(_indexed_worker, enumerate(work)):
            done[i] = record
            if on_done:
                on_done(record, len(done), len(specs))
        pool.close()
    except KeyboardInterrupt:
        pool.terminate()
    finally:
        pool.join()
    return [done[i] for i in sorted(done)]


def _indexed_worker(item: tuple[int, tuple[EpisodeSpec, str | None]]) -> tuple[int, EpisodeRecord]:
    index, args = item
    return index, _worker(args)


class Progress:
    """Episodes done, ETA and running SR on stderr (only on a terminal:
    :class:`bench.progress.Progress`)."""

    def __init__(self, total: int, stream: Any = None) -> None:
        self.bar = ProgressLine("episodes", total=total, unit="episodes", stream=stream)
        self.enabled = self.bar.enabled
        self.successes = 0

    def __call__(self, record: EpisodeRecord, done: int, total: int) -> None:
        self.successes += 1 if record.gt_satisfied else 0
        if not self.bar.enabled:
            # Not a terminal (a log): one line per episode instead of a bar.
            truth = {True: "GT ok", False: "GT fail", None: "no GT"}[record.gt_satisfied]
            print(
                f"[{done}/{total}] {record.spec.key}: {record.outcome} {truth} "
                f"{','.join(record.causes)} ({record.sim_time_s:.0f} s sim, "
                f"{record.wall_time_s:.0f} s wall)",
                flush=True,
            )
            return
        self.bar.update(done, f"SR {100 * self.successes / max(1, done):5.1f} %")
        if done == total:
            self.bar.close()


# -- metrics and tables ----------------------------------------------------------------------

ERROR_CAUSES = ("expl", "seq", "avoid")
OTHER_CAUSES = ("false_accept", "missed", "false_infeasible", "stuck")


@dataclass(frozen=True)
class Cell:
    """Metrics of one method on one family."""

    method: str
    family: str
    episodes: int
    sr: float
    tts_mean: float | None
    tts_std: float | None
    dist_mean: float | None
    dist_std: float | None
    cov: float
    counts: dict[str, int]
    wall_mean_s: float
    rtf: float
    outcomes: dict[str, int]


def _mean_std(values: Sequence[float]) -> tuple[float | None, float | None]:
    if not values:
        return None, None
    arr = np.asarray(values, dtype=np.float64)
    return float(arr.mean()), float(arr.std())


def metrics(records: Sequence[EpisodeRecord]) -> list[Cell]:
    """One :class:`Cell` per (method, family), in the order they first appear."""
    groups: dict[tuple[str, str], list[EpisodeRecord]] = {}
    for r in records:
        groups.setdefault((r.spec.method, r.spec.family), []).append(r)
    cells = []
    for (method, family), rows in groups.items():
        if family == "negative":
            ok = [r for r in rows if r.outcome == "infeasible"]
        else:
            ok = [r for r in rows if r.gt_satisfied]
        failed = [r for r in rows if r not in ok]
        counts = {c: sum(1 for r in failed if c in r.causes) for c in ERROR_CAUSES}
        counts.update({c: sum(1 for r in rows if c in r.causes) for c in OTHER_CAUSES})
        outcomes: dict[str, int] = {}
        for r in rows:
            outcomes[r.outcome] = outcomes.get(r.outcome, 0) + 1
        tts = _mean_std([r.tts_s for r in ok if r.tts_s is not None])
        dist = _mean_std([r.distance_m for r in ok])
        sim = sum(r.sim_time_s for r in rows)
        wall = sum(r.wall_time_s for r in rows)
        cells.append(
            Cell(
                method=method,
                family=family,
                episodes=len(rows),
                sr=100.0 * len(ok) / len(rows),
                tts_mean=tts[0],
                tts_std=tts[1],
                dist_mean=dist[0],
                dist_std=dist[1],
                cov=100.0 * float(np.mean([r.coverage for r in rows])),
                counts=counts,
                wall_mean_s=wall / len(rows),
                rtf=sim / wall if wall > 0 else float("nan"),
                outcomes=outcomes,
            )
        )
    return cells


def _rank_marks(values: Sequence[float | None], higher_better: bool) -> list[str]:
    """'**' for the best, '*' for the second best (ties share a mark)."""
    present = sorted(
        {v for v in values if v is not None and not math.isnan(v)}, reverse=higher_better
    )
    marks = []
    for v in values:
        if v is None or not present:
            marks.append("")
        elif v == present[0]:
            marks.append("**")
        elif len(present) > 1 and v == present[1]:
            marks.append("*")
        else:
            marks.append("")
    return marks


def _fmt(value: float | None, std: float | None, digits: int, mark: str) -> str:
    if value is None:
        return "—"
    text = f"{value:.{digits}f}" + (f" ± {std:.{digits}f}" if std is not None else "")
    return f"{mark}{text}{mark}" if mark else text


def markdown_table(cells: Sequence[Cell], reference: str = "known_map") -> str:
    """Shaped like the paper's Table I: per family a block of methods; best **bold**,
    second *italic* among the methods other than the reference (the gold standard)."""
    lines = [
        "| Family | Method | n | SR % ↑ | TTS s ↓ | Dist. m ↓ | Cov % ↓ | Expl. | Seq. | Avoid. "
        "| false acc. | missed | false inf. | stuck | wall s | RTF |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    families = list(dict.fromkeys(c.family for c in cells))
    for family in families:
        rows = [c for c in cells if c.family == family]
        ranked = [c for c in rows if c.method != reference]
        sr = dict(
            zip([id(c) for c in ranked], _rank_marks([c.sr for c in ranked], True), strict=True)
        )
        tts = dict(
            zip(
                [id(c) for c in ranked],
                _rank_marks([c.tts_mean for c in ranked], False),
                strict=True,
            )
        )
        dist = dict(
            zip(
                [id(c) for c in ranked],
                _rank_marks([c.dist_mean for c in ranked], False),
                strict=True,
            )
        )
        cov = dict(
            zip([id(c) for c in ranked], _rank_marks([c.cov for c in ranked], False), strict=True)
        )
        for c in rows:
            k = id(c)
            lines.append(
                f"| {FAMILY_TITLES.get(family, family)} | {c.method} | {c.episodes} "
                f"| {_fmt(c.sr, None, 1, sr.get(k, ''))} "
                f"| {_fmt(c.tts_mean, c.tts_std, 0, tts.get(k, ''))} "
                f"| {_fmt(c.dist_mean, c.dist_std, 1, dist.get(k, ''))} "
                f"| {_fmt(c.cov, None, 1, cov.get(k, ''))} "
                f"| {c.counts['expl']} | {c.counts['seq']} | {c.counts['avoid']} "
                f"| {c.counts['false_accept']} | {c.counts['missed']} "
                f"| {c.counts['false_infeasible']} | {c.counts['stuck']} "
                f"| {c.wall_mean_s:.1f} | {c.rtf:.1f}x |"
            )
    return "\n".join(lines)


def csv_rows(records: Sequence[EpisodeRecord]) -> str:
    """One line per episode."""
    head = (
        "method,family,house,placeholders,instantiation,start_index,seed,outcome,gt_satisfied,"
        "causes,tts_s,distance_m,coverage,sim_time_s,wall_time_s,stuck_s,collisions,trajectory"
    )
    lines = [head]
    for r in records:
        s = r.spec
        lines.append(
            ",".join(
                [
                    s.method,
                    s.family,
                    Path(s.house).name,
                    s.placeholder_text().replace(",", ";"),
                    str(s.instantiation),
                    str(s.start_index),
                    str(s.seed),
                    r.outcome,
                    str(r.gt_satisfied),
                    ";".join(r.causes),
                    "" if r.tts_s is None else f"{r.tts_s:.1f}",
                    f"{r.distance_m:.2f}",
                    f"{r.coverage:.3f}",
                    f"{r.sim_time_s:.1f}",
                    f"{r.wall_time_s:.2f}",
                    f"{r.stuck_s:.1f}",
                    str(r.collisions),
                    r.trajectory_sha256[:16],
                ]
            )
        )
    return "\n".join(lines) + "\n"


def versions() -> dict[str, str]:
    """What produced a result: the project revision and the main packages."""
    import importlib.metadata as md
    import platform
    import subprocess

    out = {"python": platform.python_version()}
    for pkg in ("coexplore", "numpy", "scipy", "pydantic", "eclipse-zenoh"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = "?"
    try:
        rev = subprocess.run(
            ["git", "-C", str(REPO), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
        out["revision"] = rev + ("+dirty" if dirty else "")
    except (OSError, subprocess.CalledProcessError):
        out["revision"] = "?"
    out["cpus"] = str(os.cpu_count())
    return out

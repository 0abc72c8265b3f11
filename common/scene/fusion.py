"""Object prototypes and their fusion (paper eq. 4, §V "Semantic layers").

A prototype is o = (λ_o, x_o, c_o, n_o, h): category, 2D position in the map, the VLM
confidence, the number of times seen (initially 1) and its room. A projected detection of
category λ at x with confidence c (already above the 0.65 threshold) merges into the
nearest prototype of the same category within ``merge_radius_m`` (2.5 m): the position
becomes the running mean of the detections, the confidence the maximum, the count + 1.
Otherwise it starts a new prototype. Beyond the paper, a prototype may carry an existence
belief (``common/scene/existence.py``); a retired one takes no more detections.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace

from common.polygon import convex_hull


@dataclass(frozen=True)
class Observation:
    """A detection projected into the map frame (m)."""

    category: str
    x_m: float
    y_m: float
    confidence: float
    #: Points of the object's visible surface [m] (``projection.surface_points``).
    surface: tuple[tuple[float, float], ...] = ()


@dataclass(frozen=True)
class Prototype:
    """An object prototype (paper eq. 4); ``room_id`` is h, ``None`` until assigned."""

    object_id: int
    category: str
    x_m: float
    y_m: float
    confidence: float
    times_seen: int = 1
    room_id: int | None = None
    #: The footprint estimate: convex hull of the surface points seen [m].
    footprint: tuple[tuple[float, float], ...] = ()
    #: The existence belief as log-odds (0 when not estimated) and whether it was retired.
    log_odds: float = 0.0
    retired: bool = False
    #: Keyframes that saw its position without detecting it.
    misses: int = 0


def nearest_same_category(
    prototypes: Sequence[Prototype], obs: Observation, radius_m: float
) -> int | None:
    """Index of the nearest prototype of ``obs.category`` within ``radius_m`` (ties: the
    older one), or ``None``."""
    best: int | None = None
    best_d = math.inf
    for i, proto in enumerate(prototypes):
        if proto.category != obs.category or proto.retired:
            continue
        d = math.hypot(proto.x_m - obs.x_m, proto.y_m - obs.y_m)
        if d <= radius_m and d < best_d:
            best, best_d = i, d
    return best


def footprint_of(
    points: Sequence[tuple[float, float]], x_m: float, y_m: float, max_radius_m: float
) -> tuple[tuple[float, float], ...]:
    """The convex hull of the points within ``max_radius_m`` of (x, y) (outliers, such as a
    same-category detection merged from 2 m away, do not stretch the footprint)."""
    near = [p for p in points if math.hypot(p[0] - x_m, p[1] - y_m) <= max_radius_m]
    return convex_hull(near)


def fuse(
    prototypes: Sequence[Prototype],
    obs: Observation,
    merge_radius_m: float,
    next_id: int,
    footprint_max_radius_m: float = 1.5,
    initial_log_odds: float = 0.0,
) -> tuple[tuple[Prototype, ...], int]:
    """The prototypes after ``obs`` and the id of the prototype it went to (``next_id``
    when it started a new one, with belief ``initial_log_odds``). The footprint grows
    with the observation's surface; the belief is the caller's (once per keyframe)."""
    index = nearest_same_category(prototypes, obs, merge_radius_m)
    if index is None:
        footprint = footprint_of(obs.surface, obs.x_m, obs.y_m, footprint_max_radius_m)
        new = Prototype(
            next_id,
            obs.category,
            obs.x_m,
            obs.y_m,
            obs.confidence,
            footprint=footprint,
            log_odds=initial_log_odds,
        )
        return (*prototypes, new), next_id
    proto = prototypes[index]
    n = proto.times_seen
    x_m = (proto.x_m * n + obs.x_m) / (n + 1)
    y_m = (proto.y_m * n + obs.y_m) / (n + 1)
    merged = replace(
        proto,
        x_m=x_m,
        y_m=y_m,
        confidence=max(proto.confidence, obs.confidence),
        times_seen=n + 1,
        footprint=footprint_of((*proto.footprint, *obs.surface), x_m, y_m, footprint_max_radius_m),
    )
    out = list(prototypes)
    out[index] = merged
    return tuple(out), proto.object_id

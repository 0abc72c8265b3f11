"""Object prototypes and their fusion (paper eq. 4, §V "Semantic layers").

A prototype is o = (λ_o, x_o, c_o, n_o, h): category, 2D position in the map, the VLM
confidence, the number of times seen (initially 1) and its room. A projected detection of
category λ at x with confidence c (already above the 0.65 threshold) merges into the
nearest prototype of the same category within ``merge_radius_m`` (2.5 m): the position
becomes the running mean of the detections, the confidence the maximum, the count + 1.
Otherwise it starts a new prototype.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, replace


@dataclass(frozen=True)
class Observation:
    """A detection projected into the map frame (m)."""

    category: str
    x_m: float
    y_m: float
    confidence: float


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


def nearest_same_category(
    prototypes: Sequence[Prototype], obs: Observation, radius_m: float
) -> int | None:
    """Index of the nearest prototype of ``obs.category`` within ``radius_m`` (ties: the
    older one), or ``None``."""
    best: int | None = None
    best_d = math.inf
    for i, proto in enumerate(prototypes):
        if proto.category != obs.category:
            continue
        d = math.hypot(proto.x_m - obs.x_m, proto.y_m - obs.y_m)
        if d <= radius_m and d < best_d:
            best, best_d = i, d
    return best


def fuse(
    prototypes: Sequence[Prototype], obs: Observation, merge_radius_m: float, next_id: int
) -> tuple[tuple[Prototype, ...], int]:
    """The prototypes after ``obs`` and the id of the prototype it went to (``next_id``
    when it started a new one)."""
    index = nearest_same_category(prototypes, obs, merge_radius_m)
    if index is None:
        new = Prototype(next_id, obs.category, obs.x_m, obs.y_m, obs.confidence)
        return (*prototypes, new), next_id
    proto = prototypes[index]
    n = proto.times_seen
    merged = replace(
        proto,
        x_m=(proto.x_m * n + obs.x_m) / (n + 1),
        y_m=(proto.y_m * n + obs.y_m) / (n + 1),
        confidence=max(proto.confidence, obs.confidence),
        times_seen=n + 1,
    )
    out = list(prototypes)
    out[index] = merged
    return tuple(out), proto.object_id

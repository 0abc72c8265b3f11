"""Object-room co-occurrence from ProcTHOR's placement annotations (paper §IV-A, L_rel).

ProcTHOR places every object type with a prior per room type: 0 never, 1 sometimes,
2 common (``placement-annotations.json`` of the ``procthor`` package). Two uses:

- the related categories L_rel of a category: the rooms it is common in, then the
  objects common in those rooms, ordered by how similar their room profiles are (the
  fridge gives kitchen, then microwave, toaster, ...). This is the answer an informed VLM
  gives to "what is usually near a fridge", grounded in real data;
- the false positives a detector hallucinates in a room: objects typical of that room.

Categories are canonical words (:func:`common.scene.labels.category_words`).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

from common.world.house import category_words

_ROOM_KEYS: Mapping[str, str] = {
    "inKitchens": "kitchen",
    "inLivingRooms": "living room",
    "inBedrooms": "bedroom",
    "inBathrooms": "bathroom",
}

#: Objects the annotations give no room prior because they rest on a host object
#: (ProcTHOR places a television with its stand); they inherit the host's profile.
HOSTED_ON: Mapping[str, str] = {"television": "tv stand"}

#: Structural types that are not objects a detector reports.
STRUCTURE: frozenset[str] = frozenset(
    {"doorframe", "doorway", "window", "light switch", "blinds", "shower head"}
)

_REPO = Path(__file__).resolve().parents[2]

#: Where the annotations are found: the copy shipped with the world package, then the
#: shared data folder of the project.
DEFAULT_PATHS: tuple[Path, ...] = (
    _REPO / "common" / "world" / "data" / "placement-annotations.json",
    _REPO.parent / "shared" / "data" / "procthor" / "placement-annotations.json",
)


@dataclass(frozen=True)
class RoomPrior:
    """Per category: the score (0, 1, 2) of each room type, whether it is small enough to
    be picked up, and how many ProcTHOR assets it has (a proxy for how common it is)."""

    scores: Mapping[str, Mapping[str, int]]
    pickupable: frozenset[str]
    instances: Mapping[str, int]

    @property
    def categories(self) -> tuple[str, ...]:
        return tuple(sorted(self.scores))

    @property
    def room_types(self) -> tuple[str, ...]:
        return tuple(_ROOM_KEYS.values())

    def profile(self, category: str) -> tuple[int, ...]:
        """The room scores of ``category`` (its host's for a hosted object)."""
        row = self.scores.get(category, {})
        if not any(row.values()) and category in HOSTED_ON:
            row = self.scores.get(HOSTED_ON[category], {})
        return tuple(int(row.get(room, 0)) for room in self.room_types)


def find_annotations(override: str = "") -> Path:
    """The annotations file: ``override`` when given, else the first of
    :data:`DEFAULT_PATHS` that exists."""
    if override:
        return Path(override)
    for path in DEFAULT_PATHS:
        if path.exists():
            return path
    raise FileNotFoundError(
        "placement-annotations.json not found in " + ", ".join(str(p) for p in DEFAULT_PATHS)
    )


def load_room_prior(path: Path) -> RoomPrior:
    """Parse ``placement-annotations.json`` into a :class:`RoomPrior`."""
    raw = json.loads(path.read_text())
    scores: dict[str, dict[str, int]] = {}
    for key, room in _ROOM_KEYS.items():
        for object_type, value in raw[key].items():
            category = category_words(object_type)
            scores.setdefault(category, {})[room] = int(value) if value is not None else 0
    pickupable = frozenset(
        category_words(t) for t, flag in raw.get("isPickupable", {}).items() if flag
    )
    instances = {category_words(t): int(n) for t, n in raw.get("instances", {}).items()}
    for category in list(scores):
        if category in STRUCTURE:
            del scores[category]
    return RoomPrior(scores=scores, pickupable=pickupable, instances=instances)


def _cosine(a: tuple[int, ...], b: tuple[int, ...]) -> float:
    dot = sum(x * y for x, y in zip(a, b, strict=True))
    na = math.sqrt(sum(x * x for x in a))
    nb = math.sqrt(sum(y * y for y in b))
    return dot / (na * nb) if na > 0 and nb > 0 else 0.0


def related_categories(prior: RoomPrior, category: str, max_n: int) -> tuple[str, ...]:
    """L_rel of ``category`` (canonical words): room types first, then objects.

    For a room type, the large objects common in it. For an object, the room types where
    it is most common, then its host (a television's stand), then the large objects
    common there, most similar room profile
    first, ties by asset count then name; small (pickupable) objects only fill what is
    left, since a hint should be visible from afar.
    """
    if category in prior.room_types:
        index = prior.room_types.index(category)
        candidates = [c for c in prior.scores if prior.profile(c)[index] == 2]
        return tuple(_rank(prior, candidates, key_profile=None, exclude=category)[:max_n])
    profile = prior.profile(category)
    if not any(profile):
        return ()
    top = max(profile)
    rooms = [room for room, s in zip(prior.room_types, profile, strict=True) if s == top]
    indices = [prior.room_types.index(r) for r in rooms]
    candidates = [
        c for c in prior.scores if c != category and any(prior.profile(c)[i] == 2 for i in indices)
    ]
    objects = _rank(prior, candidates, key_profile=profile, exclude=category)
    host = HOSTED_ON.get(category)
    if host is not None:
        objects = [host, *(o for o in objects if o != host)]
    return tuple([*rooms, *objects][:max_n])


def _rank(
    prior: RoomPrior, candidates: list[str], key_profile: tuple[int, ...] | None, exclude: str
) -> list[str]:
    def key(c: str) -> tuple[int, float, int, str]:
        similarity = _cosine(key_profile, prior.profile(c)) if key_profile is not None else 0.0
        return (int(c in prior.pickupable), -similarity, -prior.instances.get(c, 0), c)

    return sorted((c for c in candidates if c != exclude), key=key)


def room_false_positive_weights(prior: RoomPrior, room_type: str) -> dict[str, float]:
    """Relative rates at which a detector hallucinates each category in ``room_type``:
    the room score (2 common, 1 sometimes), halved for small objects."""
    if room_type not in prior.room_types:
        return {}
    index = prior.room_types.index(room_type)
    weights: dict[str, float] = {}
    for category in sorted(prior.scores):
        score = prior.profile(category)[index]
        if score > 0:
            weights[category] = score * (0.5 if category in prior.pickupable else 1.0)
    return weights

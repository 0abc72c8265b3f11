"""What an object's visible faces leave unseen: a size prior per category and the
footprint grown behind the faces seen (beyond the paper, which keeps a point).

The footprint estimate (``common/scene/fusion.py``) is the hull of the surfaces the camera
saw, so it lies on the robot's side of the object: a fridge seen from the front is a
0.7 m segment, although the fridge reaches a metre behind it. For the mission monitor and
for targets that is right (what is seen is what the robot can stand near); for a
forbidden object it is not, since the range to avoid is measured from the whole object:
in dev house_06 the robot passed the fridge's side 1.06 m from its estimated front and
0.74 m from the true fridge, inside its range.

The size prior is the median horizontal size (long side, short side) [m] of the assets of
each category in the ProcTHOR asset library the houses are furnished from
(``common/world/data/procthor_asset_sizes.json``), the kind of object-size knowledge a
robot carries about the homes it works in, not the house it is in.

The footprint grown behind its faces (:func:`grown_behind`): each view saw a face, its
surface points, from one direction u; the object lies behind that face, to a depth of
its short side when the face seen is as wide as its long side would be ((L + S) / 2 or
more), else of its long side (a face partly hidden counts as narrow: the long side, the
cautious one). The face is shifted along u by that depth less what the footprint already
spans along u, and the grown footprint is the hull of the footprint and every view's
shifted face: a fridge seen from its front reaches 1 m behind it; seen from its front and
its side, the side's shift stops where the front already reaches.

The cautious long side has a cost, measured on dev houses (``docs/results/table1/
dev_avoid``): a desk whose long side, half hidden by a chair, looked as narrow as its
end grew 0.9 m across the wall it stands against, and its forbidden discs closed the
corridor beyond (house_01 ended INFEASIBLE, shut in, where it was a false accept before);
the short side alone (depth S for every face) left the fridge of house_06 0.3 m short,
and the robot passed its back inside its range.
"""

from __future__ import annotations

import statistics
from collections.abc import Sequence
from functools import lru_cache

from common.polygon import convex_hull

#: (long side, short side) [m] of a category's typical object.
Size = tuple[float, float]


@lru_cache(maxsize=1)
def typical_sizes() -> dict[str, Size]:
    """Category (lower-case words, as ``labels``) -> median (long, short) horizontal
    size [m] over the asset library's assets of that type (module docstring)."""
    from common.world.house import category_words
    from common.world.procthor import asset_sizes

    by_category: dict[str, list[Size]] = {}
    for object_type, (width_m, _height_m, depth_m) in asset_sizes().values():
        long_m, short_m = max(width_m, depth_m), min(width_m, depth_m)
        by_category.setdefault(category_words(object_type), []).append((long_m, short_m))
    return {
        category: (
            statistics.median(s[0] for s in sizes),
            statistics.median(s[1] for s in sizes),
        )
        for category, sizes in by_category.items()
    }


def grown_behind(
    footprint: Sequence[tuple[float, float]],
    faces: Sequence[tuple[tuple[float, float], Sequence[tuple[float, float]]]],
    size: Size | None,
) -> tuple[tuple[float, float], ...]:
    """The ``footprint`` [m] and the ``faces`` seen, (unit viewing direction, surface
    points [m]) per view, each shifted behind itself (module docstring); the footprint
    unchanged without a face or a size."""
    if not footprint or not faces or size is None:
        return tuple(footprint)
    long_m, short_m = size
    points = list(footprint)
    grew = False
    for (ux, uy), face in faces:
        if not face:
            continue
        along = [x * ux + y * uy for x, y in footprint]
        across = [-x * uy + y * ux for x, y in face]
        depth_m = short_m if max(across) - min(across) >= (long_m + short_m) / 2.0 else long_m
        shift_m = depth_m - (max(along) - min(along))
        if shift_m > 1e-6:
            points += [(x + shift_m * ux, y + shift_m * uy) for x, y in face]
            grew = True
    return convex_hull(points) if grew else tuple(footprint)

"""Object prototypes and their fusion (paper eq. 4, §V "Semantic layers").

A prototype is o = (λ_o, x_o, c_o, n_o, h): category, 2D position in the map, the VLM
confidence, the number of times seen (initially 1) and its room. A projected detection of
category λ at x with confidence c (already above the 0.65 threshold) merges into the
nearest prototype of the same category within ``merge_radius_m`` (2.5 m): the position
becomes the running mean of the detections, the confidence the maximum, the count + 1.
Otherwise it starts a new prototype. Beyond the paper, a prototype may carry an existence
belief (``common/scene/existence.py``); a retired one takes no more detections.

The footprint (beyond the paper's eq. 4, which keeps a point) is the convex hull of the
visible surface points of the prototype's *consistent* views: those whose detection
projected within ``inlier_radius_m`` of the coordinate-wise median of the last
``MAX_VIEWS`` detections' positions. A detection whose depth came from an occluder in
front of the object (a chair before a desk) or from the wall behind lands a metre or more
from the others: it still counts (n + 1, the confidence, the running mean of eq. 4), but
its surface does not stretch the footprint towards the robot, where the monitor would
start timing the stay early, or across a doorway, which a forbidden object would close.
Within the consistent views, a surface point must lie within ``support_radius_m`` of a
point of another view: one column of a view whose depth came from something in front
is seen once, a face of the object again. With fewer than three views there is no
majority: every view and every point counts.

A box holds whatever stands in front of the object, beside it or behind it within the
depth tolerance; when the detector also found that other object in the frame, its columns
are left out (``projection.occluders_of``), but in a frame where it was missed they are
taken for this object's (a chair tucked under a desk: the desk's footprint reached 0.35 m
over the chair). So a surface point that lands within ``occluding_tolerance_m`` of the
footprint of a mapped object of another category is left out too, unless this
prototype's own position lies in that footprint (an object on top of another, the same
object named twice, or the other's footprint still stretched over this one). The test is
made each time the prototype is fused, against the objects mapped by then, so views taken
before the chair was mapped are cleaned at the prototype's next sighting.

For avoidance only (the planner's forbidden discs), a prototype also carries the
footprints of its other groups of views (:func:`other_footprints`: eq. 4 merged another
instance) and its footprint grown behind the faces seen (:func:`behind_footprint`,
``common/scene/sizes.py``): the hull of surfaces lies on the robot's side of the object.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from statistics import median

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from common.polygon import convex_hull, polygon_distances
from common.scene.sizes import Size, grown_behind

#: Views (detection position and surface points) a prototype keeps for its footprint.
MAX_VIEWS = 64

#: A view: where the detection projected (x, y) [m], its surface points [m] and where the
#: camera stood (x, y) [m], when known.
View = tuple[float, float, tuple[tuple[float, float], ...], tuple[float, float] | None]

#: Footprints of other mapped objects (polygons [m]) whose points a view may hold.
Occluding = Sequence[Sequence[tuple[float, float]]]


@dataclass(frozen=True)
class Observation:
    """A detection projected into the map frame (m)."""

    category: str
    x_m: float
    y_m: float
    confidence: float
    #: Points of the object's visible surface [m] (``projection.surface_points``).
    surface: tuple[tuple[float, float], ...] = ()
    #: Where the camera stood (x, y) [m] (for :func:`common.scene.sizes.grown_behind`).
    seen_from: tuple[float, float] | None = None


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
    #: The footprints of its other groups of views [m] (:func:`other_footprints`).
    other_footprints: tuple[tuple[tuple[float, float], ...], ...] = ()
    #: The footprint grown behind the faces seen [m] (:func:`behind_footprint`); empty
    #: when not estimated.
    behind: tuple[tuple[float, float], ...] = ()
    #: The existence belief as log-odds (0 when not estimated) and whether it was retired.
    log_odds: float = 0.0
    retired: bool = False
    #: Keyframes that saw its position without detecting it.
    misses: int = 0
    #: Where the camera stood for views of its footprint [m] (:func:`seen_from`).
    seen_from: tuple[tuple[float, float], ...] = ()
    #: The last MAX_VIEWS views, oldest first (see the module docstring): bookkeeping,
    #: not part of the prototype's value.
    views: tuple[View, ...] = field(default=(), compare=False, repr=False)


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


def _bounds(polygon: Sequence[tuple[float, float]]) -> tuple[float, float, float, float]:
    xs = [v[0] for v in polygon]
    ys = [v[1] for v in polygon]
    return min(xs), min(ys), max(xs), max(ys)


def without_occluded(
    views: Sequence[View],
    occluding: Occluding,
    tolerance_m: float,
    position: tuple[float, float],
) -> list[View]:
    """The views without their points within ``tolerance_m`` of an ``occluding``
    footprint that does not contain ``position`` (module docstring)."""
    if not occluding or not views:
        return list(views)
    points = [pt for v in views for pt in v[2]]
    if not points:
        return list(views)
    xy = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    lo, hi = xy.min(axis=0) - tolerance_m, xy.max(axis=0) + tolerance_m
    here = np.array([position], dtype=np.float64)
    drop = np.zeros(len(points), dtype=bool)
    for polygon in occluding:
        if len(polygon) < 2:
            continue
        x0, y0, x1, y1 = _bounds(polygon)
        if x1 < lo[0] or x0 > hi[0] or y1 < lo[1] or y0 > hi[1]:
            continue
        if polygon_distances(here, polygon)[0] == 0.0:
            continue  # this prototype stands in it (on top of it, or the same object)
        drop |= polygon_distances(xy, polygon) <= tolerance_m
    if not drop.any():
        return list(views)
    out: list[View] = []
    i = 0
    for x, y, pts, seen_from in views:
        keep = ~drop[i : i + len(pts)]
        out.append((x, y, tuple(pt for pt, ok in zip(pts, keep, strict=True) if ok), seen_from))
        i += len(pts)
    return out


def view_groups(views: Sequence[View], link_m: float) -> list[list[View]]:
    """The views in groups of view positions chained within ``link_m`` [m] of each other,
    the main group first (the largest; ties: the group of the earliest view), then the
    others by size and first view. Eq. 4 merges a detection into a prototype 2.5 m away,
    so two arm chairs 2.3 m apart, each seen twice, make one prototype whose median lies
    between them; the footprint of both would be a hull spanning the gap, and the robot
    standing between them 1.1 m from each was credited."""
    n = len(views)
    if n < 2:
        return [list(views)] if views else []
    xy = np.array([[v[0], v[1]] for v in views], dtype=np.float64)
    pairs = cKDTree(xy).query_pairs(link_m, output_type="ndarray")
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    count, labels = connected_components(graph, directed=False)
    if count == 1:
        return [list(views)]
    sizes = np.bincount(labels, minlength=count)
    first = np.full(count, n)
    np.minimum.at(first, labels, np.arange(n))
    order = sorted(range(count), key=lambda g: (-int(sizes[g]), int(first[g])))
    return [[v for v, g in zip(views, labels, strict=True) if g == group] for group in order]


def other_footprints(
    groups: Sequence[Sequence[View]],
    max_radius_m: float,
    occluding: Occluding = (),
    occluding_tolerance_m: float = 0.1,
) -> tuple[tuple[tuple[float, float], ...], ...]:
    """The footprints of the groups of views other than the main one (``groups``:
    :func:`view_groups` without its first): where eq. 4 merged another instance, or a
    misplaced detection, into the prototype. Each is the hull of its group's surface
    points within ``max_radius_m`` of the group's median view position, without those on
    an ``occluding`` footprint; the view positions when no point is left. Beyond the
    paper: a forbidden category is avoided there too (``services/planner/strategies``),
    since two shelving units 2 m apart are one prototype of eq. 4, whose footprint shows
    only the one seen more often."""
    out: list[tuple[tuple[float, float], ...]] = []
    for group in groups:
        mx, my = median(v[0] for v in group), median(v[1] for v in group)
        kept = without_occluded(group, occluding, occluding_tolerance_m, (mx, my))
        hull = footprint_of([p for v in kept for p in v[2]], mx, my, max_radius_m)
        out.append(hull or convex_hull([(v[0], v[1]) for v in kept]))
    return tuple(out)


def consistent_footprint(
    views: Sequence[View],
    max_radius_m: float,
    inlier_radius_m: float,
    support_radius_m: float = 0.35,
    occluding: Occluding = (),
    occluding_tolerance_m: float = 0.1,
) -> tuple[tuple[float, float], ...]:
    """The footprint from the views that agree (module docstring): the hull of the surface
    points of the views within ``inlier_radius_m`` of the median view position, each
    within ``max_radius_m`` of that median and, from three views on, within
    ``support_radius_m`` of a point of another view (one column's depth taken from
    something in front is seen once; a face of the object, again); with fewer than three
    views, of all views. ``views`` are one group, the main one of :func:`view_groups`
    (two instances merged by eq. 4's 2.5 m radius are not one footprint), which
    :func:`fuse` forms once for every footprint it makes. Points on an
    ``occluding`` footprint (within ``occluding_tolerance_m``) that does not contain the
    median view position are left out first."""
    if not views:
        return ()
    mx, my = median(v[0] for v in views), median(v[1] for v in views)
    views = without_occluded(views, occluding, occluding_tolerance_m, (mx, my))
    if len(views) < 3:
        return footprint_of([p for v in views for p in v[2]], mx, my, max_radius_m)
    kept = [v for v in views if math.hypot(v[0] - mx, v[1] - my) <= inlier_radius_m]
    kept = kept or list(views)
    points = [p for v in kept for p in v[2]]
    if len(kept) >= 3 and len(points) > 1:
        xy = np.asarray(points, dtype=np.float64)
        owner = np.repeat(np.arange(len(kept)), [len(v[2]) for v in kept])
        # A view holds at most k - 1 points, so the k nearest (the point itself among
        # them) include its nearest point of another view, if one is within reach.
        k = min(len(points), max(len(v[2]) for v in kept) + 1)
        dist, idx = cKDTree(xy).query(xy, k=k, distance_upper_bound=support_radius_m)
        other = (idx < len(points)) & (owner[np.minimum(idx, len(points) - 1)] != owner[:, None])
        supported = (other & (dist <= support_radius_m)).any(axis=1)
        if supported.any():
            points = [p for p, ok in zip(points, supported, strict=True) if ok]
    return footprint_of(points, mx, my, max_radius_m)


def behind_footprint(
    footprint: Sequence[tuple[float, float]],
    main_views: Sequence[View],
    size: Size | None,
    tolerance_m: float = 0.1,
) -> tuple[tuple[float, float], ...]:
    """The footprint grown behind the faces the main group of views (``main_views``)
    saw (:func:`common.scene.sizes.grown_behind`): each view's surface points within
    ``tolerance_m`` of the footprint (those it was made of, not a column left out), with
    the view's direction from the camera to its detection."""
    if size is None or not footprint:
        return tuple(footprint)
    seen: list[tuple[tuple[float, float], tuple[tuple[float, float], ...]]] = []
    for x, y, points, seen_from in main_views:
        if seen_from is None or not points:
            continue
        dx, dy = x - seen_from[0], y - seen_from[1]
        norm = math.hypot(dx, dy)
        if norm > 1e-9:
            seen.append(((dx / norm, dy / norm), points))
    if not seen:
        return tuple(footprint)
    if len(footprint) >= 2:  # one distance query for every view's points
        xy = np.asarray([p for _, points in seen for p in points], dtype=np.float64)
        near = iter(polygon_distances(xy, list(footprint)) <= tolerance_m)
        seen = [(u, tuple(p for p in points if next(near))) for u, points in seen]
    return grown_behind(footprint, seen, size)


#: Vertices of the disc of :func:`with_size_disc`.
SIZE_DISC_VERTICES = 12


def with_size_disc(
    shape: Sequence[tuple[float, float]], x_m: float, y_m: float, size: Size | None
) -> tuple[tuple[float, float], ...]:
    """``shape`` [m] grown to hold a disc (a SIZE_DISC_VERTICES-gon around it) of half the
    typical long side of ``size`` around (x_m, y_m), for the planner's forbidden range
    only: a table or a desk whose estimate covers part of it (the rest hidden by chairs or
    seen from one corner) is kept away from as if it were its typical size around where
    it was seen (``PerceptionParams.footprint_size_disc``); ``shape`` unchanged without a
    size."""
    if size is None:
        return tuple(shape)
    radius = 0.5 * size[0] / math.cos(math.pi / SIZE_DISC_VERTICES)  # the polygon holds the disc
    ring = [
        (
            x_m + radius * math.cos(2 * math.pi * k / SIZE_DISC_VERTICES),
            y_m + radius * math.sin(2 * math.pi * k / SIZE_DISC_VERTICES),
        )
        for k in range(SIZE_DISC_VERTICES)
    ]
    return tuple((round(x, 3), round(y, 3)) for x, y in convex_hull([*shape, *ring]))


#: At most this many camera positions are kept per prototype (:func:`seen_from`).
MAX_SEEN_FROM = 6
#: Camera positions closer than this [m] to one kept are left out.
SEEN_FROM_APART_M = 0.5


def seen_from(views: Sequence[View]) -> tuple[tuple[float, float], ...]:
    """Where the camera stood for ``views`` (the newest first, then each farther than
    SEEN_FROM_APART_M from those kept, at most MAX_SEEN_FROM), rounded to the
    millimetre: the sides of the object the robot has seen it from."""
    kept: list[tuple[float, float]] = []
    for view in reversed(views):
        camera = view[3]
        if camera is None or any(math.dist(camera, k) < SEEN_FROM_APART_M for k in kept):
            continue
        kept.append((round(camera[0], 3), round(camera[1], 3)))
        if len(kept) == MAX_SEEN_FROM:
            break
    return tuple(kept)


def fuse(
    prototypes: Sequence[Prototype],
    obs: Observation,
    merge_radius_m: float,
    next_id: int,
    footprint_max_radius_m: float = 1.5,
    initial_log_odds: float = 0.0,
    inlier_radius_m: float = 0.8,
    occluding: Occluding = (),
    occluding_tolerance_m: float = 0.1,
    other_groups: bool = False,
    behind_size: Size | None = None,
    disc_size: Size | None = None,
) -> tuple[tuple[Prototype, ...], int]:
    """The prototypes after ``obs`` and the id of the prototype it went to (``next_id``
    when it started a new one, with belief ``initial_log_odds``). The footprint is that of
    the consistent views (:func:`consistent_footprint`, with the ``occluding`` footprints
    of the other mapped objects), and with ``other_groups`` the footprints of the other
    groups of views (:func:`other_footprints`), and with a ``behind_size`` (the
    category's size prior) the footprint grown behind the faces seen
    (:func:`behind_footprint`), and with a ``disc_size`` that grown footprint also holding
    a disc around the prototype's position (:func:`with_size_disc`); the belief is the
    caller's (once per keyframe)."""
    view: View = (obs.x_m, obs.y_m, obs.surface, obs.seen_from)
    index = nearest_same_category(prototypes, obs, merge_radius_m)
    proto = prototypes[index] if index is not None else None
    views = (*proto.views, view)[-MAX_VIEWS:] if proto is not None else (view,)
    groups = view_groups(views, 2.0 * inlier_radius_m)  # once, for every footprint below
    footprint = consistent_footprint(
        groups[0],
        footprint_max_radius_m,
        inlier_radius_m,
        occluding=occluding,
        occluding_tolerance_m=occluding_tolerance_m,
    )
    behind = behind_footprint(footprint, groups[0], behind_size) if behind_size else ()
    cameras = seen_from(groups[0])
    if proto is None:
        x_m, y_m = obs.x_m, obs.y_m
    else:  # eq. 4: the running mean of the detections
        n = proto.times_seen
        x_m, y_m = (proto.x_m * n + obs.x_m) / (n + 1), (proto.y_m * n + obs.y_m) / (n + 1)
    if disc_size is not None:
        behind = with_size_disc(behind or footprint, x_m, y_m, disc_size)
    if index is None or proto is None:
        new = Prototype(
            next_id,
            obs.category,
            x_m,
            y_m,
            obs.confidence,
            footprint=footprint,
            behind=behind,
            log_odds=initial_log_odds,
            seen_from=cameras,
            views=views,
        )
        return (*prototypes, new), next_id
    merged = replace(
        proto,
        x_m=x_m,
        y_m=y_m,
        confidence=max(proto.confidence, obs.confidence),
        times_seen=proto.times_seen + 1,
        footprint=footprint,
        behind=behind,
        other_footprints=other_footprints(
            groups[1:], footprint_max_radius_m, occluding, occluding_tolerance_m
        )
        if other_groups
        else (),
        seen_from=cameras,
        views=views,
    )
    out = list(prototypes)
    out[index] = merged
    return tuple(out), proto.object_id

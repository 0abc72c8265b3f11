"""The semantic layers of the scene graph S_k = (M_k, O_k, H_k) (paper §IV-A).

:class:`SceneGraphBuilder` holds the object layer O_k (prototypes, :mod:`fusion`), the
room layer H_k (:mod:`rooms`) and the related categories L_rel, and folds each analysed
keyframe into them: labels are matched to canonical categories (:mod:`labels`),
detections below the confidence threshold dropped, the rest projected with the depth at
their box (:mod:`projection`) and fused; the keyframe's room type becomes a room sample;
each prototype's room is the one with most samples near it. With ``verification``
(beyond the paper, ``common/scene/existence.py``) each prototype also carries an
existence belief, raised by its detections and lowered by keyframes that saw its
position without one; prototypes below the floor are retired. No I/O: the node feeds it.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt

from common.msgs import CameraIntrinsics, Header, ObjectNode, Pose2D, RoomNode, SceneGraph
from common.polygon import polygon_distances
from common.scene import existence
from common.scene.detections import FrameAnalysis
from common.scene.fusion import Observation, Prototype, fuse
from common.scene.labels import ROOM_TYPES, LabelMatcher, match_room_type
from common.scene.params import PerceptionParams, VerificationParams
from common.scene.projection import (
    box_depth_beside_m,
    box_depth_m,
    occluders_of,
    project_box,
    surface_points,
)
from common.scene.rooms import RoomCluster, RoomSample, add_sample, rooms_of, sample_counts
from common.scene.sizes import typical_sizes

#: Room types that are not an answer (the VLM could not tell).
UNKNOWN_ROOMS = frozenset({"", "unknown", "none", "unclear", "n/a", "other"})


@dataclass(frozen=True)
class KeyframeOutcome:
    """What one keyframe did to the scene graph (counts of detections)."""

    fused: int = 0
    low_confidence: int = 0
    no_depth: int = 0
    room_type: str = ""
    #: Prototypes whose position the keyframe saw without a detection, and retired now.
    missed: int = 0
    retired: int = 0


class SceneGraphBuilder:
    """Accumulates keyframes into object prototypes and rooms (see the module docstring).

    ``vocabulary`` is the canonical category set labels are matched to (house categories
    and the mission's); ``revision`` increases whenever the graph changes.
    """

    def __init__(
        self,
        params: PerceptionParams,
        vocabulary: Iterable[str] = (),
        verification: VerificationParams | None = None,
    ) -> None:
        self.params = params
        #: The existence belief's parameters; None: the paper's graph (no belief).
        self.verification = verification
        self.matcher = LabelMatcher([*vocabulary])
        self.prototypes: tuple[Prototype, ...] = ()
        self.rooms: tuple[RoomCluster, ...] = ()
        self.related: dict[str, tuple[str, ...]] = {}
        self.revision = 0
        self._next_object_id = 0
        self._next_room_id = 0
        #: The published rooms of the room layer they were chosen from.
        self._published: tuple[tuple[RoomCluster, ...], tuple[RoomCluster, ...]] | None = None
        #: The wire nodes of the layers they were made from (immutable tuples).
        self._nodes: (
            tuple[
                tuple[Prototype, ...],
                tuple[RoomCluster, ...],
                tuple[ObjectNode, ...],
                tuple[RoomNode, ...],
            ]
            | None
        ) = None
        #: The wire node of each prototype last published, by the prototype's identity
        #: (a prototype is immutable and its node a function of it alone).
        self._object_nodes: dict[int, tuple[Prototype, ObjectNode]] = {}

    def canonical_related(self, labels: Iterable[str]) -> tuple[str, ...]:
        """L_rel labels as canonical room types or categories, duplicates dropped."""
        out: list[str] = []
        for label in labels:
            room = match_room_type(label)
            name = room if room in ROOM_TYPES else self.matcher.canonical(label)
            if name and name not in out:
                out.append(name)
        return tuple(out)

    def set_related(self, category: str, labels: Iterable[str]) -> None:
        """Record L_rel of mission category ``category``."""
        related = self.canonical_related(labels)
        if self.related.get(category) != related:
            self.related[category] = related
            self.revision += 1

    def add_keyframe(
        self,
        pose: Pose2D,
        analysis: FrameAnalysis,
        depth_m: npt.NDArray[np.floating],
        intrinsics: CameraIntrinsics,
        camera_height_m: float = 0.9,
    ) -> KeyframeOutcome:
        """Fold one analysed keyframe (taken at ``pose``) into the graph."""
        p = self.params
        v = self.verification
        start = existence.initial_log_odds(v) if v is not None else 0.0
        fused = low = no_depth = 0
        hit: dict[int, float] = {}  # prototype id -> nearest detection to its footprint [m]
        named: set[str] = set()  # categories reported at any confidence
        boxes = [det.box_px for det in analysis.detections]
        confident = [det.confidence >= p.min_confidence for det in analysis.detections]
        depths = [
            None
            if not confident[i]
            else box_depth_m(
                depth_m,
                det.box_px,
                intrinsics,
                p.depth_min_m,
                p.depth_max_m,
                p.depth_box_inner_fraction,
            )
            if not p.footprint_occluders
            else box_depth_beside_m(
                depth_m,
                det.box_px,
                [b for j, b in enumerate(boxes) if j != i and confident[j]],
                intrinsics,
                p.depth_min_m,
                p.depth_max_m,
                p.depth_box_inner_fraction,
            )
            for i, det in enumerate(analysis.detections)
        ]
        mapped = (
            [
                (proto.category, proto.footprint)
                for proto in self.prototypes
                if not proto.retired
                and len(proto.footprint) >= 2
                and proto.times_seen >= p.footprint_mapped_min_seen
            ]
            if p.footprint_occluders and p.footprint_mapped_occluders
            else []
        )
        for index, det in enumerate(analysis.detections):
            if det.confidence < p.min_confidence:
                low += 1
                name = self.matcher.canonical(det.label)
                if name:
                    named.add(name)
                continue
            z = depths[index]
            category = self.matcher.canonical(det.label)
            if category:
                named.add(category)
            if z is None:
                no_depth += 1
                continue
            x_m, y_m = project_box(det.box_px, z, intrinsics, pose)
            if not category:
                continue
            surface = surface_points(
                depth_m,
                det.box_px,
                intrinsics,
                pose,
                z,
                p.footprint_columns,
                p.footprint_inner_fraction,
                p.footprint_depth_tolerance_m,
                p.depth_min_m,
                p.depth_max_m,
                ()
                if not p.footprint_occluders
                else occluders_of(
                    index, boxes, depths, p.footprint_occluder_gap_m, p.footprint_occluder_overlap
                ),
            )
            obs = Observation(
                category,
                x_m,
                y_m,
                det.confidence,
                surface or ((x_m, y_m),),
                (pose.x_m, pose.y_m),
            )
            before = self.prototypes
            self.prototypes, used = fuse(
                self.prototypes,
                obs,
                p.merge_radius_m,
                self._next_object_id,
                p.footprint_max_radius_m,
                start,
                p.footprint_inlier_radius_m,
                [fp for c, fp in mapped if c != category],
                p.footprint_mapped_tolerance_m,
                p.footprint_other_groups,
                typical_sizes().get(category) if p.footprint_behind else None,
                typical_sizes().get(category) if p.footprint_size_disc else None,
            )
            if used == self._next_object_id:
                self._next_object_id += 1
            elif v is not None:  # only the existence belief weighs the hit
                prior = next(o for o in before if o.object_id == used)
                gap = _gap_m(prior, x_m, y_m)
                hit[used] = min(gap, hit.get(used, gap))
            fused += 1
        missed = retired = 0
        if v is not None:
            missed, retired = self._update_belief(
                v, hit, named, pose, depth_m, intrinsics, camera_height_m
            )
        room_type = match_room_type(analysis.room_type)
        if room_type not in UNKNOWN_ROOMS:
            sample = RoomSample(room_type, pose.x_m, pose.y_m)
            self.rooms, self._next_room_id = add_sample(
                self.rooms, sample, p.room_cluster_radius_m, self._next_room_id
            )
        self._assign_rooms()
        if fused or missed or room_type not in UNKNOWN_ROOMS:
            self.revision += 1
        return KeyframeOutcome(fused, low, no_depth, room_type, missed, retired)

    def _update_belief(
        self,
        v: VerificationParams,
        hit: dict[int, float],
        named: set[str],
        pose: Pose2D,
        depth_m: npt.NDArray[np.floating],
        intrinsics: CameraIntrinsics,
        camera_height_m: float,
    ) -> tuple[int, int]:
        """One keyframe's evidence on every live prototype (``existence``): a hit for those
        detected, a miss for those seen without a detection of their category."""
        out: list[Prototype] = []
        missed = retired = 0
        floor = existence.logit(v.retire_below)
        detected = [(o.category, o.x_m, o.y_m) for o in self.prototypes if o.object_id in hit]
        for o in self.prototypes:
            if o.retired:
                out.append(o)
            elif o.object_id in hit:
                gain = existence.hit_log_odds(hit[o.object_id], v)
                out.append(replace(o, log_odds=existence.clip(o.log_odds + gain, v)))
            elif o.category in named:
                out.append(o)  # a same-category detection, maybe below the threshold
            else:
                if existence.named_as_lookalike(
                    o.category, o.x_m, o.y_m, detected, v.lookalike_radius_m
                ):
                    evidence = existence.lookalike_log_odds(v)
                else:
                    z = existence.seen_depth_m(
                        o.x_m, o.y_m, pose, depth_m, intrinsics, camera_height_m, v
                    )
                    if z is None:
                        out.append(o)
                        continue
                    evidence = existence.miss_log_odds(z, v)
                missed += 1
                log_odds = existence.clip(o.log_odds + evidence, v)
                gone = v.retire and log_odds < floor
                retired += gone
                out.append(replace(o, log_odds=log_odds, misses=o.misses + 1, retired=gone))
        self.prototypes = tuple(out)
        return missed, retired

    def belief(self, proto: Prototype) -> float:
        """P(real) of a prototype; 1 when the graph keeps no belief (the paper's)."""
        if self.verification is None:
            return 1.0
        return existence.probability(proto.log_odds)

    def _assign_rooms(self) -> None:
        rooms = self.published_rooms()
        radius = self.params.object_room_radius_m
        out: list[Prototype] = []
        changed = False
        room_ids = rooms_of(rooms, [(o.x_m, o.y_m) for o in self.prototypes], radius)
        for o, room_id in zip(self.prototypes, room_ids, strict=True):
            if room_id != o.room_id:
                o = replace(o, room_id=room_id)
                changed = True
            out.append(o)
        if changed:  # else the same tuple: the wire nodes made from it stay valid
            self.prototypes = tuple(out)

    def published_rooms(self) -> tuple[RoomCluster, ...]:
        """The rooms believed: at least ``min_room_keyframes`` samples, and at least
        ``min_room_share`` of all samples within the cluster radius of their centre (a
        room type the VLM gave a few frames amid another room's is a confusion)."""
        cached = self._published
        if cached is not None and cached[0] is self.rooms:
            return cached[1]
        p = self.params
        radius = p.room_cluster_radius_m
        candidates = [r for r in self.rooms if len(r.samples) >= p.min_room_keyframes]
        # Samples of every room within the radius of each candidate's centre.
        near = sample_counts(self.rooms, [r.centre for r in candidates], radius).sum(axis=1)
        published = tuple(
            room
            for room, n in zip(candidates, near.tolist(), strict=True)
            if len(room.samples) >= p.min_room_share * n
        )
        self._published = (self.rooms, published)
        return published

    def _object_node(self, o: Prototype) -> ObjectNode:
        return ObjectNode(
            object_id=o.object_id,
            category=o.category,
            x_m=o.x_m,
            y_m=o.y_m,
            confidence=min(1.0, max(0.0, o.confidence)),
            times_seen=o.times_seen,
            room_id=o.room_id,
            footprint_xy_m=tuple((round(x, 3), round(y, 3)) for x, y in o.footprint),
            other_footprints_xy_m=tuple(
                tuple((round(x, 3), round(y, 3)) for x, y in fp) for fp in o.other_footprints
            ),
            behind_xy_m=tuple((round(x, 3), round(y, 3)) for x, y in o.behind),
            existence=round(self.belief(o), 4),
            retired=o.retired,
            seen_from_xy_m=o.seen_from,
        )

    def to_message(self, header: Header) -> SceneGraph:
        """The graph as a wire message (its nodes rebuilt only when the layers changed)."""
        cached = self._nodes
        if cached is not None and cached[0] is self.prototypes and cached[1] is self.rooms:
            return SceneGraph(
                header=header, objects=cached[2], rooms=cached[3], related=dict(self.related)
            )
        previous = self._object_nodes
        nodes: dict[int, tuple[Prototype, ObjectNode]] = {}
        built: list[ObjectNode] = []
        for o in self.prototypes:
            kept = previous.get(id(o))
            node = kept[1] if kept is not None and kept[0] is o else self._object_node(o)
            nodes[id(o)] = (o, node)
            built.append(node)
        self._object_nodes = nodes
        objects = tuple(built)
        rooms = tuple(
            RoomNode(
                room_id=r.room_id,
                room_type=r.room_type,
                x_m=r.centre[0],
                y_m=r.centre[1],
                extent_m=r.extent_m,
                n_keyframes=len(r.samples),
            )
            for r in self.published_rooms()
        )
        self._nodes = (self.prototypes, self.rooms, objects, rooms)
        return SceneGraph(header=header, objects=objects, rooms=rooms, related=dict(self.related))


def _gap_m(proto: Prototype, x_m: float, y_m: float) -> float:
    """Distance [m] from a detection's position to the prototype it merged into: to its
    footprint, or to its position when it has none."""
    if len(proto.footprint) >= 2:
        return float(polygon_distances(np.array([[x_m, y_m]]), proto.footprint)[0])
    return math.hypot(x_m - proto.x_m, y_m - proto.y_m)

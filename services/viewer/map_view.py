"""The geometric layer M_k (paper §IV-A) as Foxglove shows it: the occupancy grid, the
inflated band the planner's paths keep out of, frontier clusters (paper §IV-C
"Geometric exploration") and the forbidden regions (paper §IV-C: objects of atoms whose
truth would block the mission are obstacles, within r_visit)."""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import numpy.typing as npt
from foxglove.messages import (
    CubePrimitive,
    Grid,
    PackedElementField,
    PackedElementFieldNumericType,
    SceneEntity,
    SceneEntityDeletion,
    SceneEntityDeletionType,
    SceneUpdate,
    SpherePrimitive,
    Vector2,
    Vector3,
)

from common.grid.inflation import inflate
from common.msgs import Frontier, GridInfo, ObjectNode
from services.viewer.primitives import disc, label, pose, rgba, timestamp
from services.viewer.topics import FRAME_ID

#: A region to avoid: (x [m], y [m], radius [m], what it is).
Region = tuple[float, float, float, str]


def _grid(stamp_s: float, info: GridInfo, fields: list[PackedElementField], data: bytes) -> Grid:
    return Grid(
        timestamp=timestamp(stamp_s),
        frame_id=FRAME_ID,
        pose=pose(info.origin_x_m, info.origin_y_m),
        column_count=info.cols,
        cell_size=Vector2(x=info.resolution_m, y=info.resolution_m),
        row_stride=info.cols * len(fields),
        cell_stride=len(fields),
        fields=fields,
        data=data,
    )


#: Grey level of each class in the ``shade`` field: unknown mid-grey, free white, occupied
#: black (what a map viewer shows; a colour gradient over ``shade`` reproduces it).
SHADE_UNKNOWN, SHADE_FREE, SHADE_OCCUPIED = 128, 255, 0


def occupancy_grid(stamp_s: float, info: GridInfo, cells: npt.NDArray[np.int8]) -> Grid:
    """The grid as a ``foxglove.Grid`` with two fields per cell: ``occupancy`` (int8: -1
    unknown, 0 free, 100 occupied, the values of :class:`GridSnapshot`) and ``shade`` (uint8
    grey level to draw); row r is at y = origin_y + r * resolution, as in :class:`GridInfo`."""
    occupancy = np.ascontiguousarray(cells, dtype=np.int8)
    shade = np.full(occupancy.shape, SHADE_UNKNOWN, dtype=np.uint8)
    shade[occupancy == 0] = SHADE_FREE
    shade[occupancy == 100] = SHADE_OCCUPIED
    packed = np.empty((*occupancy.shape, 2), dtype=np.uint8)
    packed[..., 0] = occupancy.view(np.uint8)
    packed[..., 1] = shade
    fields = [
        PackedElementField(name="occupancy", offset=0, type=PackedElementFieldNumericType.Int8),
        PackedElementField(name="shade", offset=1, type=PackedElementFieldNumericType.Uint8),
    ]
    return _grid(stamp_s, info, fields, packed.tobytes())


def inflation_band(
    cells: npt.NDArray[np.int8], resolution_m: float, radius_m: float
) -> npt.NDArray[np.uint8]:
    """1 where a cell is not occupied but lies within ``radius_m`` of an occupied cell (the
    band where the robot's centre cannot go), else 0."""
    occupied = cells == 100
    band = inflate(occupied, radius_m / resolution_m) & ~occupied
    return np.asarray(band, dtype=np.uint8)


def inflated_grid(stamp_s: float, info: GridInfo, band: npt.NDArray[np.uint8]) -> Grid:
    """The inflation band as a ``foxglove.Grid`` with one uint8 field ``inflated``."""
    data = np.ascontiguousarray(band, dtype=np.uint8).tobytes()
    field = PackedElementField(name="inflated", offset=0, type=PackedElementFieldNumericType.Uint8)
    return _grid(stamp_s, info, [field], data)


def replace_all(stamp_s: float, entities: Sequence[SceneEntity]) -> SceneUpdate:
    """A scene update that clears the topic's previous entities and shows ``entities``."""
    return SceneUpdate(
        deletions=[
            SceneEntityDeletion(timestamp=timestamp(stamp_s), type=SceneEntityDeletionType.All)
        ],
        entities=list(entities),
    )


def frontier_update(stamp_s: float, frontiers: Iterable[Frontier]) -> SceneUpdate:
    """Each frontier cluster: a cyan sphere at its waypoint, a small cube at its centroid,
    a label with its size in cells."""
    entities = []
    for f in frontiers:
        colour = rgba(0.1, 0.85, 0.95, 0.9)
        entities.append(
            SceneEntity(
                timestamp=timestamp(stamp_s),
                frame_id=FRAME_ID,
                id=f"frontier/{f.frontier_id}",
                spheres=[
                    SpherePrimitive(
                        pose=pose(f.x_m, f.y_m, 0.0, 0.1),
                        size=Vector3(x=0.2, y=0.2, z=0.2),
                        color=colour,
                    )
                ],
                cubes=[
                    CubePrimitive(
                        pose=pose(f.centroid_x_m, f.centroid_y_m, 0.0, 0.03),
                        size=Vector3(x=0.08, y=0.08, z=0.06),
                        color=rgba(0.1, 0.85, 0.95, 0.5),
                    )
                ],
                texts=[label(f.x_m, f.y_m, 0.35, f"frontier {f.size_cells}", colour)],
            )
        )
    return replace_all(stamp_s, entities)


def forbidden_regions(
    objects: Iterable[ObjectNode], forbidden_categories: dict[str, str], radius_m: float
) -> list[Region]:
    """The discs of radius ``radius_m`` (r_visit) around every object whose category is
    forbidden; ``forbidden_categories`` maps a category to its atom."""
    return [
        (o.x_m, o.y_m, radius_m, f"avoid {forbidden_categories[o.category]}: {o.category}")
        for o in objects
        if o.category in forbidden_categories
    ]


def forbidden_update(stamp_s: float, regions: Iterable[Region]) -> SceneUpdate:
    """Each forbidden region as a translucent red disc with a label."""
    entities = [
        SceneEntity(
            timestamp=timestamp(stamp_s),
            frame_id=FRAME_ID,
            id=f"forbidden/{i}",
            cylinders=[disc(x, y, r, rgba(0.95, 0.1, 0.1, 0.35))],
            texts=[label(x, y, 0.5, text, rgba(1.0, 0.4, 0.4))],
        )
        for i, (x, y, r, text) in enumerate(regions)
    ]
    return replace_all(stamp_s, entities)

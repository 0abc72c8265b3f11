"""First-person RGB-D rendering of the 2D world (paper §IV-B, §V "Semantic layers": the
keyframes the VLM sees and the depth used to project its detections).

A pinhole camera at ``height_m`` looks along the robot's heading. Per image column, one
ray cast on the walls gives the wall distance; the wall is a vertical strip from the floor
to the wall height, with floor below and ceiling above (a ray-casting renderer). Objects
are boxes: the footprint polygon extruded from ``base_m`` to ``top_m``, coloured by
category (the same colour for a category everywhere), drawn with a depth buffer, so walls
and nearer objects occlude them. Floors take their colour from the room type under each
floor pixel, walls a tint of the room they face.

Depth is the z coordinate along the optical axis (m), float32, ``inf`` beyond
``range_max_m``. The ground truth of the visible instances (pixel box, visible fraction of
the silhouette, nearest distance) travels inside the PNG (:mod:`common.world.frame_truth`).
The visible fraction counts what occluders and the image borders hide: an object half out
of the image is half visible.
"""

from __future__ import annotations

import colorsys
import math
import zlib
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import numpy.typing as npt
from PIL import Image, ImageDraw, ImageFont

from common.jit import compiled
from common.msgs import CameraIntrinsics
from common.world.frame_truth import FrameTruth, VisibleInstance, blank_png, encode_png
from common.world.house import House, WorldObject
from common.world.params import CameraParams
from services.sim_bridge.raycast import GridRayCaster, RayHits

F32Array = npt.NDArray[np.float32]
F64Array = npt.NDArray[np.float64]
U8Array = npt.NDArray[np.uint8]

_NEAR_M = 0.05

#: Floor colours by room type (RGB).
FLOOR_RGB: dict[str, tuple[int, int, int]] = {
    "living room": (150, 111, 72),
    "kitchen": (196, 190, 178),
    "bedroom": (170, 132, 96),
    "bathroom": (176, 200, 210),
    "hallway": (140, 120, 100),
    "laundry": (180, 180, 170),
    "office": (120, 110, 100),
    "dining room": (160, 120, 80),
}
#: Wall tints by room type (RGB).
WALL_RGB: dict[str, tuple[int, int, int]] = {
    "living room": (226, 214, 190),
    "kitchen": (232, 232, 222),
    "bedroom": (200, 212, 228),
    "bathroom": (214, 234, 236),
    "hallway": (222, 222, 214),
    "laundry": (224, 228, 214),
    "office": (216, 224, 206),
    "dining room": (236, 220, 200),
}
_DEFAULT_FLOOR = (150, 150, 150)
_DEFAULT_WALL = (220, 220, 220)
_CEILING = np.array([245, 245, 240], dtype=np.float32)
_FOG = np.array([200, 200, 205], dtype=np.float32)
#: Brightness of a surface, by code: walls 0-3 (face x skirting), floor tiles 4, object
#: faces 5-8 (front/top x outline).
_BRIGHTNESS = np.array(
    [1.0, 0.82, 0.55, 0.82 * 0.55, 0.94, 0.95, 1.12, 0.95 * 0.6, 1.12 * 0.6], dtype=np.float32
)
_FOG_MAX = 0.6
_FOG_LEVELS = 64
#: Metres of depth per unit of fog (fog = depth / _FOG_DEPTH_M, at most _FOG_MAX).
_FOG_DEPTH_M = 14.0

#: Hand-picked colours for the categories the missions use most; others hash to a hue.
_CATEGORY_RGB: dict[str, tuple[int, int, int]] = {
    "fridge": (235, 240, 250),
    "sofa": (60, 90, 170),
    "bed": (180, 40, 60),
    "dining table": (120, 70, 30),
    "coffee table": (150, 90, 40),
    "television": (20, 20, 25),
    "tv stand": (90, 60, 40),
    "toilet": (250, 250, 250),
    "washing machine": (200, 205, 215),
    "clothes dryer": (190, 190, 200),
    "sink": (190, 200, 205),
    "counter top": (110, 110, 120),
    "arm chair": (200, 120, 40),
    "chair": (160, 100, 50),
    "desk": (100, 80, 60),
    "dresser": (130, 90, 60),
    "garbage can": (40, 120, 60),
    "house plant": (40, 160, 50),
    "floor lamp": (240, 220, 120),
    "shelving unit": (170, 150, 120),
    "side table": (140, 110, 80),
    "bathtub": (240, 245, 250),
    "shower curtain": (120, 200, 210),
    "laundry hamper": (200, 180, 140),
    "painting": (200, 60, 140),
}


def category_rgb(category: str) -> tuple[int, int, int]:
    """The colour of a category, the same in every frame and every run."""
    known = _CATEGORY_RGB.get(category)
    if known is not None:
        return known
    h = zlib.crc32(category.encode("utf-8"))
    hue = (h % 360) / 360.0
    sat = 0.45 + ((h >> 9) % 40) / 100.0
    val = 0.45 + ((h >> 17) % 45) / 100.0
    r, g, b = colorsys.hsv_to_rgb(hue, sat, val)
    return int(r * 255), int(g * 255), int(b * 255)


def intrinsics_of(params: CameraParams) -> CameraIntrinsics:
    """Pinhole intrinsics from the image size and horizontal field of view."""
    fx = (params.width_px / 2.0) / math.tan(math.radians(params.hfov_deg) / 2.0)
    return CameraIntrinsics(
        width_px=params.width_px,
        height_px=params.height_px,
        fx_px=fx,
        fy_px=fx,
        cx_px=params.width_px / 2.0,
        cy_px=params.height_px / 2.0,
    )


@dataclass(frozen=True)
class Frame:
    """A rendered frame: RGB (H, W, 3) uint8 (``None`` when rendered without pixels),
    depth float32 (H, W) (m), the object index per pixel (-1: none; indexes
    ``house.objects``), and the truth of the visible instances."""

    rgb: U8Array | None
    depth_m: F32Array
    object_index: npt.NDArray[np.int32]
    truth: FrameTruth


@lru_cache(maxsize=4)
def _font(size: int) -> ImageFont.FreeTypeFont | ImageFont.ImageFont:
    return ImageFont.load_default(size=size)


class Camera:
    """Renders ``house`` from a pose (see the module docstring)."""

    def __init__(self, house: House, params: CameraParams, *, compiled: bool = False) -> None:
        self.house = house
        self.params = params
        self.intrinsics = intrinsics_of(params)
        blocked = house.walls | (house.room_index < 0)
        self._caster = GridRayCaster(
            blocked, house.origin_x_m, house.origin_y_m, house.resolution_m, compiled=compiled
        )
        k = self.intrinsics
        u = np.arange(params.width_px, dtype=np.float64) + 0.5
        self._xc = (u - k.cx_px) / k.fx_px  # right of the optical axis, per unit depth
        self._col_angle = -np.arctan(self._xc)  # counter-clockwise from the heading
        self._col_cos = np.cos(self._col_angle)
        self._v = np.arange(params.height_px, dtype=np.float64) + 0.5
        floor_types = [FLOOR_RGB.get(r.room_type, _DEFAULT_FLOOR) for r in house.rooms]
        wall_types = [WALL_RGB.get(r.room_type, _DEFAULT_WALL) for r in house.rooms]
        # Index len(rooms) is "outside the house" (last entry).
        self._floor_lut = np.array([*floor_types, _DEFAULT_FLOOR], dtype=np.float32)
        self._wall_lut = np.array([*wall_types, _DEFAULT_WALL], dtype=np.float32)
        self._object_rgb = np.array(
            [category_rgb(o.category) for o in house.objects] or [(0, 0, 0)], dtype=np.float32
        )
        self._object_xy = np.array(
            [(o.x_m, o.y_m) for o in house.objects] or [(0.0, 0.0)], dtype=np.float64
        )
        self._object_radius = np.array(
            [
                max(math.hypot(px - o.x_m, py - o.y_m) for px, py in o.footprint)
                for o in house.objects
            ]
            or [0.0]
        )
        self._edges = [_edges_of(o.footprint) for o in house.objects]
        self._parts = [_parts_of(o) for o in house.objects]
        #: Trace and draw each object in one compiled pass (:func:`_object_pass`) when no
        #: pixels are made: the whole box then its parts, as (edges, first edge per
        #: polygon, base, top).
        self._compiled = compiled
        self._packed = [
            _pack_polygons([(e, o.base_m, o.top_m), *parts])
            for e, o, parts in zip(self._edges, house.objects, self._parts, strict=True)
        ]
        palette = np.concatenate(
            [_CEILING[None, :], self._wall_lut, self._floor_lut, self._object_rgb], axis=0
        )
        fog = np.linspace(0.0, _FOG_MAX, _FOG_LEVELS, dtype=np.float32)
        lut = (
            palette[:, None, None, :]
            * _BRIGHTNESS[None, :, None, None]
            * (1.0 - fog)[None, None, :, None]
            + _FOG[None, None, None, :] * fog[None, None, :, None]
        )
        # (palette, brightness, fog) -> RGB, flattened for one np.take per frame.
        self._colour_lut = np.clip(lut, 0, 255).astype(np.uint8).reshape(-1, 3)
        x0, x1, y0, y1 = house.extent_m
        self._far_m = math.hypot(x1 - x0, y1 - y0)
        # The ceiling's depth per row and the floor's below the optical axis (what
        # render computes per frame), for the compiled path.
        v_col = self._v[:, None]
        cam_h, fy, cy = params.height_m, k.fy_px, k.cy_px
        with np.errstate(divide="ignore", invalid="ignore"):
            z_ceil = np.where(v_col < cy, (house.wall_height_m - cam_h) * fy / (cy - v_col), np.inf)
        self._z_ceil = np.ascontiguousarray(z_ceil[:, 0])
        self._r_floor = int(np.searchsorted(self._v, cy, side="right"))
        self._z_floor = np.ascontiguousarray(
            (cam_h * fy / (self._v[self._r_floor :, None] - cy))[:, 0]
        )

    def render(self, x_m: float, y_m: float, yaw_rad: float, *, pixels: bool = True) -> Frame:
        """Render the view from pose (x, y, yaw). Without ``pixels`` only the depth, the
        object index and the truth are made (exactly as with them; no colours, labels),
        which is all the VLM stub reads."""
        p = self.params
        k = self.intrinsics
        house = self.house
        H, W = p.height_px, p.width_px
        cam_h = p.height_m
        wall_top = house.wall_height_m
        v = self._v[:, None]
        fy, cy = k.fy_px, k.cy_px
        rows, cols = house.shape
        n_rooms = len(house.rooms)

        angles = yaw_rad + self._col_angle
        hits = self._cast_walls(x_m, y_m, angles)
        t_wall = hits.distance_m
        z_wall = np.where(np.isfinite(t_wall), t_wall * self._col_cos, np.inf)
        z_wall_safe = np.maximum(z_wall, _NEAR_M)

        top_row = cy - fy * (wall_top - cam_h) / z_wall_safe
        bot_row = cy + fy * cam_h / z_wall_safe
        if self._compiled and not pixels:
            return self._render_compiled(
                x_m, y_m, yaw_rad, angles, z_wall, z_wall_safe, top_row, bot_row
            )
        is_wall = (v >= top_row[None, :]) & (v < bot_row[None, :])
        is_floor = v >= bot_row[None, :]

        # Surfaces: a palette index and a brightness code per pixel; colour at the end.
        # Palette: 0 ceiling, 1.. walls by room (+ outside), then floors, then objects.
        wall0, floor0, obj0 = 1, 2 + n_rooms, 3 + 2 * n_rooms
        palette_idx = np.zeros((H, W), dtype=np.int32) if pixels else None
        bright = np.zeros((H, W), dtype=np.int32) if pixels else None
        with np.errstate(divide="ignore", invalid="ignore"):
            z_ceil = np.where(v < cy, (wall_top - cam_h) * fy / (cy - v), np.inf)
        depth = np.broadcast_to(z_ceil, (H, W)).copy()

        if palette_idx is not None and bright is not None:
            fr = np.clip(hits.free_row, 0, rows - 1)
            fc = np.clip(hits.free_col, 0, cols - 1)
            wall_room = house.room_index[fr, fc].astype(np.int32)
            wall_room = np.where(wall_room < 0, n_rooms, wall_room)
            skirting = v >= (bot_row - np.maximum(1.0, 0.08 * fy / z_wall_safe))[None, :]
            np.copyto(palette_idx, (wall0 + wall_room)[None, :], where=is_wall)
            wall_code = hits.x_face.astype(np.int32)[None, :] + 2 * skirting
            np.copyto(bright, wall_code, where=is_wall)
        np.copyto(depth, np.broadcast_to(z_wall[None, :], (H, W)), where=is_wall)

        # Floor: the room under each floor pixel, with a tile pattern (lower half only).
        r_floor = int(np.searchsorted(self._v, cy, side="right"))
        if r_floor < H and palette_idx is None:
            z_floor = cam_h * fy / (self._v[r_floor:, None] - cy)
            sel = is_floor[r_floor:]
            np.copyto(depth[r_floor:], np.broadcast_to(z_floor, sel.shape), where=sel)
        elif r_floor < H and palette_idx is not None and bright is not None:
            vf = self._v[r_floor:, None]
            z_floor = cam_h * fy / (vf - cy)
            t_floor = z_floor / self._col_cos[None, :]
            fxw = x_m + t_floor * np.cos(angles)[None, :]
            fyw = y_m + t_floor * np.sin(angles)[None, :]
            res = house.resolution_m
            fcol = np.clip(((fxw - house.origin_x_m) / res).astype(np.intp), 0, cols - 1)
            frow = np.clip(((fyw - house.origin_y_m) / res).astype(np.intp), 0, rows - 1)
            floor_room = house.room_index[frow, fcol].astype(np.int32)
            floor_room = np.where(floor_room < 0, n_rooms, floor_room)
            dark_tile = (np.floor(fxw * 2.0) + np.floor(fyw * 2.0)) % 2.0 < 0.5
            sel = is_floor[r_floor:]
            np.copyto(palette_idx[r_floor:], floor0 + floor_room, where=sel)
            np.copyto(bright[r_floor:], np.where(dark_tile, 4, 0), where=sel)
            np.copyto(depth[r_floor:], np.broadcast_to(z_floor, sel.shape), where=sel)

        object_index = np.full((H, W), -1, dtype=np.int32)
        full_px = self._draw_objects(
            x_m, y_m, yaw_rad, angles, z_wall_safe, palette_idx, bright, depth, object_index, obj0
        )

        depth32 = np.where(depth <= p.range_max_m, depth, np.inf).astype(np.float32)
        truth = self._truth(x_m, y_m, object_index, depth, full_px)
        if palette_idx is None or bright is None:
            return Frame(rgb=None, depth_m=depth32, object_index=object_index, truth=truth)
        # Colour = palette x brightness, mixed with distance fog (so that far things look
        # farther), through a table made once per house.
        fog_level = np.minimum(depth, _FOG_DEPTH_M * _FOG_MAX) * (
            (_FOG_LEVELS - 1) / (_FOG_DEPTH_M * _FOG_MAX)
        )
        code = (palette_idx * len(_BRIGHTNESS) + bright) * _FOG_LEVELS
        code += fog_level.astype(np.int32)
        image = np.take(self._colour_lut, code, axis=0)
        if p.draw_labels and truth.instances:
            image = self._labels(image, truth)
        return Frame(rgb=image, depth_m=depth32, object_index=object_index, truth=truth)

    def _render_compiled(
        self,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        angles: F64Array,
        z_wall: F64Array,
        z_wall_safe: F64Array,
        top_row: F64Array,
        bot_row: F64Array,
    ) -> Frame:
        """:meth:`render` without pixels in compiled passes: the ceiling, wall and floor
        depth per pixel (one loop choosing among the same values), the objects, the
        truth."""
        p = self.params
        depth = np.empty((p.height_px, p.width_px))
        compiled(_background_pass)(
            self._v, self._z_ceil, z_wall, top_row, bot_row, self._r_floor, self._z_floor, depth
        )
        object_index = np.full((p.height_px, p.width_px), -1, dtype=np.int32)
        obj0 = 3 + 2 * len(self.house.rooms)
        full_px = self._draw_objects(
            x_m, y_m, yaw_rad, angles, z_wall_safe, None, None, depth, object_index, obj0
        )
        depth32 = np.where(depth <= p.range_max_m, depth, np.inf).astype(np.float32)
        truth = self._truth(x_m, y_m, object_index, depth, full_px)
        return Frame(rgb=None, depth_m=depth32, object_index=object_index, truth=truth)

    def _cast_walls(self, x_m: float, y_m: float, angles: F64Array) -> RayHits:
        """Walls per column, however far (long halls): every column shows a wall."""
        return self._caster.cast(x_m, y_m, angles, self._far_m)

    def encode(self, frame: Frame) -> bytes:
        """PNG bytes of ``frame`` with its ground truth embedded (a blank image of the
        frame's size when it was rendered without pixels)."""
        if frame.rgb is None:
            return blank_png(self.params.width_px, self.params.height_px, frame.truth)
        return encode_png(Image.fromarray(frame.rgb, mode="RGB"), frame.truth)

    def depth_row(self, frame: Frame) -> F32Array:
        """The (W,) depth row at the optical axis (m)."""
        row = min(self.params.height_px - 1, int(self.intrinsics.cy_px))
        return np.ascontiguousarray(frame.depth_m[row])

    # -- objects --------------------------------------------------------------------------
    def _draw_objects(
        self,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        angles: F64Array,
        wall_z: F64Array,
        palette_idx: npt.NDArray[np.int32] | None,
        bright: npt.NDArray[np.int32] | None,
        depth: F64Array,
        object_index: npt.NDArray[np.int32],
        palette_offset: int,
    ) -> dict[int, int]:
        """Draw the objects into the buffers in place; return the silhouette size (px,
        occluders ignored) of each object that a column ray hits and a wall does not
        hide entirely (``wall_z``: the depth of the wall per column, at least _NEAR_M).

        Each object is traced only in the columns of its bounding disc's angular span
        (the others cannot hit it), and skipped when it stands behind the wall in every
        column it spans: from floor to wall height, it would project inside the wall's
        rows, farther than the wall, so no pixel of it could be drawn."""
        full_px: dict[int, int] = {}
        objs = self.house.objects
        if not objs:
            return full_px
        p = self.params
        k = self.intrinsics
        H = p.height_px
        cam_h = p.height_m
        fy, cy = k.fy_px, k.cy_px
        # Cull: within range and roughly within the horizontal field of view.
        rel = self._object_xy - np.array([x_m, y_m])
        dist = np.hypot(rel[:, 0], rel[:, 1])
        bearing = np.arctan2(rel[:, 1], rel[:, 0]) - yaw_rad
        bearing = (bearing + np.pi) % (2 * np.pi) - np.pi
        half_fov = math.radians(p.hfov_deg) / 2.0
        slack = np.arcsin(np.clip(self._object_radius / np.maximum(dist, 1e-6), 0.0, 1.0))
        candidates = np.nonzero(
            (dist - self._object_radius < p.range_max_m)
            & ((np.abs(bearing) - slack < half_fov) | (dist <= self._object_radius))
        )[0]
        dir_c = np.cos(angles)
        dir_s = np.sin(angles)
        wall_top = self.house.wall_height_m
        use_compiled = self._compiled and palette_idx is None
        if use_compiled:
            object_pass = compiled(_object_pass, numpy_errors=True)
            width = p.width_px
            out_top, out_bot = np.empty(width), np.empty(width)
            out_hit = np.zeros(width, dtype=bool)
            out_span = np.zeros(4, dtype=np.intp)
        for i in candidates:
            obj = objs[int(i)]
            lo, hi = self._span_columns(float(bearing[i]), float(slack[i]), float(dist[i]), int(i))
            standing = obj.base_m >= 0.0 and obj.top_m <= wall_top
            if standing and hi > lo:
                # Nearer than dist - radius no point of it is, along any column: z0 is at
                # least that times the smallest column cosine of the span.
                nearest_z = (float(dist[i]) - float(self._object_radius[i])) * float(
                    self._col_cos[lo:hi].min()
                )
                if nearest_z >= float(wall_z[lo:hi].max()):
                    continue
            if use_compiled:
                edges, starts, bases, tops = self._packed[int(i)]
                n_in = object_pass(
                    x_m,
                    y_m,
                    dir_c,
                    dir_s,
                    self._col_cos,
                    self._v,
                    lo,
                    hi,
                    edges,
                    starts,
                    bases,
                    tops,
                    cam_h,
                    fy,
                    cy,
                    standing,
                    wall_z,
                    depth,
                    object_index,
                    int(i),
                    out_top,
                    out_bot,
                    out_hit,
                    out_span,
                )
                if n_in < 0:
                    continue
                c0, c1 = int(out_span[0]), int(out_span[1])
                full_px[int(i)] = self._full_px(
                    x_m, y_m, yaw_rad, obj, out_top[c0:c1], out_bot[c0:c1], out_hit[c0:c1], n_in
                )
                continue
            box = _box_columns(
                x_m,
                y_m,
                dir_c,
                dir_s,
                self._edges[int(i)],
                obj.base_m,
                obj.top_m,
                self._col_cos,
                cam_h,
                fy,
                cy,
                lo,
                hi,
            )
            if box is None:
                continue
            if standing and bool(np.all(box.z0[box.hit] >= wall_z[box.c0 : box.c1][box.hit])):
                continue
            c0, c1 = box.c0, box.c1
            r0 = int(np.clip(np.floor(box.top[box.hit].min() - 0.5), 0, H))
            r1 = int(np.clip(np.ceil(box.bot[box.hit].max() + 0.5), 0, H))
            if r1 <= r0:
                continue
            # The whole silhouette (union of the parts), as if the image had no borders.
            union = np.zeros((r1 - r0, c1 - c0), dtype=bool)
            drew = False
            for part_edges, base_m, top_m in self._parts[int(i)]:
                part = _box_columns(
                    x_m,
                    y_m,
                    dir_c,
                    dir_s,
                    part_edges,
                    base_m,
                    top_m,
                    self._col_cos,
                    cam_h,
                    fy,
                    cy,
                    c0,
                    c1,
                )
                if part is not None:
                    drew |= self._draw_part(
                        part,
                        base_m,
                        top_m,
                        r0,
                        r1,
                        c0,
                        union,
                        palette_idx,
                        bright,
                        depth,
                        object_index,
                        palette_offset + int(i),
                        int(i),
                    )
            full_px[int(i)] = self._full_px(
                x_m, y_m, yaw_rad, obj, box.top, box.bot, box.hit, int(union.sum())
            )
        return full_px

    def _full_px(
        self,
        x_m: float,
        y_m: float,
        yaw_rad: float,
        obj: WorldObject,
        top: F64Array,
        bot: F64Array,
        hit: npt.NDArray[np.bool_],
        n_in: int,
    ) -> int:
        """The object's silhouette in pixels as if the image had no borders: ``n_in``
        pixels in view (of the columns ``top``/``bot``/``hit`` describe), scaled by the
        share cut off above and below the image and by the width cut off at its sides."""
        rows = self.params.height_px
        heights = np.maximum(bot - top, 0.0)[hit]
        clipped = np.maximum(np.minimum(bot, rows) - np.maximum(top, 0.0), 0.0)[hit]
        v_ratio = float(heights.sum()) / max(float(clipped.sum()), 1e-9)
        ratio = max(1.0, v_ratio) * self._width_ratio(x_m, y_m, yaw_rad, obj, top.shape[0])
        return n_in if ratio < 1.0 + 1e-6 else max(n_in, round(n_in * ratio))

    def _span_columns(
        self, bearing_rad: float, slack_rad: float, dist_m: float, index: int
    ) -> tuple[int, int]:
        """Image columns [lo, hi) whose rays can meet object ``index``: those within the
        angular span of its bounding disc (bearing ± slack from the heading, CCW), two
        columns wider; every column when the disc reaches the camera or the side."""
        width = self.params.width_px
        lo_rad, hi_rad = bearing_rad - slack_rad, bearing_rad + slack_rad
        if dist_m <= 1.05 * float(self._object_radius[index]) + _NEAR_M or (
            max(abs(lo_rad), abs(hi_rad)) >= 0.45 * math.pi
        ):
            return 0, width
        k = self.intrinsics
        # Column u looks along -atan((u + 0.5 - cx) / fx): larger angles, smaller u.
        first = math.floor(k.cx_px - k.fx_px * math.tan(hi_rad) - 0.5) - 2
        last = math.ceil(k.cx_px - k.fx_px * math.tan(lo_rad) - 0.5) + 2
        lo, hi = max(0, first), min(width, last + 1)
        return (lo, hi) if hi > lo else (0, 0)

    def _draw_part(
        self,
        part: _Columns,
        base_m: float,
        top_m: float,
        r0: int,
        r1: int,
        c0: int,
        union: npt.NDArray[np.bool_],
        palette_idx: npt.NDArray[np.int32] | None,
        bright: npt.NDArray[np.int32] | None,
        depth: F64Array,
        object_index: npt.NDArray[np.int32],
        palette_entry: int,
        index: int,
    ) -> bool:
        """Draw one box of an object within rows r0:r1 (its columns part.c0:part.c1); add
        its silhouette to ``union`` (the object's window from column c0)."""
        k = self.intrinsics
        cam_h = self.params.height_m
        fy, cy = k.fy_px, k.cy_px
        pc0, pc1 = part.c0, part.c1
        v = self._v[r0:r1, None]
        inside = (v >= part.top[None, :]) & (v < part.bot[None, :]) & part.hit[None, :]
        union[:, pc0 - c0 : pc1 - c0] |= inside
        # Depth: the front face, or the top/bottom plane where it shows.
        on_top = v < part.top_front[None, :]
        on_bot = v >= part.bot_front[None, :]
        z_pix = np.broadcast_to(part.z0[None, :], inside.shape)
        with np.errstate(divide="ignore", invalid="ignore"):
            if top_m < cam_h:
                z_top_plane = fy * (cam_h - top_m) / (v - cy)
                z_pix = np.where(on_top, np.clip(z_top_plane, part.z0, part.z1), z_pix)
            if base_m > cam_h:
                z_bot_plane = fy * (base_m - cam_h) / (cy - v)
                z_pix = np.where(on_bot, np.clip(z_bot_plane, part.z0, part.z1), z_pix)
        sub_depth = depth[r0:r1, pc0:pc1]
        draw = inside & (z_pix < sub_depth)
        if not draw.any():
            return False
        np.copyto(sub_depth, z_pix, where=draw)
        object_index[r0:r1, pc0:pc1][draw] = index
        if palette_idx is None or bright is None:
            return True
        # Box edges darker, so that its shape reads.
        width = pc1 - pc0
        edge = np.zeros(width, dtype=bool)
        edge[0] = edge[-1] = True
        change = np.nonzero(part.hit[1:] != part.hit[:-1])[0]
        edge[change] = True
        edge[np.minimum(change + 1, width - 1)] = True
        outline = (
            edge[None, :]
            | (np.abs(v - part.top[None, :]) < 1.0)
            | (np.abs(v - part.top_front[None, :]) < 0.75)
        )
        shade = 5 + (on_top | on_bot) + 2 * outline
        np.copyto(bright[r0:r1, pc0:pc1], shade, where=draw)
        palette_idx[r0:r1, pc0:pc1][draw] = palette_entry
        return True

    def _width_ratio(
        self, x_m: float, y_m: float, yaw_rad: float, obj: WorldObject, cols_in_view: int
    ) -> float:
        """Columns the object would span on an unbounded image plane (bounded to a few
        image widths), over the columns in view; 1 when it is all in view."""
        p = self.params
        k = self.intrinsics
        if cols_in_view <= 0:
            return 1.0
        c, s = math.cos(yaw_rad), math.sin(yaw_rad)
        us = []
        for px, py in obj.footprint:
            fwd = (px - x_m) * c + (py - y_m) * s
            left = -(px - x_m) * s + (py - y_m) * c
            if fwd <= _NEAR_M:
                # A corner beside or behind the camera: the object runs off the image.
                us.append(-math.inf if left > 0 else math.inf)
                continue
            us.append(k.cx_px - k.fx_px * left / fwd)
        lo, hi = min(us), max(us)
        if lo >= -1.0 and hi <= p.width_px + 1.0:
            return 1.0  # all in view (within rounding)
        span = min(hi, 4.0 * p.width_px) - max(lo, -3.0 * p.width_px)
        return max(1.0, span / cols_in_view)

    def _truth(
        self,
        x_m: float,
        y_m: float,
        object_index: npt.NDArray[np.int32],
        depth: F64Array,
        full_px: dict[int, int],
    ) -> FrameTruth:
        room = self.house.room_at(x_m, y_m)
        room_type = room.room_type if room is not None else "unknown"
        if self._compiled:
            return self._truth_compiled(room_type, object_index, depth, full_px)
        ys, xs = np.nonzero(object_index >= 0)
        if ys.size == 0:
            return FrameTruth(room_type=room_type, instances=())
        ids = object_index[ys, xs]
        # Planar range of each visible pixel's surface point.
        ranges = depth[ys, xs] / self._col_cos[xs]
        order = np.argsort(ids, kind="stable")
        ids, ys, xs, ranges = ids[order], ys[order], xs[order], ranges[order]
        unique, starts, counts = np.unique(ids, return_index=True, return_counts=True)
        instances = []
        for obj_i, start, count in zip(unique, starts, counts, strict=True):
            obj = self.house.objects[int(obj_i)]
            sel_y = ys[start : start + count]
            sel_x = xs[start : start + count]
            full = max(full_px.get(int(obj_i), int(count)), int(count))
            distance = float(ranges[start : start + count].min())
            instances.append(
                VisibleInstance(
                    instance_id=obj.instance_id,
                    category=obj.category,
                    box_px=(
                        int(sel_x.min()),
                        int(sel_y.min()),
                        int(sel_x.max()) + 1,
                        int(sel_y.max()) + 1,
                    ),
                    visible_fraction=round(float(count) / float(full), 4),
                    distance_m=round(distance, 4),
                )
            )
        instances.sort(key=lambda inst: inst.distance_m)
        return FrameTruth(room_type=room_type, instances=tuple(instances))

    def _truth_compiled(
        self,
        room_type: str,
        object_index: npt.NDArray[np.int32],
        depth: F64Array,
        full_px: dict[int, int],
    ) -> FrameTruth:
        """:meth:`_truth` from per-object sums of one compiled pass over the image (the
        same counts, boxes and nearest ranges: minima and counts do not depend on the
        order they are taken in)."""
        n = max(1, len(self.house.objects))
        count = np.zeros(n, dtype=np.intp)
        box = np.zeros((n, 4), dtype=np.intp)
        nearest = np.full(n, np.inf)
        compiled(_truth_pass, numpy_errors=True)(
            object_index, depth, self._col_cos, count, box, nearest
        )
        instances = []
        for obj_i in np.flatnonzero(count):
            obj = self.house.objects[int(obj_i)]
            seen = int(count[obj_i])
            full = max(full_px.get(int(obj_i), seen), seen)
            x0, y0, x1, y1 = (int(b) for b in box[obj_i])
            instances.append(
                VisibleInstance(
                    instance_id=obj.instance_id,
                    category=obj.category,
                    box_px=(x0, y0, x1 + 1, y1 + 1),
                    visible_fraction=round(float(seen) / float(full), 4),
                    distance_m=round(float(nearest[obj_i]), 4),
                )
            )
        instances.sort(key=lambda inst: inst.distance_m)
        return FrameTruth(room_type=room_type, instances=tuple(instances))

    def _labels(self, image: U8Array, truth: FrameTruth) -> U8Array:
        """Paint each large, mostly visible box's category on it."""
        pil = Image.fromarray(image, mode="RGB")
        draw = ImageDraw.Draw(pil)
        size = max(9, self.params.height_px // 24)
        font = _font(size)
        for inst in truth.instances:
            x0, y0, x1, y1 = inst.box_px
            if inst.visible_fraction < 0.4 or x1 - x0 < 3 * size or y1 - y0 < 2 * size:
                continue
            text = inst.category
            left, top, right, bottom = draw.textbbox((0, 0), text, font=font)
            tw, th = right - left, bottom - top
            if tw > x1 - x0:
                continue
            tx = (x0 + x1 - tw) // 2
            ty = (y0 + y1 - th) // 2
            r, g, b = category_rgb(inst.category)
            ink = (0, 0, 0) if 0.299 * r + 0.587 * g + 0.114 * b > 140 else (255, 255, 255)
            draw.text((tx - left, ty - top), text, fill=ink, font=font)
        return np.asarray(pil, dtype=np.uint8)


@dataclass(frozen=True)
class _Columns:
    """A box seen in image columns c0:c1: which columns its rays hit, the depths (z) of
    entry and exit, and the image rows of its top and bottom (front face and silhouette)."""

    c0: int
    c1: int
    hit: npt.NDArray[np.bool_]
    z0: F64Array
    z1: F64Array
    top: F64Array
    bot: F64Array
    top_front: F64Array
    bot_front: F64Array


def _box_columns(
    x_m: float,
    y_m: float,
    dir_c: F64Array,
    dir_s: F64Array,
    edges: F64Array,
    base_m: float,
    top_m: float,
    col_cos: F64Array,
    cam_h: float,
    fy: float,
    cy: float,
    c_lo: int,
    c_hi: int,
) -> _Columns | None:
    """The box (footprint ``edges`` from ``base_m`` to ``top_m``) in columns c_lo:c_hi."""
    t_in, t_out = _ray_polygon(x_m, y_m, dir_c[c_lo:c_hi], dir_s[c_lo:c_hi], edges)
    hit = (t_out > _NEAR_M) & (t_in <= t_out)
    cols = np.nonzero(hit)[0]
    if cols.size == 0:
        return None
    a, b = int(cols[0]), int(cols[-1]) + 1
    cc = col_cos[c_lo + a : c_lo + b]
    t0 = np.maximum(t_in[a:b], _NEAR_M)
    t1 = np.maximum(t_out[a:b], t0)
    z0, z1 = t0 * cc, t1 * cc
    top_front = cy - fy * (top_m - cam_h) / z0
    bot_front = cy - fy * (base_m - cam_h) / z0
    top = np.minimum(top_front, cy - fy * (top_m - cam_h) / z1)
    bot = np.maximum(bot_front, cy - fy * (base_m - cam_h) / z1)
    return _Columns(c_lo + a, c_lo + b, hit[a:b], z0, z1, top, bot, top_front, bot_front)


#: Furniture drawn as parts rather than one box (a table is a top on legs).
_TABLES = frozenset({"dining table", "coffee table", "side table", "desk"})
_SEATS = frozenset({"sofa", "arm chair"})


def _parts_of(obj: WorldObject) -> list[tuple[F64Array, float, float]]:
    """The boxes (edges, base, top) that draw ``obj``: tables as a top on four legs,
    chairs and stools as a seat on legs (chairs with a back), beds as a mattress with a
    headboard, sofas and arm chairs as a seat with a back and arms; anything else as its
    box. Parts are laid out in the object's frame (front along ``yaw_rad``)."""
    whole = [(_edges_of(obj.footprint), obj.base_m, obj.top_m)]
    cat = obj.category
    if cat not in _TABLES | _SEATS | {"chair", "stool", "bed"} or len(obj.footprint) != 4:
        return whole
    fx, fy = math.cos(obj.yaw_rad), math.sin(obj.yaw_rad)
    gx, gy = -fy, fx  # to the object's left
    pts = np.array(obj.footprint)
    rel = pts - np.array([obj.x_m, obj.y_m])
    along_f = rel @ np.array([fx, fy])
    along_g = rel @ np.array([gx, gy])
    w0, w1 = float(along_f.min()), float(along_f.max())  # back .. front
    u0, u1 = float(along_g.min()), float(along_g.max())  # right .. left
    depth, width = w1 - w0, u1 - u0
    base, top, h = obj.base_m, obj.top_m, obj.height_m

    def rect(a0: float, a1: float, b0: float, b1: float) -> F64Array:
        corners = [(a0, b0), (a1, b0), (a1, b1), (a0, b1)]
        return _edges_of(
            tuple((obj.x_m + u * gx + w * fx, obj.y_m + u * gy + w * fy) for u, w in corners)
        )

    def legs(bottom: float, under: float) -> list[tuple[F64Array, float, float]]:
        leg = min(0.06, width / 4.0, depth / 4.0)
        inset = min(0.02, leg / 2.0)
        out = []
        for a in (u0 + inset, u1 - inset - leg):
            for b in (w0 + inset, w1 - inset - leg):
                out.append((rect(a, a + leg, b, b + leg), bottom, under))
        return out

    if cat in _TABLES:
        slab = min(0.05, 0.3 * h)
        return [(rect(u0, u1, w0, w1), top - slab, top), *legs(base, top - slab)]
    if cat == "stool":
        slab = min(0.05, 0.3 * h)
        return [(rect(u0, u1, w0, w1), top - slab, top), *legs(base, top - slab)]
    if cat == "chair":
        seat = base + min(0.45, 0.5 * h)
        slab = min(0.05, 0.1 * h)
        back = min(0.06, depth / 5.0)
        return [
            (rect(u0, u1, w0, w1), seat - slab, seat),
            (rect(u0, u1, w0, w0 + back), seat, top),
            *legs(base, seat - slab),
        ]
    if cat == "bed":
        mattress = base + min(0.55, h)
        head = min(0.08, depth / 5.0)
        return [
            (rect(u0, u1, w0 + head, w1), base, mattress),
            (rect(u0, u1, w0, w0 + head), base, top),
        ]
    # Sofas and arm chairs.
    seat = base + min(0.45, 0.6 * h)
    back = min(0.2, depth / 3.0)
    arm = min(0.15, width / 6.0)
    arm_top = base + min(0.65, 0.8 * h)
    return [
        (rect(u0 + arm, u1 - arm, w0 + back, w1), base, seat),
        (rect(u0, u1, w0, w0 + back), base, top),
        (rect(u0, u0 + arm, w0 + back, w1), base, arm_top),
        (rect(u1 - arm, u1, w0 + back, w1), base, arm_top),
    ]


def _pack_polygons(
    polygons: list[tuple[F64Array, float, float]],
) -> tuple[F64Array, npt.NDArray[np.intp], F64Array, F64Array]:
    """Boxes (edges, base, top) as one edge array, the first edge of each box (and the
    end), and the bases and tops (the arguments of :func:`_object_pass`)."""
    edges = np.ascontiguousarray(np.concatenate([e for e, _, _ in polygons], axis=0))
    sizes = [e.shape[0] for e, _, _ in polygons]
    starts = np.concatenate([[0], np.cumsum(sizes)]).astype(np.intp)
    bases = np.array([b for _, b, _ in polygons], dtype=np.float64)
    tops = np.array([t for _, _, t in polygons], dtype=np.float64)
    return edges, starts, bases, tops


def _edges_of(footprint: tuple[tuple[float, float], ...]) -> F64Array:
    """(E, 4) edges (ax, ay, bx, by) of a convex polygon, counter-clockwise."""
    pts = list(footprint)
    area2 = sum(
        pts[i][0] * pts[(i + 1) % len(pts)][1] - pts[(i + 1) % len(pts)][0] * pts[i][1]
        for i in range(len(pts))
    )
    if area2 < 0:
        pts.reverse()
    return np.array(
        [(*pts[i], *pts[(i + 1) % len(pts)]) for i in range(len(pts))], dtype=np.float64
    )


def _ray_polygon(
    x_m: float, y_m: float, dir_c: F64Array, dir_s: F64Array, edges: F64Array
) -> tuple[F64Array, F64Array]:
    """Entry and exit distances of rays from (x, y) through a convex counter-clockwise
    polygon (Cyrus-Beck), all edges at once; t_in > t_out where a ray misses."""
    # Outward normals of the counter-clockwise edges.
    nx = edges[:, 3] - edges[:, 1]
    ny = edges[:, 0] - edges[:, 2]
    num = nx * (edges[:, 0] - x_m) + ny * (edges[:, 1] - y_m)  # (E,)
    den = nx[:, None] * dir_c[None, :] + ny[:, None] * dir_s[None, :]  # (E, W)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num[:, None] / den
    t_in: F64Array = np.where(den < -1e-12, t, -np.inf).max(axis=0)
    t_out: F64Array = np.where(den > 1e-12, t, np.inf).min(axis=0)
    # A ray parallel to an edge and outside it misses.
    outside = ((np.abs(den) <= 1e-12) & (num[:, None] < 0)).any(axis=0)
    t_out = np.where(outside, -np.inf, t_out)
    return t_in, t_out


def _object_pass(
    x_m: float,
    y_m: float,
    dir_c: F64Array,
    dir_s: F64Array,
    col_cos: F64Array,
    v: F64Array,
    lo: int,
    hi: int,
    edges: F64Array,
    start: npt.NDArray[np.intp],
    base: F64Array,
    top: F64Array,
    cam_h: float,
    fy: float,
    cy: float,
    standing: bool,
    wall_z: F64Array,
    depth: F64Array,
    object_index: npt.NDArray[np.int32],
    index: int,
    out_top: F64Array,
    out_bot: F64Array,
    out_hit: npt.NDArray[np.bool_],
    out_span: npt.NDArray[np.intp],
) -> int:
    """One object of :meth:`Camera._draw_objects` in scalar loops, with the arithmetic
    of :func:`_box_columns`, :func:`_ray_polygon` and :meth:`Camera._draw_part`, operation
    for operation (compiled by numba; depth and object index only, no pixels).

    Polygon 0 of ``edges`` (rows ``start[k]:start[k + 1]``, from ``base[k]`` to
    ``top[k]``) is the whole box, traced in columns lo:hi; the others are the parts,
    drawn in the whole box's columns and rows. Returns the silhouette's pixel count in
    view, or -1 when the object is skipped (no column hits it, the wall hides it, no
    row). The whole box's columns c0:c1 and rows r0:r1 go to ``out_span``, its rows of
    top and bottom and its hit columns to ``out_top``, ``out_bot``, ``out_hit`` (at
    c0:c1)."""
    n_rows = depth.shape[0]
    t_in = np.empty(hi - lo)
    t_out = np.empty(hi - lo)
    c0 = c1 = r0 = r1 = 0
    union = np.zeros((0, 0), dtype=np.bool_)
    for k in range(base.shape[0]):
        clo, chi = (lo, hi) if k == 0 else (c0, c1)
        # Entry and exit distances of the column rays (Cyrus-Beck, _ray_polygon).
        for j in range(clo, chi):
            dc, ds = dir_c[j], dir_s[j]
            tin = -np.inf
            tout = np.inf
            outside = False
            for e in range(start[k], start[k + 1]):
                nx = edges[e, 3] - edges[e, 1]
                ny = edges[e, 0] - edges[e, 2]
                num = nx * (edges[e, 0] - x_m) + ny * (edges[e, 1] - y_m)
                den = nx * dc + ny * ds
                if den < -1e-12:
                    tin = max(tin, num / den)
                elif den > 1e-12:
                    tout = min(tout, num / den)
                elif abs(den) <= 1e-12 and num < 0:
                    outside = True  # parallel to the edge and outside it: a miss
            t_in[j - clo] = tin
            t_out[j - clo] = -np.inf if outside else tout
        k_top = fy * (top[k] - cam_h)
        k_base = fy * (base[k] - cam_h)
        if k == 0:
            a = b = -1
            for j in range(chi - clo):
                if t_out[j] > _NEAR_M and t_in[j] <= t_out[j]:
                    if a < 0:
                        a = j
                    b = j + 1
            if a < 0:
                return -1
            c0, c1 = lo + a, lo + b
            hidden = True
            top_min = np.inf
            bot_max = -np.inf
            for j in range(c0, c1):
                tin, tout = t_in[j - lo], t_out[j - lo]
                hit = tout > _NEAR_M and tin <= tout
                cc = col_cos[j]
                t0 = max(tin, _NEAR_M)
                t1 = max(tout, t0)
                z0, z1 = t0 * cc, t1 * cc
                top_front = cy - k_top / z0
                bot_front = cy - k_base / z0
                row_top = min(top_front, cy - k_top / z1)
                row_bot = max(bot_front, cy - k_base / z1)
                out_top[j], out_bot[j], out_hit[j] = row_top, row_bot, hit
                if hit:
                    if not z0 >= wall_z[j]:
                        hidden = False
                    top_min = min(top_min, row_top)
                    bot_max = max(bot_max, row_bot)
            if standing and hidden:
                return -1
            r0 = int(min(max(np.floor(top_min - 0.5), 0.0), float(n_rows)))
            r1 = int(min(max(np.ceil(bot_max + 0.5), 0.0), float(n_rows)))
            out_span[0], out_span[1], out_span[2], out_span[3] = c0, c1, r0, r1
            if r1 <= r0:
                return -1
            union = np.zeros((r1 - r0, c1 - c0), dtype=np.bool_)
            continue
        # A part (_draw_part): its front face, or its top or bottom plane where it shows.
        k_top_plane = fy * (cam_h - top[k])
        k_bot_plane = fy * (base[k] - cam_h)
        for j in range(c0, c1):
            tin, tout = t_in[j - c0], t_out[j - c0]
            if not (tout > _NEAR_M and tin <= tout):
                continue
            cc = col_cos[j]
            t0 = max(tin, _NEAR_M)
            t1 = max(tout, t0)
            z0, z1 = t0 * cc, t1 * cc
            top_front = cy - k_top / z0
            bot_front = cy - k_base / z0
            row_top = min(top_front, cy - k_top / z1)
            row_bot = max(bot_front, cy - k_base / z1)
            for r in range(r0, r1):
                vv = v[r]
                if not (vv >= row_top and vv < row_bot):
                    continue
                union[r - r0, j - c0] = True
                z = z0
                if top[k] < cam_h and vv < top_front:
                    z = min(max(k_top_plane / (vv - cy), z0), z1)
                if base[k] > cam_h and vv >= bot_front:
                    z = min(max(k_bot_plane / (cy - vv), z0), z1)
                if z < depth[r, j]:
                    depth[r, j] = z
                    object_index[r, j] = index
    n_in = 0
    for r in range(r1 - r0):
        for j in range(c1 - c0):
            n_in += union[r, j]
    return n_in


def _truth_pass(
    object_index: npt.NDArray[np.int32],
    depth: F64Array,
    col_cos: F64Array,
    count: npt.NDArray[np.intp],
    box: npt.NDArray[np.intp],
    nearest: F64Array,
) -> None:
    """Per object index: its pixels (``count``), their box (min column, min row, max
    column, max row) and the least planar range depth / column cosine (``nearest``)."""
    rows, cols = object_index.shape
    for r in range(rows):
        for c in range(cols):
            i = object_index[r, c]
            if i < 0:
                continue
            if count[i] == 0:
                box[i, 0] = box[i, 2] = c
                box[i, 1] = box[i, 3] = r
            else:
                box[i, 0] = min(box[i, 0], c)
                box[i, 2] = max(box[i, 2], c)
                box[i, 3] = r  # rows come in order
            count[i] += 1
            distance = depth[r, c] / col_cos[c]
            if distance < nearest[i]:
                nearest[i] = distance


def _background_pass(
    v: F64Array,
    z_ceil: F64Array,
    z_wall: F64Array,
    top_row: F64Array,
    bot_row: F64Array,
    r_floor: int,
    z_floor: F64Array,
    depth: F64Array,
) -> None:
    """Fill ``depth`` (H, W) as :meth:`Camera.render` does before the objects: the wall's
    depth where row v lies in [top_row, bot_row) of its column, the floor's below it (rows
    from ``r_floor``), else the ceiling's."""
    rows, cols = depth.shape
    for r in range(rows):
        vv = v[r]
        for c in range(cols):
            if vv >= top_row[c] and vv < bot_row[c]:
                depth[r, c] = z_wall[c]
            elif r >= r_floor and vv >= bot_row[c]:
                depth[r, c] = z_floor[r - r_floor]
            else:
                depth[r, c] = z_ceil[r]

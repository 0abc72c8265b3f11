"""The rendered camera frame and its depth against the ground truth."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest
from PIL import Image

from common.world.fixtures import box_object, one_room_house, two_room_house
from common.world.frame_truth import decode_truth
from common.world.params import CameraParams
from services.sim_bridge.camera import Camera, category_rgb, intrinsics_of

PARAMS = CameraParams(draw_labels=False)


def _fridge_room() -> Camera:
    # A fridge whose front face is at x = 4.0, 2.0 m ahead of the camera at (2, 2).
    fridge = box_object("Fridge|1|0", "fridge", 4.0, 1.6, 4.7, 2.4, 1.8)
    return Camera(one_room_house(width_m=6.0, objects=(fridge,)), PARAMS)


def test_intrinsics_from_fov() -> None:
    k = intrinsics_of(PARAMS)
    assert (k.width_px, k.height_px) == (320, 240)
    assert k.fx_px == pytest.approx(160.0 / math.tan(math.radians(79.0) / 2.0))
    assert (k.cx_px, k.cy_px) == (160.0, 120.0)


def test_depth_row_matches_known_wall() -> None:
    # Room [0, 4]^2, east face at x = 3.95; camera at (2, 2) facing +x: depth (z along the
    # axis) is 1.95 in every column that sees the east wall.
    cam = Camera(one_room_house(), PARAMS)
    frame = cam.render(2.0, 2.0, 0.0)
    row = cam.depth_row(frame)
    assert row.shape == (320,) and row.dtype == np.float32
    np.testing.assert_allclose(row[40:280], 1.95, atol=1e-3)
    assert frame.depth_m.shape == (240, 320)
    # The wall's foot is where the floor plane meets z = 1.95.
    k = cam.intrinsics
    foot = k.cy_px + k.fy_px * PARAMS.height_m / 1.95
    col = frame.depth_m[:, 160]
    assert col[int(foot) + 2] < 1.95  # floor, nearer
    assert col[int(foot) - 2] == pytest.approx(1.95, abs=1e-3)


def test_known_object_in_frame_and_truth() -> None:
    cam = _fridge_room()
    frame = cam.render(2.0, 2.0, 0.0)
    truth = frame.truth
    assert truth.room_type == "living room"
    (inst,) = truth.instances
    assert inst.category == "fridge" and inst.instance_id == "Fridge|1|0"
    assert inst.visible_fraction == pytest.approx(1.0)
    # The nearest visible point is the centre of the front face, 2.0 m ahead.
    assert inst.distance_m == pytest.approx(2.0, abs=0.01)
    k = cam.intrinsics
    x0, y0, x1, y1 = inst.box_px
    # Horizontal extent: y in [1.6, 2.4] at 2 m projects to cx -+ 0.2 fx.
    assert x0 == pytest.approx(k.cx_px - 0.2 * k.fx_px, abs=1.5)
    assert x1 == pytest.approx(k.cx_px + 0.2 * k.fx_px, abs=1.5)
    # Vertical extent: the top (1.8 m) and the foot (0 m) seen from 0.9 m at 2 m.
    assert y0 == pytest.approx(k.cy_px - k.fy_px * 0.9 / 2.0, abs=1.5)
    assert y1 == pytest.approx(k.cy_px + k.fy_px * 0.9 / 2.0, abs=1.5)
    # Depth at the box centre is the front face; its colour is the fridge's.
    cy, cx = (y0 + y1) // 2, (x0 + x1) // 2
    assert frame.depth_m[cy, cx] == pytest.approx(2.0, abs=0.01)
    assert frame.object_index[cy, cx] == 0
    pixel = frame.rgb[cy, cx].astype(float)
    ref = np.array(category_rgb("fridge"), dtype=float)
    assert np.linalg.norm(pixel - ref) < 40.0


def test_object_behind_wall_is_not_visible() -> None:
    cam = Camera(two_room_house(), PARAMS)
    house = cam.house
    # From the start, looking straight at the kitchen through the shared wall.
    fx, fy = house.objects_of("fridge")[0].x_m, house.objects_of("fridge")[0].y_m
    yaw = math.atan2(fy - house.start.y_m, fx - house.start.x_m)
    frame = cam.render(house.start.x_m, house.start.y_m, yaw)
    assert "fridge" not in {i.category for i in frame.truth.instances}
    # From inside the kitchen it is in view.
    frame = cam.render(6.3, 2.5, -0.9)
    assert "fridge" in {i.category for i in frame.truth.instances}


def test_partial_occlusion_lowers_visible_fraction() -> None:
    # A low table in front of a tall fridge hides the fridge's lower part.
    fridge = box_object("Fridge|1|0", "fridge", 5.0, 1.6, 5.7, 2.4, 1.8)
    table = box_object("CoffeeTable|1|1", "coffee table", 3.6, 1.5, 4.1, 2.5, 0.6)
    cam = Camera(one_room_house(width_m=7.0, objects=(fridge, table)), PARAMS)
    frame = cam.render(2.0, 2.0, 0.0)
    by_cat = {i.category: i for i in frame.truth.instances}
    assert by_cat["coffee table"].visible_fraction == pytest.approx(1.0)
    assert 0.2 < by_cat["fridge"].visible_fraction < 0.95
    assert by_cat["fridge"].distance_m == pytest.approx(3.0, abs=0.02)


def test_png_carries_the_truth() -> None:
    cam = _fridge_room()
    frame = cam.render(2.0, 2.0, 0.0)
    png = cam.encode(frame)
    with Image.open(io.BytesIO(png)) as image:
        assert image.size == (320, 240) and image.mode == "RGB"
        np.testing.assert_array_equal(np.asarray(image), frame.rgb)
    assert decode_truth(png) == frame.truth


def test_category_colours_are_stable_and_distinct() -> None:
    assert category_rgb("washing machine") == category_rgb("washing machine")
    assert category_rgb("some new thing") == category_rgb("some new thing")
    assert category_rgb("sofa") != category_rgb("bed")


def test_labels_do_not_change_the_truth() -> None:
    fridge = box_object("Fridge|1|0", "fridge", 4.0, 1.6, 4.7, 2.4, 1.8)
    house = one_room_house(width_m=6.0, objects=(fridge,))
    plain = Camera(house, PARAMS).render(2.0, 2.0, 0.0)
    labelled = Camera(house, CameraParams(draw_labels=True)).render(2.0, 2.0, 0.0)
    assert plain.truth == labelled.truth
    assert not np.array_equal(plain.rgb, labelled.rgb)


def test_truncated_object_has_a_lower_visible_fraction() -> None:
    # The fridge ahead, then turned so that about half of it leaves the image on the left.
    cam = _fridge_room()
    whole = cam.render(2.0, 2.0, 0.0).truth.instances[0]
    assert whole.visible_fraction == pytest.approx(1.0)
    half_fov = math.radians(PARAMS.hfov_deg) / 2.0
    # The fridge's centre (straight ahead) on the left border of the image.
    turned = cam.render(2.0, 2.0, -half_fov).truth.instances
    (inst,) = turned
    assert inst.box_px[0] == 0
    assert 0.3 < inst.visible_fraction < 0.7

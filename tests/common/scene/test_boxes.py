"""Qwen's smart_resize and box conversions between model and image pixels."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from common.scene.boxes import from_image_px, smart_resize, to_image_px


@pytest.mark.parametrize(
    ("h", "w", "expected"),
    [
        (240, 320, (252, 308)),  # 8.57 -> 9 * 28, 11.43 -> 11 * 28
        (480, 640, (476, 644)),
        (28, 28, (56, 56)),  # below min_pixels 3136: scaled up
        (10, 10, (56, 56)),
    ],
)
def test_smart_resize_examples(h: int, w: int, expected: tuple[int, int]) -> None:
    assert smart_resize(h, w) == expected


def test_smart_resize_caps_the_area() -> None:
    h, w = smart_resize(4000, 6000, max_pixels=1280 * 28 * 28)
    assert h % 28 == 0 and w % 28 == 0
    assert h * w <= 1280 * 28 * 28
    assert abs(w / h - 1.5) < 0.05


def test_smart_resize_rejects_extreme_aspect() -> None:
    with pytest.raises(ValueError):
        smart_resize(1, 500)


@given(
    st.integers(min_value=40, max_value=2000),
    st.integers(min_value=40, max_value=2000),
)
def test_smart_resize_properties(h: int, w: int) -> None:
    hb, wb = smart_resize(h, w)
    assert hb % 28 == 0 and wb % 28 == 0
    assert 4 * 28 * 28 <= hb * wb <= 16384 * 28 * 28


@pytest.mark.parametrize("mode", ["pixels", "norm1000"])
def test_round_trip(mode: str) -> None:
    box = (30.0, 110.0, 150.0, 220.0)
    model = from_image_px(box, mode, 320, 240)  # type: ignore[arg-type]
    back = to_image_px(model, mode, 320, 240)  # type: ignore[arg-type]
    for a, b in zip(back, box, strict=True):
        assert a == pytest.approx(b, abs=1.2)


def test_norm1000_values_and_clipping() -> None:
    assert to_image_px((0, 0, 1000, 1000), "norm1000", 320, 240) == (0.0, 0.0, 320.0, 240.0)
    assert to_image_px((500, 500, 1200, -5), "norm1000", 320, 240) == (160.0, 0.0, 320.0, 120.0)
    assert from_image_px((160, 120, 320, 240), "norm1000", 320, 240) == (500, 500, 1000, 1000)

"""The size prior (common/scene/sizes.py): medians of the asset library, per category."""

from __future__ import annotations

import pytest

from common.scene.sizes import typical_sizes


def test_every_mission_category_has_a_size_long_side_first() -> None:
    sizes = typical_sizes()
    for category in ("fridge", "bed", "sofa", "desk", "garbage can", "shelving unit", "toilet"):
        long_m, short_m = sizes[category]
        assert 0.05 < short_m <= long_m < 4.0
    assert sizes["bed"][1] > sizes["garbage can"][0]  # a bed's short side beats a bin


def test_sizes_are_the_asset_library_medians() -> None:
    from common.world.house import category_words
    from common.world.procthor import asset_sizes

    fridges = sorted(
        min(w, d) for t, (w, _, d) in asset_sizes().values() if category_words(t) == "fridge"
    )
    n = len(fridges)
    median = fridges[n // 2] if n % 2 else (fridges[n // 2 - 1] + fridges[n // 2]) / 2
    assert typical_sizes()["fridge"][1] == pytest.approx(median)

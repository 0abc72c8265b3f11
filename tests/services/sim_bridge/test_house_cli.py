"""``coexplore house show`` and ``house frame`` write images."""

from __future__ import annotations

from pathlib import Path

from PIL import Image

from common.world.frame_truth import decode_truth
from services.sim_bridge.house_cli import main


def test_show_writes_a_png(tmp_path: Path) -> None:
    out = tmp_path / "house.png"
    assert main(["show", "--house", "two_room", "--png", str(out)]) == 0
    with Image.open(out) as image:
        assert image.width > 300 and image.height > 200


def test_frame_looks_at_a_category(tmp_path: Path) -> None:
    out = tmp_path / "frame.png"
    assert main(["frame", "--house", "two_room", "--look-at", "fridge", "--png", str(out)]) == 0
    truth = decode_truth(out.read_bytes())
    assert "fridge" in {i.category for i in truth.instances}
    assert truth.room_type == "kitchen"


def test_unknown_house_fails_cleanly(tmp_path: Path) -> None:
    assert main(["show", "--house", "nowhere", "--png", str(tmp_path / "x.png")]) == 1
    assert (
        main(
            [
                "frame",
                "--house",
                "two_room",
                "--look-at",
                "unicorn",
                "--png",
                str(tmp_path / "y.png"),
            ]
        )
        == 1
    )

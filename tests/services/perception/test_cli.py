"""``coexplore vlm probe`` against the stub server."""

from __future__ import annotations

from pathlib import Path

import pytest
from PIL import Image

from common.scene.params import VlmStubParams
from common.world.frame_truth import decode_truth
from services.perception import cli
from services.vlm_stub import server


def test_bundled_frame_carries_truth() -> None:
    image, media_type = cli.probe_frame()
    assert media_type == "image/png"
    truth = decode_truth(image)
    assert truth.room_type == "living room"
    assert {i.category for i in truth.instances} >= {"sofa", "television"}


async def test_probe_prints_the_answer(capsys: pytest.CaptureFixture[str]) -> None:
    stub = await server.start(VlmStubParams(port=0, room_confusion_rate=0.0))
    try:
        args = cli._parser().parse_args(["probe", "--url", stub.url, "--raw"])
        code = await cli._probe(args)
    finally:
        await stub.stop()
    out = capsys.readouterr().out
    assert code == 0
    assert "server models: qwen-vl-stub" in out
    assert "room type 'living room'" in out
    assert "L_rel(fridge)" in out and "kitchen" in out
    assert "raw answer:" in out


async def test_probe_with_an_image_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = tmp_path / "frame.jpg"
    Image.new("RGB", (64, 48), (10, 20, 30)).save(path, format="JPEG")
    stub = await server.start(VlmStubParams(port=0))
    try:
        args = cli._parser().parse_args(["probe", "--url", stub.url, "--image", str(path)])
        code = await cli._probe(args)
    finally:
        await stub.stop()
    out = capsys.readouterr().out
    assert code == 0
    assert "64x48 image/jpeg" in out and "0 objects" in out


async def test_probe_unreachable_server_fails(capsys: pytest.CaptureFixture[str]) -> None:
    args = cli._parser().parse_args(["probe", "--url", "http://127.0.0.1:9/v1", "--timeout-s", "2"])
    assert await cli._probe(args) == 1
    assert "FAILED" in capsys.readouterr().out


def test_main_rejects_unreadable_image(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "x.png"
    bad.write_bytes(b"not an image")
    assert cli.main(["probe", "--url", "http://127.0.0.1:9/v1", "--image", str(bad)]) == 2
    assert "coexplore vlm probe" in capsys.readouterr().err

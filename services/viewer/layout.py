"""The Foxglove layout of the view (``deploy/foxglove_layout.json``), built with the SDK's
layout types: a 3D panel in the map frame seen from above (grid shaded free / unknown /
occupied, the inflated band, frontiers, forbidden regions, scene graph, true objects,
plan, trajectory, path, scan, pose), the camera image with the VLM's boxes, the mission
state and its log.

``python -m services.viewer.layout [--out FILE]`` writes it (the checked-in file is this
module's output; a test keeps them equal). Import it in Foxglove: Layouts → Import.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

import foxglove.layouts as fl

from services.viewer import topics

DEFAULT_PATH = Path(__file__).resolve().parents[2] / "deploy" / "foxglove_layout.json"


def _scene_topics() -> dict[str, Any]:
    settings: dict[str, Any] = {
        topics.GRID.name: fl.BaseRendererGridTopicSettings(
            visible=True,
            color_mode="gradient",
            color_field="shade",
            gradient=("#000000ff", "#ffffffff"),
            min_value=0,
            max_value=255,
            draw_behind=True,
        ),
        topics.INFLATED.name: fl.BaseRendererGridTopicSettings(
            visible=True,
            color_mode="gradient",
            color_field="inflated",
            gradient=("#ff40ff00", "#ff40ff66"),
            min_value=0,
            max_value=1,
        ),
        topics.POSE.name: fl.BaseRendererPoseTopicSettings(
            visible=True, type="arrow", color="#ff4040ff"
        ),
        topics.TRAJECTORY.name: fl.BaseRendererPosesTopicSettings(
            visible=True, type="line", line_width=0.04, gradient=("#ffb000ff", "#ffb000ff")
        ),
        topics.PATH.name: fl.BaseRendererPosesTopicSettings(
            visible=True, type="line", line_width=0.03, gradient=("#ffffffff", "#ffffffff")
        ),
        topics.SCAN.name: fl.BaseRendererLaserScanTopicSettings(
            visible=True, color_mode="flat", flat_color="#ff3030ff"
        ),
    }
    for t in topics.TOPICS:
        if t.schema == "foxglove.SceneUpdate":
            settings[t.name] = fl.BaseRendererSceneUpdateTopicSettings(visible=True)
    return settings


def build_layout() -> fl.Layout:
    scene = fl.ThreeDeePanel(
        title="map",
        config=fl.ThreeDeeConfig(
            follow_tf=topics.FRAME_ID,
            fixed_frame=topics.FRAME_ID,
            follow_mode="follow-none",
            camera_state=fl.ThreeDeeCameraState(perspective=False, distance=16.0, phi=0.0),
            topics=_scene_topics(),
        ),
    )
    camera = fl.ImagePanel(
        title="camera and the VLM's boxes",
        config=fl.ImageConfig(
            image_mode=fl.ImageModeConfig(
                image_topic=topics.IMAGE.name,
                annotations={topics.DETECTIONS.name: fl.ImageAnnotationSettings(visible=True)},
            )
        ),
    )
    mission = fl.RawMessagesPanel(
        title="mission", config=fl.RawMessagesConfig(topic_path=topics.MISSION.name)
    )
    story = fl.LogPanel(
        title="mission log", config=fl.LogConfig(topic_to_render=topics.MISSION_LOG.name)
    )
    right = fl.SplitContainer(
        direction="column",
        items=[
            fl.SplitItem(proportion=2, content=camera),
            fl.SplitItem(proportion=1.2, content=mission),
            fl.SplitItem(proportion=1, content=story),
        ],
    )
    return fl.Layout(
        content=fl.SplitContainer(
            direction="row",
            items=[fl.SplitItem(proportion=1.6, content=scene), fl.SplitItem(content=right)],
        )
    )


def layout_json() -> str:
    """The layout file's text (indented, stable)."""
    return json.dumps(json.loads(build_layout().to_json()), indent=2, sort_keys=True) + "\n"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m services.viewer.layout")
    parser.add_argument("--out", type=Path, default=DEFAULT_PATH, help=f"default {DEFAULT_PATH}")
    args = parser.parse_args(sys.argv[1:] if argv is None else argv)
    args.out.write_text(layout_json())
    print(args.out)
    return 0


if __name__ == "__main__":
    sys.exit(main())

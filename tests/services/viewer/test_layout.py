"""deploy/foxglove_layout.json is what services/viewer/layout.py builds, and it shows only
channels the view has."""

from __future__ import annotations

import json
from typing import Any

from services.viewer import topics
from services.viewer.layout import DEFAULT_PATH, layout_json


def _strings(node: Any) -> list[str]:
    if isinstance(node, str):
        return [node]
    if isinstance(node, dict):
        return [s for k, v in node.items() for s in [k, *_strings(v)]]
    if isinstance(node, list):
        return [s for item in node for s in _strings(item)]
    return []


def test_checked_in_layout_is_the_generated_one() -> None:
    assert DEFAULT_PATH.read_text() == layout_json(), "run python -m services.viewer.layout"


def test_layout_names_only_channels_of_the_view_and_shows_them_all() -> None:
    layout = json.loads(layout_json())
    named = {s for s in _strings(layout) if s.startswith("/")}
    known = {t.name for t in topics.TOPICS}
    assert named <= known
    assert named == known  # every channel has its place
    panels = {s for s in _strings(layout) if s in ("ThreeDee", "Image", "RawMessages", "Log")}
    assert panels == {"ThreeDee", "Image", "RawMessages", "Log"}

"""The two questions perception asks a VLM, as JSON schemas and prompts (paper §IV-A).

- per keyframe: the room type of the image and the household objects in view, each with
  a box (``bbox_2d``, Qwen's grounding key) and a confidence;
- before the mission: the related categories L_rel of a mission category (text only).

The schemas go to the server as structured-output constraints; the VLM stub answers the
same prompts, so both sides take them from here.
"""

from __future__ import annotations

import re
from typing import Any

KEYFRAME_SCHEMA_NAME = "keyframe_analysis"
RELATED_SCHEMA_NAME = "related_categories"


def keyframe_schema(max_objects: int = 30) -> dict[str, Any]:
    """JSON schema of the keyframe answer."""
    return {
        "type": "object",
        "properties": {
            "room_type": {"type": "string"},
            "objects": {
                "type": "array",
                "maxItems": max_objects,
                "items": {
                    "type": "object",
                    "properties": {
                        "label": {"type": "string"},
                        "bbox_2d": {
                            "type": "array",
                            "items": {"type": "number"},
                            "minItems": 4,
                            "maxItems": 4,
                        },
                        "confidence": {"type": "number", "minimum": 0, "maximum": 1},
                    },
                    "required": ["label", "bbox_2d", "confidence"],
                    "additionalProperties": False,
                },
            },
        },
        "required": ["room_type", "objects"],
        "additionalProperties": False,
    }


def related_schema(max_related: int = 8) -> dict[str, Any]:
    """JSON schema of the L_rel answer."""
    return {
        "type": "object",
        "properties": {
            "related": {"type": "array", "items": {"type": "string"}, "maxItems": max_related},
        },
        "required": ["related"],
        "additionalProperties": False,
    }


SYSTEM_PROMPT = (
    "You are the perception module of a household robot. Answer only with JSON that "
    "follows the requested schema."
)


def keyframe_prompt(box_hint: str, max_objects: int = 30) -> str:
    """The per-keyframe question; ``box_hint`` says which coordinates boxes use."""
    return (
        "Look at this image from the robot's camera. What type of room is it (for example "
        "kitchen, living room, bedroom, bathroom)? List the household objects and furniture "
        f'you can see, at most {max_objects}, each as a short common noun ("label"), its '
        f'bounding box "bbox_2d" as [x1, y1, x2, y2] {box_hint}, and your confidence '
        "between 0 and 1 that the object is really there. Do not list walls, floors, "
        "doors or windows. Answer as JSON: "
        '{"room_type": "...", "objects": [{"label": "...", "bbox_2d": [x1, y1, x2, y2], '
        '"confidence": 0.9}]}'
    )


BOX_HINTS = {
    "pixels": "in pixels of the image",
    "norm1000": "in coordinates normalised to 0-1000 across the image width and height",
}


def related_prompt(category: str, max_related: int = 8) -> str:
    """The L_rel question for one mission category."""
    return (
        f'A robot must find a "{category}" in an unknown house. List at most {max_related} '
        "room types and other household objects that are usually found near it, most "
        'related first, so the robot knows where to look. Category: "'
        f'{category}". Answer as JSON: {{"related": ["...", "..."]}}'
    )


_RELATED_CATEGORY = re.compile(r'Category:\s*"([^"]+)"')


def parse_related_category(prompt: str) -> str | None:
    """The category an L_rel prompt asks about (``None`` if it is not one)."""
    match = _RELATED_CATEGORY.search(prompt)
    return match.group(1).strip() if match else None

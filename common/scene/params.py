"""Parameters of perception, the VLM client and the VLM stub (paper §IV-A, §V "Semantic layers")."""

from __future__ import annotations

from pydantic import BaseModel, ConfigDict


class PerceptionParams(BaseModel):
    """Keyframes, detection threshold and fusion radii from paper §V."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    keyframe_translation_m: float = 0.15
    keyframe_rotation_deg: float = 10.0
    keyframe_min_period_s: float = 0.3
    min_confidence: float = 0.65
    merge_radius_m: float = 2.5
    room_cluster_radius_m: float = 3.0
    object_room_radius_m: float = 2.5


class VlmParams(BaseModel):
    """Client of an OpenAI-compatible chat-completions server (vLLM, llama.cpp, Ollama, SGLang)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    url: str = "http://127.0.0.1:8901/v1"
    model: str = "qwen-vl-stub"
    api_key: str | None = None
    timeout_s: float = 30.0
    retries: int = 2
    concurrency: int = 2


class VlmStubParams(BaseModel):
    """The stub server's seeded error model (services/vlm_stub)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    host: str = "127.0.0.1"
    port: int = 8901
    seed: int = 0

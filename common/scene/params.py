"""Parameters of perception, the VLM client and the VLM stub (paper §IV-A, §V "Semantic layers")."""

from __future__ import annotations

from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, SecretStr, model_validator

#: How the server's model writes box coordinates.
#: ``"pixels"``: absolute pixels of the image as the server resized it (Qwen2.5-VL, whose
#: processor resizes with ``smart_resize`` to multiples of 28 within min/max pixels);
#: ``"norm1000"``: 0-1000 relative to the image (Qwen3-VL and later).
BoxMode = Literal["pixels", "norm1000"]

#: Which dialect of structured output the server understands (all take ``response_format``
#: ``json_schema`` in recent versions; the variants add what older releases need).
ServerKind = Literal["openai", "vllm", "llamacpp", "ollama", "sglang"]


class PerceptionParams(BaseModel):
    """Keyframes, detection threshold and fusion radii from paper §V "Semantic layers"."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: A frame is a keyframe after the robot moved this far since the last keyframe [m].
    keyframe_translation_m: float = Field(default=0.15, gt=0)
    #: ... or turned this much [deg].
    keyframe_rotation_deg: float = Field(default=10.0, gt=0)
    #: ... and never sooner than this after the previous keyframe [s].
    keyframe_min_period_s: float = Field(default=0.3, ge=0)
    #: Detections below this VLM confidence are discarded.
    min_confidence: float = Field(default=0.65, ge=0, le=1)
    #: A detection merges into a prototype of its category within this distance [m].
    merge_radius_m: float = Field(default=2.5, gt=0)
    #: Keyframes of one room type within this distance form one room [m].
    room_cluster_radius_m: float = Field(default=3.0, gt=0)
    #: An object belongs to the room with most keyframes within this distance [m].
    object_room_radius_m: float = Field(default=2.5, gt=0)
    #: Beyond the paper, against the VLM's room confusions: a room is published once it
    #: has this many keyframes and holds this share of the keyframes around its centre
    #: (1 and 0 give the paper's rule).
    min_room_keyframes: int = Field(default=2, ge=1)
    min_room_share: float = Field(default=0.25, ge=0, le=1)
    #: Depth values outside [min, max] are not measurements (no return, self-occlusion) [m].
    depth_min_m: float = Field(default=0.1, ge=0)
    depth_max_m: float = Field(default=10.0, gt=0)
    #: Fraction of the box (centred, per side) whose depth values are used: the median of
    #: the inner part of a box is less often the wall behind a thin object.
    depth_box_inner_fraction: float = Field(default=1.0, gt=0, le=1)
    #: The object's footprint estimate (§III "proximity of the associated object"): the
    #: box is sampled at this many columns across its inner ``footprint_inner_fraction``;
    #: a column whose depth is within ``footprint_depth_tolerance_m`` of the box's depth
    #: gives a surface point; a prototype's footprint is the convex hull of its surface
    #: points within ``footprint_max_radius_m`` of its position.
    footprint_columns: int = Field(default=7, ge=1)
    footprint_inner_fraction: float = Field(default=0.8, gt=0, le=1)
    footprint_depth_tolerance_m: float = Field(default=0.5, gt=0)
    footprint_max_radius_m: float = Field(default=1.5, gt=0)
    #: Other detections of the frame (``common/scene/projection.py``): a box's depth is
    #: taken beside the other boxes when enough of it lies there, and its columns that show
    #: a detection standing in front give no surface point: one at least
    #: ``footprint_occluder_gap_m`` nearer [m] whose box covers at least
    #: ``footprint_occluder_overlap`` of the box's height. False: every box on its own.
    footprint_occluders: bool = True
    footprint_occluder_gap_m: float = Field(default=0.15, gt=0)
    footprint_occluder_overlap: float = Field(default=0.25, gt=0, le=1)
    #: Mapped objects in a box (``common/scene/fusion.py``): a surface point within
    #: ``footprint_mapped_tolerance_m`` [m] of the footprint of a prototype of another
    #: category seen at least ``footprint_mapped_min_seen`` times is that object's (it was
    #: not detected in this frame but is in the graph), unless the prototype stands in
    #: that footprint (with ``footprint_occluders`` only). False: only the frame's own
    #: boxes.
    footprint_mapped_occluders: bool = True
    footprint_mapped_min_seen: int = Field(default=2, ge=1)
    footprint_mapped_tolerance_m: float = Field(default=0.1, ge=0)
    #: Only views whose detection projected this close [m] to the median of the views
    #: shape the footprint (``common/scene/fusion.py``): a depth taken from an occluder
    #: or from the wall behind lands a metre or more away; the projected centres of one
    #: large object seen from its side and its end, about half its length apart.
    footprint_inlier_radius_m: float = Field(default=0.8, gt=0)
    #: Keep the footprints of a prototype's other groups of views (eq. 4 merges two
    #: instances up to 2.5 m apart; ``fusion.other_footprints``), which the planner keeps
    #: a forbidden category's range from too. False: the main group's footprint only.
    footprint_other_groups: bool = True
    #: Grow each footprint behind the faces seen by the depth its category's size prior
    #: leaves unseen (``common/scene/sizes.py``), for the planner to keep a forbidden
    #: category's range from. False: the footprint as seen.
    footprint_behind: bool = True
    #: Grow that footprint also to a disc around the prototype's position of half its
    #: category's typical long side (``fusion.with_size_disc``), for the planner's
    #: forbidden range only: a dining table's estimate that covers three quarters of it
    #: (dev house_11) or a desk's that lies on the wall behind it (dev house_00). Off: an
    #: option to measure.
    footprint_size_disc: bool = False
    #: ProcTHOR placement annotations whose object types are the canonical vocabulary
    #: labels are matched to; empty: the copy in common/world/data/, else shared data.
    vocabulary_path: str = ""
    #: Times the related categories L_rel of a mission category are asked for before
    #: giving up on it (each keyframe tick retries one more time).
    related_attempts: int = Field(default=3, ge=1)


class VerificationParams(BaseModel):
    """Beyond the paper: the existence belief of each prototype and the checks that use it
    (``common/scene/existence.py``; the ``coexplore_verified`` method).

    The belief is a log-odds ℓ that the prototype is a real object. A detection above the
    confidence threshold adds ``hit_log_odds``; a keyframe whose camera saw the
    prototype's position (within ``view_range_m``, inside the field of view less
    ``fov_margin_deg``, with no nearer surface in front of it by ``occlusion_tolerance_m``)
    and has no detection of its category adds log(1 - p_d(d)), with the robot's own
    detector model p_d(d) = ``p_detect_near`` exp(-max(0, d - ``detect_near_m``) /
    ``detect_scale_m``) times min(1, (d - ``view_min_m``) / (``full_view_m`` -
    ``view_min_m``)) (the probability that a real object in view at z-depth d is reported
    above the threshold; near the camera only part of it is in the image). Published VLM
    figures (recall 0.8-0.9 on POPE, about
    80 % of true detections above 0.65, less for objects partly hidden by furniture) put
    p_detect_near near 0.5.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: None: on for the strategies built on the belief (``coexplore_verified``), off for
    #: the others, whose scene graph and monitor stay the paper's. True/False forces it.
    enabled: bool | None = None
    #: The mechanisms, each switchable (the ablation rows of the benchmark): retire
    #: prototypes whose belief falls below ``retire_below`` ...
    retire: bool = True
    #: ... credit a proposition only near a confirmed object (belief >= ``confirm_at``) ...
    verify_credit: bool = True
    #: ... value mission waypoints by the belief (expected value of eq. 8) and face the
    #: target while dwelling ...
    belief_values: bool = True
    #: ... a "look again" waypoint for an uncertain target when it is cheaper than the trip
    #: to the target ...
    look_again: bool = True
    #: ... and a bounded 2-opt improvement of the greedy order of eq. 10.
    reorder: bool = True
    #: The belief of a prototype after its first detection above the threshold (a VLM's
    #: one-off detections are often hallucinations: the stub's are real ~35-60 % of the
    #: time, by the confidence) ...
    first_belief: float = Field(default=0.6, gt=0, lt=1)
    #: ... and the log-odds each later keyframe with a detection adds: log(p_d / p_fa),
    #: a hallucination of the same category at the same place again being rare
    #: (p_fa ~ 0.05 per look), so one more detection confirms.
    hit_log_odds: float = Field(default=2.0, ge=0)
    #: ... when the detection lies within this distance [m] of the prototype's footprint;
    #: a detection merged from farther (eq. 4 merges up to 2.5 m) adds ``far_hit_log_odds``.
    hit_radius_m: float = Field(default=0.75, gt=0)
    far_hit_log_odds: float = Field(default=0.0, ge=0)
    #: p_d near: a VLM reports a real object in full view above the threshold about half
    #: the time once occlusion by furniture, partial views and low confidences are counted
    #: (a desk behind its chair); a larger value retires real but shy objects.
    p_detect_near: float = Field(default=0.5, ge=0, lt=1)
    detect_near_m: float = Field(default=1.5, ge=0)
    detect_scale_m: float = Field(default=4.0, gt=0)
    #: A missed detection counts only this close [m] (z-depth) ...
    view_range_m: float = Field(default=4.0, gt=0)
    #: ... and not closer than this [m]: nearer, the 63° vertical field of view of a
    #: camera 0.9 m up shows only part of an object standing on the floor ...
    view_min_m: float = Field(default=1.0, ge=0)
    #: ... which is whole in the image from this z-depth on [m]; between the two p_d
    #: grows linearly from 0.
    full_view_m: float = Field(default=1.5, gt=0)
    fov_margin_deg: float = Field(default=5.0, ge=0)
    occlusion_tolerance_m: float = Field(default=0.4, ge=0)
    #: A detection of a look-alike category (``common/scene/labels.NEAR_CATEGORIES``)
    #: fused within this distance [m] of a prototype counts as a miss for it, at any
    #: distance from the camera (0: off).
    lookalike_radius_m: float = Field(default=0.5, ge=0)
    #: Log-odds are kept within ±this (a long-seen object can still be doubted).
    log_odds_limit: float = Field(default=6.0, gt=0)
    #: Belief at or above which a prototype is confirmed ...
    confirm_at: float = Field(default=0.85, gt=0, lt=1)
    #: ... and below which it is retired.
    retire_below: float = Field(default=0.12, gt=0, lt=1)
    #: With ``verify_credit``, an atom the mission needs true (one that occurs only
    #: positively) is credited only while the robot is within r_visit less this [m] of a
    #: confirmed object's estimated footprint, and mission waypoints stand this much
    #: closer: an estimate lies 0.1-0.2 m off the true object (the faces seen from one
    #: side, a depth taken at an edge), and a stay at the edge of r_visit of the estimate
    #: is then one outside r_visit of the object (dev house_00: a floor lamp credited
    #: from 0.74 m of its estimate, 0.91 m of the lamp). Negated atoms keep r_visit.
    credit_margin_m: float = Field(default=0.2, ge=0)
    #: An atom the mission needs true is credited only where the robot could walk up to
    #: the object's estimated footprint on its map without a detour (``common/grid/
    #: approach.py``), and mission waypoints are such spots when there is one: near by
    #: distance through a wall is no visit (dev house_06: a desk credited from behind the
    #: wall it stands against). Negated atoms keep distance alone.
    credit_walk_up: bool = True
    #: While the robot stands still, a keyframe every this long [s] (0: never), so the
    #: target of a dwell is looked at again.
    still_keyframe_period_s: float = Field(default=1.0, ge=0)
    #: Turn to face the target of a dwell when the heading is further off than this [deg].
    face_tolerance_deg: float = Field(default=20.0, gt=0, le=180)
    #: A look-again waypoint is a reachable point within this distance [m] of the target
    #: with a line of sight on the known map ...
    look_range_m: float = Field(default=2.5, gt=0)
    #: ... used when it is at most this fraction of the trip to the target itself.
    look_cost_ratio: float = Field(default=0.6, gt=0, le=1)
    #: 2-opt moves over at most this many first waypoints of the plan.
    reorder_window: int = Field(default=6, ge=0)


class VlmParams(BaseModel):
    """Client of an OpenAI-compatible chat-completions server (vLLM, llama.cpp, Ollama, SGLang)."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: Base URL up to and including ``/v1``.
    url: str = "http://127.0.0.1:8901/v1"
    #: Model to request; empty: the first model the server lists on ``GET /models``.
    model: str = ""
    #: Sent as ``Authorization: Bearer`` when set.
    #: (A secret: shown as ``**********`` in any dump or log of the settings.)
    api_key: SecretStr | None = None
    server: ServerKind = "openai"
    #: Box convention of the model behind the server. The paper's Qwen3.5 writes 0-1000.
    box_mode: BoxMode = "norm1000"
    #: Qwen2.5-VL resize arithmetic (``box_mode="pixels"``): patch 14 x merge 2.
    resize_factor_px: int = Field(default=28, ge=1)
    #: Processor defaults of Qwen2.5-VL: 4*28*28 and 16384*28*28 pixels.
    min_pixels: int = Field(default=4 * 28 * 28, ge=1)
    max_pixels: int = Field(default=16384 * 28 * 28, ge=1)
    #: Per-request read/write timeout and connect timeout [s].
    timeout_s: float = Field(default=30.0, gt=0)
    connect_timeout_s: float = Field(default=5.0, gt=0)
    #: Retries after the first attempt (timeouts, connection errors, 429, 5xx).
    retries: int = Field(default=2, ge=0)
    #: Backoff before retry i is ``backoff_base_s * 2**i`` [s].
    backoff_base_s: float = Field(default=0.5, ge=0)
    #: Bound on one frame including retries, below the lockstep watermark timeout (60 s) [s].
    frame_deadline_s: float = Field(default=45.0, gt=0)
    #: Requests in flight at once.
    concurrency: int = Field(default=2, ge=1)
    #: The breaker opens after this many consecutive failed calls ...
    breaker_failures: int = Field(default=5, ge=1)
    #: ... and lets one trial call through after this long [s].
    breaker_reset_s: float = Field(default=10.0, gt=0)
    max_tokens: int = Field(default=1024, ge=16)
    #: Largest HTTP answer body read [bytes]; a larger one is refused unread (an answer
    #: of ``max_tokens`` tokens is a few kB).
    max_answer_bytes: int = Field(default=4 * 1024 * 1024, ge=1024)
    #: Most objects asked for per frame.
    max_objects: int = Field(default=30, ge=1)
    #: Most related categories asked for per mission category.
    max_related: int = Field(default=8, ge=1)


#: The error profiles of the VLM stub: values that differ from the field defaults.
VLM_STUB_PROFILES: dict[str, dict[str, float]] = {
    "calibrated": {},
    "harsh": {
        "false_positive_rate": 0.4,
        "near_category_rate": 0.04,
        "false_conf_alpha": 3.0,
        "false_conf_beta": 3.0,
        "room_confusion_rate": 0.1,
    },
}


class VlmStubParams(BaseModel):
    """The stub server's seeded error model (services/vlm_stub).

    Defaults approximate a mid-size open VLM on 320x240 indoor frames; each is argued in
    ``services/vlm_stub/error_model.py``. Randomness is drawn from a generator seeded by
    ``seed`` and the request content, so a repeated request gets the same answer.
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    #: The error profile: ``calibrated`` (the default; hallucination and confusion rates
    #: of the order published for 7B-class open VLMs, see
    #: ``services/vlm_stub/error_model.py``) or ``harsh`` (about 2.5x the hallucinations,
    #: twice the look-alike confusions). A field given explicitly overrides the profile.
    profile: Literal["calibrated", "harsh"] = "calibrated"

    @model_validator(mode="before")
    @classmethod
    def _profile_defaults(cls, data: Any) -> Any:
        if not isinstance(data, dict):
            return data
        profile = data.get("profile", "calibrated")
        preset = VLM_STUB_PROFILES.get(str(profile), {})
        return {**preset, **data}

    host: str = "127.0.0.1"
    port: int = Field(default=8901, ge=0, le=65535)
    seed: int = 0
    #: Model name reported by ``/v1/models`` (any name is accepted in requests).
    model: str = "qwen-vl-stub"
    box_mode: BoxMode = "norm1000"
    resize_factor_px: int = Field(default=28, ge=1)
    min_pixels: int = Field(default=4 * 28 * 28, ge=1)
    max_pixels: int = Field(default=16384 * 28 * 28, ge=1)

    # detection probability p = p_near * exp(-max(0, d - d_near) / d_scale) * occlusion term
    #: Probability of reporting a fully visible instance closer than ``detect_near_m``.
    p_detect_near: float = Field(default=0.95, ge=0, le=1)
    detect_near_m: float = Field(default=1.5, ge=0)
    #: e-folding distance of the detection probability beyond ``detect_near_m`` [m].
    detect_scale_m: float = Field(default=4.0, gt=0)
    #: Exponent on the visible fraction (1: linear in visibility).
    occlusion_exponent: float = Field(default=1.0, ge=0)
    #: Instances less visible than this are never reported.
    min_visible_fraction: float = Field(default=0.1, ge=0, le=1)
    #: Boxes narrower than this are never reported [px].
    min_box_px: int = Field(default=4, ge=0)

    # confidences: Beta-distributed, true detections high, false ones lower
    true_conf_alpha: float = Field(default=8.0, gt=0)
    true_conf_beta: float = Field(default=2.0, gt=0)
    false_conf_alpha: float = Field(default=2.5, gt=0)
    false_conf_beta: float = Field(default=3.5, gt=0)
    #: True detections lose this much confidence per metre beyond ``detect_near_m``.
    conf_distance_drop_per_m: float = Field(default=0.03, ge=0)

    #: Mean number of hallucinated objects per frame (Poisson), drawn from the room prior.
    false_positive_rate: float = Field(default=0.15, ge=0)
    #: Probability that a true detection is named by a synonym ("couch" for sofa).
    synonym_rate: float = Field(default=0.25, ge=0, le=1)
    #: Probability that a true detection is named as a near category (armchair for sofa).
    near_category_rate: float = Field(default=0.02, ge=0, le=1)
    #: Box jitter: each edge moves by N(0, sigma * box size).
    box_jitter_frac: float = Field(default=0.05, ge=0)
    #: Probability of answering a wrong room type.
    room_confusion_rate: float = Field(default=0.08, ge=0, le=1)
    #: Probability of wrapping the JSON in a markdown fence when no schema is requested.
    fence_without_schema: float = Field(default=1.0, ge=0, le=1)

    #: Simulated latency: mean and standard deviation [s]; 0 in lockstep tests.
    latency_mean_s: float = Field(default=0.0, ge=0)
    latency_std_s: float = Field(default=0.0, ge=0)

    #: Related categories returned per L_rel query.
    related_max: int = Field(default=8, ge=1)
    #: ProcTHOR placement annotations (object-room co-occurrence); empty: the copy shipped
    #: in common/world/data/ when present, else the shared data folder.
    placement_annotations_path: str = ""

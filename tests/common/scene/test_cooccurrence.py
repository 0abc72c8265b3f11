"""L_rel and false-positive priors from ProcTHOR's object-room annotations."""

from __future__ import annotations

from common.scene.cooccurrence import (
    find_annotations,
    load_room_prior,
    related_categories,
    room_false_positive_weights,
)

PRIOR = load_room_prior(find_annotations())


def test_prior_is_loaded_with_canonical_names() -> None:
    assert "fridge" in PRIOR.categories
    assert "tv stand" in PRIOR.categories
    assert "doorway" not in PRIOR.categories
    assert PRIOR.profile("fridge") == (2, 0, 0, 0)


def test_related_of_objects_start_with_their_room() -> None:
    fridge = related_categories(PRIOR, "fridge", 8)
    assert fridge[0] == "kitchen"
    assert "microwave" in fridge and "fridge" not in fridge
    assert len(fridge) == 8
    bed = related_categories(PRIOR, "bed", 5)
    assert bed[0] == "bedroom"
    assert {"side table", "dresser"} & set(bed)
    assert related_categories(PRIOR, "toilet", 3)[0] == "bathroom"


def test_hosted_objects_inherit_their_host() -> None:
    tv = related_categories(PRIOR, "television", 8)
    assert tv[0] == "living room"
    assert tv[1] == "tv stand"  # it stands on one


def test_rooms_relate_to_their_objects() -> None:
    kitchen = related_categories(PRIOR, "kitchen", 10)
    assert "fridge" in kitchen and "bed" not in kitchen


def test_unknown_category_has_no_relations() -> None:
    assert related_categories(PRIOR, "spaceship", 8) == ()


def test_false_positive_weights() -> None:
    weights = room_false_positive_weights(PRIOR, "bathroom")
    assert weights["toilet"] == 2.0
    assert "fridge" not in weights
    assert room_false_positive_weights(PRIOR, "garage") == {}

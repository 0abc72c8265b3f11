"""Label matching: normalisation, plurals, synonyms, head nouns, room types."""

from __future__ import annotations

import pytest

from common.scene.labels import LabelMatcher, match_room_type, normalize, singular
from common.world.house import category_words

VOCAB = [
    "sofa",
    "fridge",
    "dining table",
    "tv stand",
    "television",
    "washing machine",
    "arm chair",
    "chair",
    "coffee table",
    "blinds",
    "counter top",
    "garbage can",
    "bed",
]


@pytest.mark.parametrize(
    ("object_type", "words"),
    [
        ("DiningTable", "dining table"),
        ("TVStand", "tv stand"),
        ("Fridge", "fridge"),
        ("CD", "cd"),
        ("ArmChair", "arm chair"),
    ],
)
def test_category_words(object_type: str, words: str) -> None:
    assert category_words(object_type) == words


@pytest.mark.parametrize(
    ("word", "one"),
    [
        ("chairs", "chair"),
        ("shelves", "shelf"),
        ("boxes", "box"),
        ("benches", "bench"),
        ("potatoes", "potato"),
        ("pantries", "pantry"),
        ("glass", "glass"),
        ("bus", "bus"),
        ("sofa", "sofa"),
        ("knives", "knife"),
        ("tvs", "tvs"),
    ],
)
def test_singular(word: str, one: str) -> None:
    assert singular(word) == one


def test_normalize() -> None:
    assert normalize("  Two Dining-Chairs. ") == "dining chair"
    assert normalize("a TV_Stand") == "tv stand"
    assert normalize("3 beds") == "bed"
    assert normalize("the") == ""


@pytest.mark.parametrize(
    ("label", "category"),
    [
        ("Sofa", "sofa"),
        ("couch", "sofa"),
        ("Couches", "sofa"),
        ("refrigerator", "fridge"),
        ("TV", "television"),
        ("tv set", "television"),
        ("washer", "washing machine"),
        ("armchair", "arm chair"),
        ("countertop", "counter top"),
        ("dining tables", "dining table"),
        ("TV stand", "tv stand"),
        ("wooden dining table", "dining table"),
        ("office chair", "chair"),
        ("large grey sectional sofa", "sofa"),
        ("trash can", "garbage can"),
        ("blinds", "blinds"),
        ("coffee table", "coffee table"),
        ("double bed", "bed"),
    ],
)
def test_match(label: str, category: str) -> None:
    assert LabelMatcher(VOCAB).match(label) == category


def test_unmatched_label_keeps_its_normalised_form() -> None:
    matcher = LabelMatcher(VOCAB)
    assert matcher.match("piano") is None
    assert matcher.canonical("Grand Pianos") == "grand piano"


def test_synonym_to_category_outside_the_vocabulary() -> None:
    assert LabelMatcher([]).canonical("nightstand") == "side table"


@pytest.mark.parametrize(
    ("label", "room"),
    [
        ("Kitchen", "kitchen"),
        ("lounge", "living room"),
        ("master bedroom", "bedroom"),
        ("Living Room", "living room"),
        ("restroom", "bathroom"),
        ("garage", "garage"),
    ],
)
def test_room_types(label: str, room: str) -> None:
    assert match_room_type(label) == room

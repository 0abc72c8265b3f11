"""Label matching: open-vocabulary VLM nouns to canonical categories (paper §IV-A).

The VLM names what it sees in its own words ("couch", "two dining chairs", "Refrigerator");
the mission and the houses speak in canonical categories, lower-case words as ProcTHOR
object types split at their capitals ("fridge", "dining table", "tv stand"). A label is
matched in this order:

1. normalisation: lower case, punctuation and articles/quantities dropped, the last word
   made singular ("Dining-Tables" -> "dining table");
2. the vocabulary itself, also with the spaces removed ("armchair" is "arm chair");
3. the synonym table (:data:`SYNONYMS`);
4. the head noun: the longest vocabulary entry or synonym that ends the label
   ("office chair" -> "chair", "kitchen sink" -> "sink"), so a modifier never hides a
   category.

A label that matches nothing keeps its normalised form: it is an open-vocabulary category
of its own (it may still match an entry of L_rel). Room types are matched the same way
against :data:`ROOM_TYPES` and :data:`ROOM_SYNONYMS`.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping

#: The room types of the houses: ProcTHOR's Kitchen, LivingRoom, Bedroom, Bathroom, and
#: the generated houses' hallway, dining room, office and laundry.
ROOM_TYPES: tuple[str, ...] = (
    "kitchen",
    "living room",
    "bedroom",
    "bathroom",
    "hallway",
    "dining room",
    "office",
    "laundry",
)

ROOM_SYNONYMS: Mapping[str, str] = {
    "lounge": "living room",
    "family room": "living room",
    "sitting room": "living room",
    "livingroom": "living room",
    "den": "living room",
    "tv room": "living room",
    "bed room": "bedroom",
    "guest room": "bedroom",
    "master bedroom": "bedroom",
    "kids room": "bedroom",
    "nursery": "bedroom",
    "bath": "bathroom",
    "restroom": "bathroom",
    "washroom": "bathroom",
    "powder room": "bathroom",
    "shower room": "bathroom",
    "kitchenette": "kitchen",
    "galley": "kitchen",
    "corridor": "hallway",
    "hall": "hallway",
    "entryway": "hallway",
    "foyer": "hallway",
    "dining area": "dining room",
    "study": "office",
    "home office": "office",
    "laundry room": "laundry",
    "utility room": "laundry",
}

#: Other names of canonical categories (key: a normalised label).
SYNONYMS: Mapping[str, str] = {
    # seating
    "couch": "sofa",
    "settee": "sofa",
    "loveseat": "sofa",
    "love seat": "sofa",
    "sectional": "sofa",
    "sectional sofa": "sofa",
    "armchair": "arm chair",
    "recliner": "arm chair",
    "easy chair": "arm chair",
    "lounge chair": "arm chair",
    "bar stool": "stool",
    "pouf": "ottoman",
    "footrest": "footstool",
    # appliances
    "refrigerator": "fridge",
    "fridge freezer": "fridge",
    "mini fridge": "fridge",
    "washer": "washing machine",
    "clothes washer": "washing machine",
    "laundry machine": "washing machine",
    "dryer": "clothes dryer",
    "tumble dryer": "clothes dryer",
    "microwave oven": "microwave",
    "coffee maker": "coffee machine",
    "espresso machine": "coffee machine",
    "electric kettle": "kettle",
    "tea kettle": "kettle",
    "vacuum": "vacuum cleaner",
    "hoover": "vacuum cleaner",
    # electronics
    "tv": "television",
    "tv set": "television",
    "television set": "television",
    "flat screen": "television",
    "flatscreen tv": "television",
    "tv screen": "television",
    "smart tv": "television",
    "notebook computer": "laptop",
    "phone": "cell phone",
    "cellphone": "cell phone",
    "mobile phone": "cell phone",
    "smartphone": "cell phone",
    "remote": "remote control",
    "tv remote": "remote control",
    "desktop computer": "desktop",
    # furniture
    "tv cabinet": "tv stand",
    "tv console": "tv stand",
    "media console": "tv stand",
    "entertainment center": "tv stand",
    "tv unit": "tv stand",
    "nightstand": "side table",
    "night stand": "side table",
    "bedside table": "side table",
    "end table": "side table",
    "chest of drawers": "dresser",
    "drawers": "dresser",
    "bookshelf": "shelving unit",
    "bookcase": "shelving unit",
    "shelf": "shelving unit",
    "shelves": "shelving unit",
    "kitchen table": "dining table",
    "counter": "counter top",
    "kitchen counter": "counter top",
    "worktop": "counter top",
    "writing desk": "desk",
    # fixtures and things
    "toilet bowl": "toilet",
    "wc": "toilet",
    "washbasin": "sink",
    "wash basin": "sink",
    "basin": "sink",
    "plant": "house plant",
    "potted plant": "house plant",
    "houseplant": "house plant",
    "trash can": "garbage can",
    "trash bin": "garbage can",
    "waste bin": "garbage can",
    "wastebasket": "garbage can",
    "dustbin": "garbage can",
    "bin": "garbage can",
    "rubbish bin": "garbage can",
    "trash bag": "garbage bag",
    "hamper": "laundry hamper",
    "laundry basket": "laundry hamper",
    "table lamp": "desk lamp",
    "lamp": "desk lamp",
    "standing lamp": "floor lamp",
    "picture": "painting",
    "framed picture": "painting",
    "wall art": "painting",
    "artwork": "painting",
    "poster": "painting",
    "cushion": "pillow",
    "throw pillow": "pillow",
    "stuffed animal": "teddy bear",
    "bath towel": "towel",
    "frying pan": "pan",
    "skillet": "pan",
    "cooking pot": "pot",
    "saucepan": "pot",
    "paper towel": "paper towel roll",
    "toilet roll": "toilet paper",
}

#: Categories a detector plausibly confuses (look-alikes in a cluttered 320x240 frame);
#: the VLM stub draws its near-category errors from here.
NEAR_CATEGORIES: Mapping[str, tuple[str, ...]] = {
    "sofa": ("arm chair",),
    "arm chair": ("chair", "sofa"),
    "chair": ("stool", "arm chair"),
    "stool": ("chair",),
    "dining table": ("coffee table", "desk"),
    "coffee table": ("side table", "dining table"),
    "side table": ("coffee table", "dresser"),
    "desk": ("dining table",),
    "dresser": ("shelving unit", "tv stand"),
    "tv stand": ("dresser", "side table"),
    "shelving unit": ("dresser",),
    "television": ("laptop",),
    "laptop": ("television",),
    "desk lamp": ("floor lamp",),
    "floor lamp": ("desk lamp",),
    "washing machine": ("clothes dryer",),
    "clothes dryer": ("washing machine",),
    "ottoman": ("footstool",),
    "footstool": ("ottoman",),
    "cup": ("mug",),
    "mug": ("cup",),
    "bowl": ("plate",),
    "plate": ("bowl",),
    "pot": ("pan",),
    "pan": ("pot",),
    "towel": ("hand towel",),
    "hand towel": ("towel",),
    "garbage can": ("laundry hamper",),
    "laundry hamper": ("garbage can",),
    "house plant": ("vase",),
    "vase": ("house plant",),
    "bed": ("sofa",),
    "counter top": ("dining table",),
}

_ARTICLES = frozenset(
    {"a", "an", "the", "some", "two", "three", "four", "several", "many", "one", "pair", "of"}
)
_NOT_PLURAL = ("ss", "us", "is", "ics")
_IRREGULAR = {"shelves": "shelf", "knives": "knife", "people": "person", "mice": "mouse"}
_NON_ALNUM = re.compile(r"[^a-z0-9 ]+")


def singular(word: str) -> str:
    """The singular of an English noun, for the regular plurals of household objects."""
    if word in _IRREGULAR:
        return _IRREGULAR[word]
    if len(word) <= 3 or word.endswith(_NOT_PLURAL):
        return word
    if word.endswith("ies"):
        return word[:-3] + "y"
    if word.endswith(("ches", "shes", "sses", "xes", "zes", "oes")):
        return word[:-2]
    if word.endswith("s"):
        return word[:-1]
    return word


def normalize(label: str) -> str:
    """Lower case, separators as spaces, punctuation and leading articles or quantities
    dropped, the last word singular: ``"Two Dining-Chairs." -> "dining chair"``."""
    text = label.strip().lower().replace("_", " ").replace("-", " ").replace("/", " ")
    text = _NON_ALNUM.sub("", text)
    words = text.split()
    while words and (words[0] in _ARTICLES or words[0].isdigit()):
        words = words[1:]
    if not words:
        return ""
    words[-1] = singular(words[-1])
    return " ".join(words)


def _compact(text: str) -> str:
    return text.replace(" ", "")


class LabelMatcher:
    """Maps labels to the categories of ``vocabulary`` (see the module docstring).

    ``vocabulary`` is the canonical set (house categories, mission categories, L_rel);
    synonyms whose target is not in it are still applied, so ``"couch"`` becomes
    ``"sofa"`` even before sofa is known.
    """

    def __init__(
        self,
        vocabulary: Iterable[str],
        synonyms: Mapping[str, str] = SYNONYMS,
    ) -> None:
        self._vocab: dict[str, str] = {}
        for entry in vocabulary:
            canonical = " ".join(entry.strip().lower().split())
            norm = normalize(entry)
            if norm:
                self._vocab.setdefault(norm, canonical)
                self._vocab.setdefault(_compact(norm), canonical)
        self._synonyms: dict[str, str] = {}
        for key, target in synonyms.items():
            norm_target = normalize(target)
            resolved = self._vocab.get(norm_target, " ".join(target.lower().split()))
            self._synonyms.setdefault(normalize(key), resolved)
            self._synonyms.setdefault(_compact(normalize(key)), resolved)

    def match(self, label: str) -> str | None:
        """The canonical category of ``label``, or ``None`` if nothing matches."""
        norm = normalize(label)
        if not norm:
            return None
        direct = self._lookup(norm)
        if direct is not None:
            return direct
        words = norm.split()
        for i in range(1, len(words)):
            tail = " ".join(words[i:])
            found = self._lookup(tail)
            if found is not None:
                return found
        return None

    def canonical(self, label: str) -> str:
        """The matched category, else the normalised label (an open-vocabulary one)."""
        found = self.match(label)
        return found if found is not None else normalize(label)

    def _lookup(self, norm: str) -> str | None:
        for key in (norm, _compact(norm)):
            if key in self._vocab:
                return self._vocab[key]
            if key in self._synonyms:
                return self._synonyms[key]
        return None


_ROOM_MATCHER = LabelMatcher(ROOM_TYPES, ROOM_SYNONYMS)


def match_room_type(label: str) -> str:
    """A canonical room type for ``label`` (open-vocabulary types are kept normalised)."""
    return _ROOM_MATCHER.canonical(label)

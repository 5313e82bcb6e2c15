"""How much a world category looks like a text prompt, for the oracle perception backends.

A stand-in for what an open-vocabulary model has learned: 1.0 for the category itself, high for
the pairs real detectors confuse (an armchair prompted as "chair", a bench as "chair" or "sofa", a
sink as "toilet", a computer monitor or a microwave as "tv"), low otherwise. Values are judgement,
not measurements; they model the world and are never tuned to flatter the method.
"""

from __future__ import annotations

import re

SYNONYMS = {
    "couch": "sofa", "tv": "tv_monitor", "television": "tv_monitor", "tv_screen": "tv_monitor", "potted_plant": "plant",
    "houseplant": "plant", "pillow": "cushion", "toilet_seat": "toilet", "bathroom_sink": "sink", "kitchen_sink": "sink",
    "bin": "trash_can", "garbage_can": "trash_can", "waste_bin": "trash_can", "wastebasket": "trash_can", "trash_bin": "trash_can",
    "fridge": "refrigerator", "coffee_maker": "coffee_machine", "espresso_machine": "coffee_machine", "water_cooler": "water_dispenser",
    "monitor": "computer_monitor", "computer_screen": "computer_monitor", "dresser": "chest_of_drawers", "drawers": "chest_of_drawers",
    "bedside_table": "nightstand", "night_stand": "nightstand", "ottoman": "seating", "pouf": "seating", "framed_photograph": "picture",
    "painting": "picture", "photo": "picture", "tub": "bathtub", "bath": "bathtub", "bar_stool": "stool", "sofa_chair": "armchair",
    "floor_lamp": "lamp", "bookcase": "bookshelf", "shelf": "bookshelf", "wardrobe": "cabinet", "cupboard": "cabinet",
    "treadmill": "gym_equipment", "exercise_bike": "gym_equipment", "kitchen_counter": "counter", "countertop": "counter",
    "dining_table": "table", "coffee_table": "table", "side_table": "table", "clothing": "clothes", "shower_stall": "shower",
}

_PAIRS = {
    ("chair", "armchair"): 0.7, ("chair", "stool"): 0.55, ("chair", "bench"): 0.5, ("chair", "sofa"): 0.4, ("chair", "seating"): 0.5,
    ("sofa", "armchair"): 0.65, ("sofa", "bench"): 0.45, ("sofa", "bed"): 0.35, ("sofa", "seating"): 0.45, ("sofa", "cushion"): 0.3,
    ("bench", "stool"): 0.4, ("bench", "table"): 0.35, ("bench", "seating"): 0.5, ("bed", "bench"): 0.25, ("bed", "cushion"): 0.3,
    ("stool", "seating"): 0.45, ("stool", "trash_can"): 0.3, ("stool", "table"): 0.3,
    ("toilet", "sink"): 0.5, ("toilet", "bathtub"): 0.35, ("toilet", "trash_can"): 0.3, ("sink", "bathtub"): 0.45, ("sink", "counter"): 0.4,
    ("bathtub", "shower"): 0.55, ("shower", "towel"): 0.2,
    ("tv_monitor", "computer_monitor"): 0.75, ("tv_monitor", "microwave"): 0.45, ("tv_monitor", "picture"): 0.45,
    ("tv_monitor", "fireplace"): 0.3, ("computer_monitor", "picture"): 0.35, ("computer_monitor", "microwave"): 0.4,
    ("plant", "lamp"): 0.35, ("plant", "trash_can"): 0.25, ("plant", "clothes"): 0.2,
    ("printer", "microwave"): 0.5, ("printer", "coffee_machine"): 0.4, ("printer", "cabinet"): 0.3, ("printer", "computer_monitor"): 0.3,
    ("coffee_machine", "microwave"): 0.55, ("coffee_machine", "water_dispenser"): 0.4, ("coffee_machine", "trash_can"): 0.3,
    ("water_dispenser", "trash_can"): 0.35, ("water_dispenser", "refrigerator"): 0.45, ("microwave", "refrigerator"): 0.3,
    ("trash_can", "cabinet"): 0.2, ("table", "desk"): 0.7, ("table", "counter"): 0.45, ("table", "nightstand"): 0.4,
    ("desk", "counter"): 0.4, ("cabinet", "chest_of_drawers"): 0.6, ("cabinet", "nightstand"): 0.45, ("cabinet", "bookshelf"): 0.5,
    ("cabinet", "refrigerator"): 0.35, ("cabinet", "counter"): 0.4, ("chest_of_drawers", "nightstand"): 0.7, ("counter", "refrigerator"): 0.2,
    ("cushion", "seating"): 0.35, ("cushion", "towel"): 0.3, ("towel", "clothes"): 0.45, ("picture", "fireplace"): 0.2,
    # prompts that name no world category (LLM confusers such as configs/confusers.json lists)
    ("plant", "flower_vase"): 0.45, ("plant", "tree"): 0.6, ("plant", "vase"): 0.4, ("toilet", "bidet"): 0.7,
    ("picture", "mirror"): 0.5, ("picture", "window"): 0.4, ("picture", "poster"): 0.8, ("towel", "curtain"): 0.4,
    ("fireplace", "oven"): 0.4, ("microwave", "oven"): 0.6, ("sofa", "couch_cushion"): 0.4, ("shower", "door"): 0.25,
    ("cabinet", "door"): 0.3, ("chair", "office_chair"): 0.9,
    ("gym_equipment", "bench"): 0.3, ("gym_equipment", "clothes"): 0.2, ("fireplace", "cabinet"): 0.3, ("lamp", "clothes"): 0.2,
}
SIMILARITY: dict[tuple[str, str], float] = {**_PAIRS, **{(b, a): v for (a, b), v in _PAIRS.items()}}
"""(category, other) -> similarity in [0, 1]; symmetric; absent pairs are unrelated."""

UNRELATED = 0.05
"""Similarity of unrelated category pairs (a model still gives every region a small score)."""
CONTAINS = 0.85
"""A prompt that names the category plus other words ("office chair" for chair)."""


def normalize(name: str) -> str:
    """Prompt or category name -> snake_case world category where known ("Potted plant" -> "plant", "TV" -> "tv_monitor")."""
    key = re.sub(r"[\s\-]+", "_", name.strip().lower())
    return SYNONYMS.get(key, key)


def similarity(category: str, prompt: str) -> float:
    """How much an instance of world ``category`` matches text ``prompt`` (alternatives split by '|': the best)."""
    best = 0.0
    for alt in prompt.split("|"):
        p = normalize(alt)
        if not p:
            continue
        if p == category:
            return 1.0
        s = SIMILARITY.get((category, p))
        if s is None:
            tokens = set(p.split("_"))
            s = CONTAINS if set(category.split("_")) <= tokens else UNRELATED
        best = max(best, s)
    return best

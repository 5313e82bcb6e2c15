"""COCO class names as YOLOv7 (and VLFM's ``coco_classes.py``) number them, and goal-name aliases."""

from __future__ import annotations

COCO_CLASSES = (
    "person", "bicycle", "car", "motorcycle", "airplane", "bus", "train", "truck", "boat", "traffic light",
    "fire hydrant", "stop sign", "parking meter", "bench", "bird", "cat", "dog", "horse", "sheep", "cow",
    "elephant", "bear", "zebra", "giraffe", "backpack", "umbrella", "handbag", "tie", "suitcase", "frisbee",
    "skis", "snowboard", "sports ball", "kite", "baseball bat", "baseball glove", "skateboard", "surfboard",
    "tennis racket", "bottle", "wine glass", "cup", "fork", "knife", "spoon", "bowl", "banana", "apple",
    "sandwich", "orange", "broccoli", "carrot", "hot dog", "pizza", "donut", "cake", "chair", "couch",
    "potted plant", "bed", "dining table", "toilet", "tv", "laptop", "mouse", "remote", "keyboard",
    "cell phone", "microwave", "oven", "toaster", "sink", "refrigerator", "book", "clock", "vase",
    "scissors", "teddy bear", "hair drier", "toothbrush",
)

# Goal names of the benchmarks that denote a COCO class under another name (VLFM renames the
# HM3D goals the same way: sofa -> couch, plant -> potted plant, tv_monitor -> tv).
ALIASES = {
    "sofa": "couch", "plant": "potted plant", "tv monitor": "tv", "television": "tv", "tv screen": "tv",
    "fridge": "refrigerator", "potted plants": "potted plant", "chairs": "chair", "beds": "bed",
    "toilets": "toilet", "couches": "couch", "sofas": "couch",
}


def coco_name(prompt: str) -> str | None:
    """The COCO class a prompt denotes (``"sofa"`` -> ``"couch"``), or None."""
    key = " ".join(prompt.replace("_", " ").lower().split())
    key = ALIASES.get(key, key)
    return key if key in COCO_CLASSES else None

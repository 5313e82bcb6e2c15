"""Colours (RGB), colormaps and text drawing shared by the frame panels."""

from __future__ import annotations

import cv2
import numpy as np

BACKGROUND = (18, 18, 22)
UNKNOWN = (44, 44, 52)
EXPLORED = (120, 120, 128)
OBSTACLE = (232, 232, 232)
VALUE_CMAP = cv2.COLORMAP_INFERNO
PATCH_CMAP = cv2.COLORMAP_JET
RAY = (170, 170, 230)
FRONTIER_PATH = (120, 190, 255)
UTILITY_LOW = (60, 70, 190)
UTILITY_HIGH = (0, 255, 255)
"""Frontier cells are coloured from UTILITY_LOW (lowest utility of the step) to UTILITY_HIGH (highest)."""
PLAN_PATH = (255, 255, 255)
CHOSEN = (0, 255, 255)
COMMITTED = (255, 255, 255)
GOAL_TRUTH = (255, 0, 255)
TRAJECTORY = (255, 150, 40)
START = (40, 110, 255)
START_RADIUS_PX = 5
AGENT = (255, 255, 255)
TEXT = (235, 235, 235)
DIM = (150, 150, 150)
STATUS = {"goal": (0, 220, 70), "rejected": (235, 45, 45), "undecided": (245, 215, 0), "unassigned": (200, 200, 200)}
"""Cluster belief -> colour: goal green, confuser/rejected red, undecided yellow; a detection no cluster took: grey."""
STATUS_WORDS = {"goal": "goal", "rejected": "not goal", "undecided": "unsure", "unassigned": "dropped"}
"""Cluster status -> the word a frame prints for it (the legend uses the same words)."""
GATE_OPEN = (0, 150, 60)
GATE_CLOSED = (150, 40, 40)
RAYS_PER_VIEWPOINT = 7
FONT = cv2.FONT_HERSHEY_SIMPLEX


def text(img: np.ndarray, s: str, org: tuple[int, int], colour: tuple[int, int, int], scale: float = 0.45) -> None:
    """Outlined text (readable on any background), baseline-left at ``org``, in place."""
    org = (int(org[0]), int(org[1]))
    cv2.putText(img, s, org, FONT, scale, (0, 0, 0), 2, cv2.LINE_AA)
    cv2.putText(img, s, org, FONT, scale, colour, 1, cv2.LINE_AA)


def utility_colour(level: float) -> tuple[int, int, int]:
    """Frontier colour for a utility normalised to [0, 1]."""
    t = min(max(float(level), 0.0), 1.0)
    return tuple(int(round(a + (b - a) * t)) for a, b in zip(UTILITY_LOW, UTILITY_HIGH))


def label(img: np.ndarray, s: str, org: tuple[int, int], colour: tuple[int, int, int], scale: float = 0.42,
          box: tuple[int, int, int] = (0, 0, 0)) -> None:
    """Text on a filled box, baseline-left at ``org``, in place (crisper than an outline at small sizes)."""
    (tw, th), base = cv2.getTextSize(s, FONT, scale, 1)
    x, y = int(org[0]), int(org[1])
    cv2.rectangle(img, (x - 3, y - th - 3), (x + tw + 3, y + base), box, -1)
    cv2.putText(img, s, (x, y), FONT, scale, colour, 1, cv2.LINE_AA)


def label_inside(img: np.ndarray, s: str, anchor: tuple[int, int], colour: tuple[int, int, int], scale: float = 0.38,
                 min_y: int = 14) -> None:
    """Boxed text right of and above ``anchor``, moved left/down so that it stays inside ``img``."""
    (tw, th), _ = cv2.getTextSize(s, FONT, scale, 1)
    x, y = int(anchor[0]) + 6, int(anchor[1]) - 6
    if x + tw > img.shape[1] - 2:
        x = int(anchor[0]) - 6 - tw
    x = max(4, x)
    y = min(max(y, min_y, th + 4), img.shape[0] - 4)
    label(img, s, (x, y), colour, scale)  # on a dark box: readable over cells of its own colour

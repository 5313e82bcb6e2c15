"""The legend strip under every frame: what each mark, line and colour of the two panels means.

Four rows of swatches, drawn from the same palette the panels use, so the legend cannot drift
from the picture:

1. the map's lines and markers (goal instances, the path walked, the start, the agent, the plan,
   the route to the chosen frontier, the information-gain rays);
2. frontiers (coloured by utility U(f), the chosen one marked) and the value map's colour bar with
   its unit and this frame's range;
3. clusters and detection masks, coloured by their log-odds belief against ``tau_stop``;
4. the camera's patch-score colour bar with the gate threshold on it, and which way the map is turned.
"""

from __future__ import annotations

import math
from typing import Any

import cv2
import numpy as np

from aecnav_cli.viz import palette as P

DEFAULT_LEGEND_H = 64
SCALE = 0.36
ROW_PX = 15
SWATCH_W = 18
GAP_PX = 12
BAR_W = 70


def _text(img: np.ndarray, s: str, x: int, y: int, colour=P.TEXT) -> int:
    """Draw ``s`` baseline-left at (x, y); returns the x after it."""
    cv2.putText(img, s, (x, y), P.FONT, SCALE, colour, 1, cv2.LINE_AA)
    return x + cv2.getTextSize(s, P.FONT, SCALE, 1)[0][0]


def _swatch(img: np.ndarray, kind: str, colour, x: int, y: int) -> int:
    """A small drawing of one mark, centred on the text row at baseline y; returns the x after it."""
    cy, cx = y - 4, x + SWATCH_W // 2
    if kind == "line":
        cv2.line(img, (x + 1, cy), (x + SWATCH_W - 1, cy), colour, 2, cv2.LINE_AA)
    elif kind == "thin":
        cv2.line(img, (x + 1, cy), (x + SWATCH_W - 1, cy), colour, 1, cv2.LINE_AA)
    elif kind == "ring":
        cv2.circle(img, (cx, cy), 5, colour, 2, cv2.LINE_AA)
    elif kind == "goal":
        cv2.circle(img, (cx, cy), 5, colour, 2, cv2.LINE_AA)
        cv2.drawMarker(img, (cx, cy), colour, cv2.MARKER_TILTED_CROSS, 6, 1)
    elif kind == "chosen":
        cv2.circle(img, (cx, cy), 5, colour, 1, cv2.LINE_AA)
        cv2.drawMarker(img, (cx, cy), colour, cv2.MARKER_CROSS, 8, 1)
    elif kind == "dot":
        cv2.circle(img, (cx, cy), 4, colour, -1, cv2.LINE_AA)
    elif kind == "arrow":
        cv2.arrowedLine(img, (x + 2, cy), (x + SWATCH_W - 1, cy), colour, 2, cv2.LINE_AA, tipLength=0.4)
    else:  # "box": a filled cell
        cv2.rectangle(img, (x + 4, cy - 4), (x + SWATCH_W - 4, cy + 4), colour, -1)
    return x + SWATCH_W + 3


def _entries(img: np.ndarray, items: list[tuple[str, Any, str]], x: int, y: int) -> int:
    for kind, colour, words in items:
        x = _swatch(img, kind, colour, x, y)
        x = _text(img, words, x, y) + GAP_PX
    return x


def _bar(img: np.ndarray, colours: np.ndarray, x: int, y: int) -> int:
    """A horizontal colour bar (colours: (N, 3) uint8, left to right) on the text row; returns the x after it."""
    row = cv2.resize(colours.reshape(1, -1, 3), (BAR_W, 8), interpolation=cv2.INTER_LINEAR)
    img[y - 8 : y, x : x + BAR_W] = row
    return x + BAR_W


def value_bar_colours() -> np.ndarray:
    """(256, 3) uint8: the colour of an explored cell at each quantised value level, as the map draws it."""
    q = np.arange(256, dtype=np.uint16)
    heat = cv2.applyColorMap((64 + (q * 3) // 4).astype(np.uint8).reshape(-1, 1), P.VALUE_CMAP)[:, 0, ::-1]
    return (0.4 * np.asarray(P.EXPLORED, np.float64) + 0.6 * heat).astype(np.uint8)


def patch_bar_colours() -> np.ndarray:
    """(256, 3) uint8: the patch-score heat colours, lowest score left."""
    return cv2.applyColorMap(np.arange(256, dtype=np.uint8).reshape(-1, 1), P.PATCH_CMAP)[:, 0, ::-1].copy()


def map_orientation_note(header: dict[str, Any]) -> str:
    """Which way the map is turned: the episode frame, and where the house plan's north lies if known."""
    note = "map: start heading points right, up = start's left"
    north = header.get("plan_north_rad")
    if north is not None:
        note += "; N arrow = up in plan.png"
    return note


def render_legend(rec: dict[str, Any], header: dict[str, Any], width: int, height: int = DEFAULT_LEGEND_H) -> np.ndarray:
    """(height, width, 3) uint8 RGB: the legend strip of one record (its colour bars carry this frame's ranges)."""
    img = np.empty((height, width, 3), np.uint8)
    img[:] = P.BACKGROUND
    cv2.line(img, (0, 0), (width - 1, 0), (70, 70, 70), 1)
    y = 4 + ROW_PX - 3
    _entries(img, [
        ("goal", P.GOAL_TRUTH, "goal object (truth)"), ("line", P.TRAJECTORY, "path walked"),
        ("dot", P.START, "start"), ("arrow", P.AGENT, "agent"), ("line", P.PLAN_PATH, "plan"),
        ("thin", P.FRONTIER_PATH, "route to chosen frontier"), ("thin", P.RAY, "info-gain rays"),
    ], 6, y)

    y += ROW_PX
    x = _text(img, "frontier utility U(f): low", 6, y)
    x = _bar(img, np.asarray([P.utility_colour(t) for t in np.linspace(0, 1, 16)], np.uint8), x + 4, y)
    x = _text(img, "high", x + 4, y) + 4
    x = _swatch(img, "chosen", P.CHOSEN, x, y)
    x = _text(img, "chosen frontier", x, y) + GAP_PX
    lo, hi = ((rec.get("map") or {}).get("value_range") or [0.0, 0.0])[:2]
    x = _text(img, f"value map (scene score, cosine) {float(lo):.2f}", x, y)
    x = _bar(img, value_bar_colours(), x + 4, y)
    _text(img, f"{float(hi):.2f}", x + 4, y)

    y += ROW_PX
    tau_stop = float(header.get("tau_stop", 1.0))
    x = _text(img, "clusters and masks by belief (log-odds):", 6, y) + 4
    _entries(img, [
        ("box", P.STATUS["goal"], f"goal (> {tau_stop:g})"), ("box", P.STATUS["undecided"], "unsure"),
        ("box", P.STATUS["rejected"], f"not goal (< {-tau_stop:g})"), ("box", P.STATUS["unassigned"], "dropped detection"),
        ("ring", P.COMMITTED, "committed (the agent heads there)"),
    ], x, y)

    y += ROW_PX
    gate = rec.get("gate") or {}
    tau = float(gate.get("tau_gate", header.get("tau_gate", 0.08)) or 0.0)
    ps = rec.get("patch_scores")
    top = max(2.0 * tau, float(np.max(ps)) if ps is not None and np.size(ps) else 0.0, 1e-6)
    x = _text(img, "camera heat: patch score 0", 6, y)
    bar_x = x + 4
    x = _bar(img, patch_bar_colours(), bar_x, y)
    tick = bar_x + int(round(BAR_W * min(tau / top, 1.0)))
    cv2.line(img, (tick, y - 11), (tick, y + 2), P.TEXT, 1)
    x = _text(img, f"{top:.2f}  (tick: tau_gate {tau:.3f})", x + 4, y) + GAP_PX
    _text(img, map_orientation_note(header), x, y, P.DIM)
    return img


def plan_north_rad(truth_extra: dict[str, Any] | None) -> float | None:
    """The heading (radians, CCW from the episode frame's +x) of the house plan's up (+y), when the
    world tells the transform ``episode_from_house`` (the procedural world does); else None."""
    T = (truth_extra or {}).get("episode_from_house")
    if T is None:
        return None
    T = np.asarray(T, np.float64)
    return float(math.atan2(T[1, 1], T[0, 1]))

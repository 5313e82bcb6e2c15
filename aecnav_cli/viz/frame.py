"""One frame of an episode video, rendered from one step-log record (pure: same record, same pixels).

Layout (sizes from ``header["render"]``)::

    +----------------------------+------------------+
    | RGB + patch-score heat     | top-down map     |   panel_h rows
    | gate badge, detection masks| (square)         |
    +----------------------------+------------------+
    | caption: step, action, per-stage ms, top cluster |   caption_h rows
    +-----------------------------------------------+
    | legend: every mark, line and colour, the colour bars  |   legend_h rows
    +-----------------------------------------------+
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np

from aecnav_cli.viz import palette as P
from aecnav_cli.viz.legend import DEFAULT_LEGEND_H, render_legend
from aecnav_cli.viz.topdown import cluster_status, render_topdown

DEFAULT_PANEL_H = 384
DEFAULT_CAPTION_H = 60
BADGE_W = 300  # labels left of this x stay below the gate badge
STAGE_ORDER = ("sensing", "perception", "evidence", "mapping", "planning", "scheduling")


def _round16(x: float) -> int:
    """Multiples of 16 keep H.264 encoders from resizing the frames."""
    return max(16, int(round(x / 16.0)) * 16)


def render_layout(camera_w: int, camera_h: int, panel_h: int = DEFAULT_PANEL_H, caption_h: int = DEFAULT_CAPTION_H,
                  legend_h: int = DEFAULT_LEGEND_H) -> dict[str, int]:
    """The ``header["render"]`` block for a camera of ``camera_w`` x ``camera_h`` pixels."""
    left_w = _round16(panel_h * camera_w / max(camera_h, 1))
    return {"panel_h": _round16(panel_h), "left_w": left_w, "caption_h": _round16(caption_h), "legend_h": _round16(legend_h)}


def legend_height(header: dict[str, Any]) -> int:
    """Rows of the legend strip; a log recorded before the strip existed is replayed with one too."""
    return int(header["render"].get("legend_h", DEFAULT_LEGEND_H))


def frame_size(header: dict[str, Any]) -> tuple[int, int]:
    """(height, width) of every frame of the log with this header."""
    r = header["render"]
    return r["panel_h"] + r["caption_h"] + legend_height(header), r["left_w"] + r["panel_h"]


def _clusters_by_id(rec: dict[str, Any]) -> dict[int, dict[str, Any]]:
    return {int(c["id"]): c for c in rec.get("clusters") or []}


def _heat(rgb: np.ndarray, patch_scores: np.ndarray | None, tau_gate: float) -> np.ndarray:
    """The RGB with the upsampled patch-score grid blended in; patches below tau_gate / 2 are not drawn."""
    if patch_scores is None or patch_scores.size == 0:
        return rgb.copy()
    h, w = rgb.shape[:2]
    ps = cv2.resize(np.asarray(patch_scores, np.float32), (w, h), interpolation=cv2.INTER_LINEAR)
    hi = max(2.0 * tau_gate, float(np.max(patch_scores)), 1e-6)
    level = np.clip(ps / hi, 0.0, 1.0)
    heat = np.ascontiguousarray(cv2.applyColorMap((level * 255).astype(np.uint8), P.PATCH_CMAP)[..., ::-1])
    # Transparent below tau_gate / 2, half-opaque from 1.5 tau_gate: the background noise of the patch
    # scores stays out of the way, evidence near and over the gate threshold shows.
    tau = max(tau_gate, 1e-6)
    alpha = 0.55 * np.clip((ps - 0.5 * tau) / tau, 0.0, 1.0)
    return cv2.blendLinear(heat, np.ascontiguousarray(rgb), alpha, (1.0 - alpha).astype(np.float32))


def render_left(rec: dict[str, Any], header: dict[str, Any]) -> np.ndarray:
    """(panel_h, left_w, 3) uint8: the RGB view, patch heat, detection masks by belief, gate badge."""
    r = header["render"]
    H, W = r["panel_h"], r["left_w"]
    rgb = rec.get("rgb")
    if rgb is None:
        img = np.zeros((H, W, 3), np.uint8)
    else:
        rgb = rgb if rgb.shape[:2] == (H, W) else cv2.resize(rgb, (W, H), interpolation=cv2.INTER_AREA)
        gate = rec.get("gate") or {}
        img = _heat(rgb, rec.get("patch_scores"), float(gate.get("tau_gate", header.get("tau_gate", 0.08))))

    masks = rec.get("masks")
    dets = rec.get("detections") or []
    clusters = _clusters_by_id(rec)
    tau_stop = float(header.get("tau_stop", 1.0))
    if masks is not None and len(dets):
        for det, mask in zip(dets, masks):
            if mask.shape != (H, W):
                mask = cv2.resize(mask.astype(np.uint8), (W, H), interpolation=cv2.INTER_NEAREST).astype(bool)
            cid = det.get("cluster_id")
            status = cluster_status(clusters[cid], tau_stop) if cid is not None and cid in clusters else "unassigned"
            colour = np.asarray(P.STATUS[status], np.float32)
            img[mask] = (0.55 * img[mask] + 0.45 * colour).astype(np.uint8)
            contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
            cv2.drawContours(img, contours, -1, P.STATUS[status], 2, cv2.LINE_AA)
            ys, xs = np.nonzero(mask)
            if len(xs):
                label = f"goal {det.get('goal_score', 0):.2f} look-alike {det.get('confuser_score', 0):.2f}"
                label += f" -> #{cid}" if cid is not None else " -> dropped"
                (tw, _), _ = cv2.getTextSize(label, P.FONT, 0.4, 1)
                x = min(int(xs.min()) + 3, W - tw - 4)
                y = max(int(ys.min()) - 5, 42 if x < BADGE_W else 14)  # keep clear of the gate badge
                P.label(img, label, (x, y), P.STATUS[status], scale=0.4)

    gate = rec.get("gate") or {}
    is_open, ps, tau = gate.get("open"), gate.get("patch_score"), gate.get("tau_gate", header.get("tau_gate"))
    if is_open is None:
        badge, colour = "gate ?", P.DIM
    elif ps is None:
        badge, colour = "gate OPEN (no patch grid)" if is_open else "gate CLOSED", P.GATE_OPEN if is_open else P.GATE_CLOSED
    else:
        rel = ">" if ps > tau else "<="
        badge = f"gate {'OPEN' if is_open else 'CLOSED'}  patch {ps:.3f} {rel} tau {tau:.3f}"
        colour = P.GATE_OPEN if is_open else P.GATE_CLOSED
    (tw, th), _ = cv2.getTextSize(badge, P.FONT, 0.45, 1)
    cv2.rectangle(img, (4, 4), (14 + tw, 12 + th), colour, -1)
    cv2.putText(img, badge, (9, 8 + th), P.FONT, 0.45, (255, 255, 255), 1, cv2.LINE_AA)
    if rec.get("scene_score") is not None:
        P.label(img, f"scene score (cosine) {rec['scene_score']:.3f}", (8, H - 8), P.TEXT, scale=0.4)
    return img


def caption_lines(rec: dict[str, Any], header: dict[str, Any]) -> list[str]:
    """The caption's text: step and action, per-stage ms, the top cluster's belief."""
    goal = header.get("goal") or "?"
    line1 = f"step {rec.get('step', '?')}   {rec.get('action', '?')}   goal: {goal}"
    if rec.get("reason"):
        line1 += f"   ({rec['reason']})"
    ms = rec.get("stage_ms") or {}
    names = [s for s in STAGE_ORDER if s in ms] + sorted(k for k in ms if k not in STAGE_ORDER)
    line2 = "ms this step:  " + "  ".join(f"{n} {float(ms[n]):.1f}" for n in names) if names else "ms this step:  -"
    gate = rec.get("gate") or {}
    if gate.get("calls"):
        line2 += f"     gate skipped {gate.get('skips', 0)}/{gate['calls']}"
    clusters = rec.get("clusters") or []
    if clusters:
        top = max(clusters, key=lambda c: float(c.get("belief", 0.0)))
        status = cluster_status(top, float(header.get("tau_stop", 1.0)))
        label = f" (looks most like '{top['label']}')" if top.get("label") else ""
        n_obs = int(top.get("n_obs", 0))
        line3 = (f"highest belief: cluster #{top['id']}{label}, belief {float(top.get('belief', 0)):+.2f} log-odds "
                 f"({P.STATUS_WORDS[status]}), {n_obs} observation{'' if n_obs == 1 else 's'}")
        line3 += ("  COMMITTED" if top.get("committed") else "") + f"   ({len(clusters)} clusters)"
    else:
        line3 = "no clusters yet"
    return [line1, line2, line3]


def render_frame(record: dict[str, Any], header: dict[str, Any]) -> np.ndarray:
    """The whole frame (H, W, 3) uint8 RGB of one record; H, W = :func:`frame_size` (header)."""
    r = header["render"]
    H, W = frame_size(header)
    out = np.empty((H, W, 3), np.uint8)
    out[:] = P.BACKGROUND
    out[: r["panel_h"], : r["left_w"]] = render_left(record, header)
    out[: r["panel_h"], r["left_w"] :] = render_topdown(record, header, r["panel_h"])
    cv2.line(out, (r["left_w"], 0), (r["left_w"], r["panel_h"] - 1), (70, 70, 70), 1)
    lines = caption_lines(record, header)
    step_px = max(12, (r["caption_h"] - 6) // max(len(lines), 1))
    ms_top = record.get("clusters") or []
    for i, s in enumerate(lines):
        colour = P.TEXT
        if i == 2 and ms_top:
            top = max(ms_top, key=lambda c: float(c.get("belief", 0.0)))
            colour = P.STATUS[cluster_status(top, float(header.get("tau_stop", 1.0)))]
        cv2.putText(out, s, (8, r["panel_h"] + 4 + step_px * (i + 1) - 4), P.FONT, 0.45, colour, 1, cv2.LINE_AA)
    legend_h = legend_height(header)
    if legend_h:
        out[H - legend_h :] = render_legend(record, header, W, legend_h)
    return out

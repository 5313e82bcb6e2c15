"""Detections from per-object prompt scores (numpy only; shared by the sam3 and yolo-mobilesam detectors)."""

from __future__ import annotations

import numpy as np

from aecnav_cli.kinds import Detection


def detections_from_scores(masks: np.ndarray, per_prompt: np.ndarray, prompts: list[str], boxes: list | None) -> list[Detection]:
    """Detections from (K, H, W) masks and (K, P) prompt scores (column 0 = goal); empty masks dropped."""
    out = []
    for k in range(masks.shape[0]):
        if not masks[k].any():
            continue
        conf_scores = per_prompt[k, 1:]
        j = int(np.argmax(conf_scores)) if conf_scores.size else -1
        conf = float(conf_scores[j]) if j >= 0 else 0.0
        out.append(
            Detection(
                mask=masks[k],
                goal_score=float(per_prompt[k, 0]),
                confuser_score=conf,
                confuser_label=prompts[1 + j] if j >= 0 and conf > 0 else None,
                box_xyxy=tuple(float(v) for v in boxes[k]) if boxes is not None else None,
            )
        )
    return out

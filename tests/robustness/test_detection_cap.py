"""A detector's output is bounded: at most MAX_DETECTIONS_PER_FRAME detections and MAX_MASK_FRAMES of
mask area per frame reach the method; the excess is dropped and counted in the episode record."""

from __future__ import annotations

import time

import numpy as np

from aecnav_cli.kinds import Detection
from aecnav_cli.nav.perception import MAX_DETECTIONS_PER_FRAME, MAX_MASK_FRAMES, cap_detections

from . import faults

H, W = 6, 8


def _det(score: float, area: int = H * W) -> Detection:
    mask = np.zeros((H, W), dtype=bool)
    mask.flat[:area] = True
    return Detection(mask, score, 0.0)


def test_the_best_scored_are_kept_in_order_and_the_rest_counted():
    dets = [_det(s) for s in np.linspace(0, 1, 250)]
    kept, dropped = cap_detections(dets, H * W, max_count=100, max_mask_frames=1000)
    assert len(kept) == 100 and dropped == 150
    assert [d.goal_score for d in kept] == sorted(d.goal_score for d in kept)  # original order kept
    assert min(d.goal_score for d in kept) >= sorted(d.goal_score for d in dets)[150]  # the 100 best


def test_the_mask_area_cap_drops_the_lower_scored_full_frame_masks():
    big = H * W - 1  # 16 of them leave 16 pixels of the budget: too few for a 17th, enough for the small ones
    dets = [_det(0.9 - i * 0.01, area=big) for i in range(40)] + [_det(0.1, area=1) for _ in range(10)]
    kept, dropped = cap_detections(dets, H * W)
    assert sum(int(d.mask.sum()) for d in kept) <= MAX_MASK_FRAMES * H * W
    assert [d.goal_score for d in kept if d.mask.sum() == big] == [d.goal_score for d in dets[:MAX_MASK_FRAMES]]
    assert dropped == 40 - MAX_MASK_FRAMES  # the small masks still fit
    few = [_det(0.5) for _ in range(MAX_MASK_FRAMES)]
    assert cap_detections(few, H * W) == (few, 0)


def test_a_flooding_detector_costs_the_real_agent_little_and_is_counted_in_the_record():
    from aecnav_cli.episode.runner import EpisodeRunner
    from aecnav_cli.config import build_config

    reg = faults.faulty_registry()
    data = {"sim": {"type": "faulty-procedural", "width": 64, "height": 48, "num_scenes": 1, "episodes_per_scene": 1},
            "encoder": {"type": "faulty-oracle"}, "detector": {"type": "flood", "n_detections": 3000},
            "nav": {"gate": {"enabled": False}, "control": {"max_steps": 8}}, "run": {"workers": 1}}
    cfg = build_config(data, reg)
    runner = EpisodeRunner(cfg, registry=reg)
    try:
        spec = runner.episodes()[0]
        t0 = time.monotonic()
        rec = runner.run(spec)
        elapsed = time.monotonic() - t0
    finally:
        runner.close()
    assert rec["error"] is None, rec["traceback"]
    calls = rec["gate_calls"]  # the gate is off: the detector ran on every frame
    assert calls == rec["steps"] > 0
    assert rec["detections_capped"] == calls * (3000 - min(MAX_DETECTIONS_PER_FRAME, MAX_MASK_FRAMES))
    assert elapsed < 60, f"{elapsed:.1f} s for {calls} frames"

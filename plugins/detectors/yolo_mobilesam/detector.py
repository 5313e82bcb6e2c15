"""The baseline detector: boxes per prompt (YOLOv7 for COCO names, GroundingDINO otherwise), one
MobileSAM mask per box, then the same cross-prompt fusion as the ``sam3`` detector.

Scores: a box's detector confidence (YOLOv7 obj x cls, GroundingDINO's box score) is its score
for the prompt that produced it; objects found by several prompts are fused by mask IoU, so each
detection carries the goal score and the best confuser score
(:func:`~aecnav_plugins._perception_common.torch_ops.merge_prompt_instances`).
"""

from __future__ import annotations

import logging
import os
from typing import Any

import numpy as np

from aecnav_cli.kinds import Detection, Detector, Features, Observation
from aecnav_cli.trust import require_trust
from aecnav_plugins._perception_common import prompts_of, require
from aecnav_plugins._perception_common.detections import detections_from_scores
from aecnav_plugins.detectors.yolo_mobilesam import YoloMobileSamSettings

require("torch", backend="detector yolo-mobilesam", extra="baselines")

import torch  # noqa: E402

from aecnav_plugins._perception_common.torch_ops import merge_prompt_instances, resolve_device  # noqa: E402
from aecnav_plugins.detectors.yolo_mobilesam.boxes import GroundingDinoBoxes, Yolov7Boxes, match_prompt  # noqa: E402
from aecnav_plugins.detectors.yolo_mobilesam.coco import coco_name  # noqa: E402
from aecnav_plugins.detectors.yolo_mobilesam.segmenter import MobileSamSegmenter  # noqa: E402

log = logging.getLogger(__name__)

IOU_STRIDE = 4
"""Masks are compared at 1/4 resolution when fusing prompts (IoU is insensitive to it)."""


class YoloMobileSamDetector(Detector):
    """YOLOv7 / GroundingDINO boxes + MobileSAM masks; see the module docstring.

    ``yolo``, ``gdino`` and ``segmenter`` may be passed in (callables with the interfaces of
    :class:`Yolov7Boxes`, :class:`GroundingDinoBoxes`, :class:`MobileSamSegmenter`); otherwise they
    are built from the settings. GroundingDINO is loaded only when a prompt needs it.
    """

    def __init__(self, settings: YoloMobileSamSettings | None = None, *, yolo: Any = None, gdino: Any = None,
                 segmenter: Any = None):
        self.settings = s = settings or YoloMobileSamSettings()
        if yolo is None and s.yolov7_dir:  # refused before anything is loaded
            # YOLOv7's modules go on sys.path and its checkpoint unpickles whole modules: both run its code
            require_trust(s, "detector yolo-mobilesam", s.remote_code())
        self.device = resolve_device(s.device)
        self.segmenter = segmenter or MobileSamSegmenter(s.mobile_sam_checkpoint or None, self.device, s.allow_random_weights)
        if yolo is None and s.yolov7_dir:
            weights = s.yolov7_weights or os.path.join(s.yolov7_dir, "yolov7-e6e.pt")
            yolo = Yolov7Boxes(s.yolov7_dir, weights, self.device, s.yolov7_image_size, s.yolo_conf_threshold, s.yolo_iou_threshold)
        elif yolo is None:
            log.warning("yolo-mobilesam: no yolov7_dir configured; GroundingDINO detects COCO classes too (not VLFM's setup)")
        self.yolo = yolo
        self._gdino = gdino
        self.prompts: list[str] = []
        self._coco: list[str | None] = []

    @property
    def gdino(self) -> Any:
        """GroundingDINO, loaded on first use."""
        if self._gdino is None:
            s = self.settings
            self._gdino = GroundingDinoBoxes(s.gdino_model_id, self.device, s.gdino_box_threshold, s.gdino_text_threshold,
                                             revision=s.revision)
        return self._gdino

    def reset(self, goal: str, confusers: list[str], seed: int) -> None:
        """Route each prompt: YOLOv7 when it names a COCO class (and YOLOv7 is configured), else GroundingDINO."""
        self.prompts = prompts_of(goal, confusers)
        self._coco = [coco_name(p) if self.yolo is not None else None for p in self.prompts]

    def _boxes(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        s = self.settings
        boxes, scores, idx = [], [], []
        if any(self._coco):
            b, sc, names = self.yolo(rgb)
            for k, cname in enumerate(self._coco):
                if cname is None:
                    continue
                keep = np.array([n == cname for n in names], bool) & (sc >= s.coco_threshold)
                boxes.append(b[keep]), scores.append(sc[keep]), idx.append(np.full(int(keep.sum()), k))
        open_vocab = [k for k, c in enumerate(self._coco) if c is None]
        if open_vocab:
            sub = [self.prompts[k] for k in open_vocab]
            b, sc, phrases = self.gdino(rgb, sub)
            which = np.array([(lambda j: -1 if j is None else open_vocab[j])(match_prompt(p, sub)) for p in phrases], int)
            keep = (which >= 0) & (sc >= s.non_coco_threshold) if len(phrases) else np.zeros(0, bool)
            boxes.append(b[keep]), scores.append(sc[keep]), idx.append(which[keep])
        if not boxes:
            return np.zeros((0, 4), np.float32), np.zeros(0, np.float32), np.zeros(0, int)
        return (np.concatenate(boxes).reshape(-1, 4).astype(np.float32), np.concatenate(scores).astype(np.float32),
                np.concatenate(idx).astype(int))

    def detect(self, obs: Observation, features: Features | None) -> list[Detection]:
        """Instances of the goal and the confusers, masks at the observation resolution."""
        if not self.prompts:
            raise RuntimeError("YoloMobileSamDetector.detect() before reset(goal, confusers, seed)")
        boxes, scores, idx = self._boxes(obs.rgb)
        if len(boxes) == 0:
            return []
        order = np.argsort(-scores)[: self.settings.max_boxes]
        boxes, scores, idx = boxes[order], scores[order], idx[order]
        self.segmenter.set_image(obs.rgb)
        masks = self.segmenter.segment(boxes)  # (N, H, W) bool
        low = torch.from_numpy(np.ascontiguousarray(masks[:, ::IOU_STRIDE, ::IOU_STRIDE]))
        keep, per_prompt, _ = merge_prompt_instances(low, torch.from_numpy(scores), torch.from_numpy(idx),
                                                     len(self.prompts), self.settings.iou_match)
        k = keep.numpy()
        return detections_from_scores(masks[k], per_prompt.numpy(), self.prompts, boxes[k].tolist())

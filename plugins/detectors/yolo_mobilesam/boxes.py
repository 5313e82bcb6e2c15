"""Box proposers of the baseline: YOLOv7 (user checkout) and GroundingDINO (transformers).

Both return ``(boxes_xyxy_px (N, 4) float32, scores (N,) float32, names list[str])`` in the
observation's pixel frame. Imports torch; YOLOv7's own modules are imported from the checkout.
"""

from __future__ import annotations

import contextlib
import os
import sys
from typing import Any

import numpy as np
import torch

from aecnav_cli.errors import BackendUnavailable
from aecnav_plugins._perception_common import load_pretrained, one_line
from aecnav_plugins.detectors.yolo_mobilesam.coco import COCO_CLASSES

BACKEND = "detector yolo-mobilesam"


@contextlib.contextmanager
def _torch_load_full_pickle():
    """YOLOv7's ``attempt_load`` unpickles whole modules; torch >= 2.6 defaults to weights_only=True."""
    real = torch.load

    def load(*args, **kwargs):
        kwargs.setdefault("weights_only", False)
        return real(*args, **kwargs)

    torch.load = load
    try:
        yield
    finally:
        torch.load = real


class Yolov7Boxes:
    """YOLOv7 as VLFM runs it (``vlfm/vlm/yolov7.py``): resize to 640 x 448, letterbox, NMS, COCO names.

    Args:
        repo_dir: a WongKinYiu/yolov7 checkout (its ``models`` and ``utils`` packages are imported).
        weights: the checkpoint (``yolov7-e6e.pt``).
    """

    def __init__(self, repo_dir: str, weights: str, device: torch.device, image_size: int = 640,
                 conf_threshold: float = 0.25, iou_threshold: float = 0.45):
        how = "git clone https://github.com/WongKinYiu/yolov7 (GPL-3.0) and download yolov7-e6e.pt from its v0.1 release"
        if not os.path.isfile(os.path.join(repo_dir, "models", "experimental.py")):
            raise BackendUnavailable(f"{BACKEND}: yolov7_dir {repo_dir!r} is not a YOLOv7 checkout. To get it: {how}")
        if not os.path.isfile(weights):
            raise BackendUnavailable(f"{BACKEND}: YOLOv7 weights {weights!r} not found. To get them: {how}")
        if repo_dir not in sys.path:
            sys.path.insert(0, repo_dir)
        try:
            from models.experimental import attempt_load
            from utils.datasets import letterbox
            from utils.general import check_img_size, non_max_suppression, scale_coords
        except ImportError as exc:
            raise BackendUnavailable(f"{BACKEND}: importing YOLOv7 from {repo_dir} failed ({one_line(exc, 120)}); install its requirements.txt") from exc
        self._letterbox, self._nms, self._scale = letterbox, non_max_suppression, scale_coords
        self.device = device
        with _torch_load_full_pickle():
            self.model = attempt_load(weights, map_location=device).eval()
        self.half = device.type == "cuda"
        if self.half:
            self.model.half()
        self.image_size = check_img_size(image_size, s=int(self.model.stride.max()))
        self.conf_threshold, self.iou_threshold = conf_threshold, iou_threshold

    @torch.inference_mode()
    def __call__(self, rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[str]]:
        import cv2

        h0, w0 = rgb.shape[:2]
        small = cv2.resize(rgb, (640, 448), interpolation=cv2.INTER_AREA)  # as VLFM
        img = self._letterbox(small, new_shape=self.image_size)[0]
        x = torch.from_numpy(np.ascontiguousarray(img.transpose(2, 0, 1))).to(self.device)
        x = (x.half() if self.half else x.float())[None] / 255.0
        pred = self._nms(self.model(x)[0], self.conf_threshold, self.iou_threshold)[0]
        if pred is None or len(pred) == 0:
            return np.zeros((0, 4), np.float32), np.zeros(0, np.float32), []
        pred[:, :4] = self._scale(x.shape[2:], pred[:, :4], small.shape).round()
        boxes = pred[:, :4].float().cpu().numpy() * np.array([w0 / 640, h0 / 448, w0 / 640, h0 / 448], np.float32)
        names = [COCO_CLASSES[int(c)] for c in pred[:, 5].tolist()]
        return boxes.astype(np.float32), pred[:, 4].float().cpu().numpy(), names


class GroundingDinoBoxes:
    """GroundingDINO (transformers) with a caption ``"a . b . c ."``, as VLFM's server builds it."""

    def __init__(self, model_id: str, device: torch.device, box_threshold: float, text_threshold: float,
                 model: Any = None, processor: Any = None, revision: str | None = None):
        from transformers import AutoModelForZeroShotObjectDetection, AutoProcessor

        how = f"run once online, or `hf download {model_id}` (then HF_HUB_OFFLINE=1 works)"
        if model is None:
            model = load_pretrained(AutoModelForZeroShotObjectDetection.from_pretrained, model_id, backend=BACKEND,
                                    weights=f"GroundingDINO ({model_id})", how=how, revision=revision)
        if processor is None:
            processor = load_pretrained(AutoProcessor.from_pretrained, model_id, backend=BACKEND,
                                        weights=f"GroundingDINO processor ({model_id})", how=how, revision=revision)
        self.model = model.to(device).eval()
        if device.type == "cpu":
            self.model.float()  # one dtype on the CPU: transformers 5 loads the checkpoint's dtype
        self.processor = processor
        self.device = device
        self.box_threshold, self.text_threshold = box_threshold, text_threshold

    @staticmethod
    def caption(prompts: list[str]) -> str:
        """GroundingDINO's caption convention: lower case, ``" . "``-separated, ending with ``"."``."""
        return " . ".join(p.lower().strip(" .") for p in prompts) + " ."

    @torch.inference_mode()
    def __call__(self, rgb: np.ndarray, prompts: list[str]) -> tuple[np.ndarray, np.ndarray, list[str]]:
        from PIL import Image

        h0, w0 = rgb.shape[:2]
        inputs = self.processor(images=Image.fromarray(rgb), text=self.caption(prompts), return_tensors="pt").to(self.device)
        out = self.model(**inputs)
        res = self.processor.post_process_grounded_object_detection(
            out, inputs["input_ids"], threshold=self.box_threshold, text_threshold=self.text_threshold, target_sizes=[(h0, w0)]
        )[0]
        names = res["text_labels"] if "text_labels" in res else res["labels"]
        return res["boxes"].float().cpu().numpy(), res["scores"].float().cpu().numpy(), [str(n) for n in names]


def match_prompt(phrase: str, prompts: list[str]) -> int | None:
    """The prompt a GroundingDINO phrase refers to: exact, else the longest prompt the phrase contains."""
    p = " ".join(phrase.lower().split())
    lowered = [q.lower() for q in prompts]
    if p in lowered:
        return lowered.index(p)
    hits = [i for i, q in enumerate(lowered) if q in p or p in q]
    return max(hits, key=lambda i: len(lowered[i])) if hits else None

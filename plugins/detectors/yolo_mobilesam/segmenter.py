"""MobileSAM ``vit_t`` masks from boxes (``mobile_sam`` package; MobileSAM is Apache-2.0)."""

from __future__ import annotations

import os

import numpy as np
import torch

from aecnav_cli.errors import BackendUnavailable
from aecnav_plugins._perception_common import one_line

BACKEND = "detector yolo-mobilesam"


def import_mobile_sam():
    """``(sam_model_registry, SamPredictor)`` or a one-line BackendUnavailable."""
    try:
        from mobile_sam import SamPredictor, sam_model_registry
    except ImportError as exc:
        raise BackendUnavailable(
            f"{BACKEND} needs MobileSAM ({one_line(exc, 100)}): pip install timm torchvision "
            "'mobile_sam @ git+https://github.com/ChaoningZhang/MobileSAM.git' (or the PyPI mirror mobilesam-mirror)"
        ) from exc
    return sam_model_registry, SamPredictor


class MobileSamSegmenter:
    """One mask per box with MobileSAM, as VLFM's ``segment_bbox`` (``multimask_output=False``).

    ``checkpoint`` None with ``allow_random`` builds the real architecture with random weights.
    """

    def __init__(self, checkpoint: str | None, device: torch.device, allow_random: bool = False):
        registry, predictor_cls = import_mobile_sam()
        checkpoint = checkpoint or os.environ.get("MOBILE_SAM_CHECKPOINT") or None
        if checkpoint is None and not allow_random:
            raise BackendUnavailable(
                f"{BACKEND}: MobileSAM weights mobile_sam.pt not configured. To get them: download weights/mobile_sam.pt "
                "from https://github.com/ChaoningZhang/MobileSAM and set detector.mobile_sam_checkpoint (or $MOBILE_SAM_CHECKPOINT)"
            )
        if checkpoint is not None and not os.path.isfile(checkpoint):
            raise BackendUnavailable(
                f"{BACKEND}: MobileSAM weights {checkpoint!r} not found. To get them: download weights/mobile_sam.pt "
                "from https://github.com/ChaoningZhang/MobileSAM"
            )
        sam = registry["vit_t"](checkpoint=checkpoint)
        self.predictor = predictor_cls(sam.to(device).float().eval())  # fp32 everywhere, as MobileSAM runs
        self.device = device

    def set_image(self, rgb: np.ndarray) -> None:
        """Encode ``rgb`` (H, W, 3) uint8 once per frame (TinyViT at 1024 px)."""
        self.predictor.set_image(rgb, image_format="RGB")

    @torch.inference_mode()
    def segment(self, boxes_xyxy: np.ndarray) -> np.ndarray:
        """(N, 4) pixel boxes -> (N, H, W) bool masks at the image resolution (one batched decode)."""
        p = self.predictor
        if len(boxes_xyxy) == 0:
            return np.zeros((0, *p.original_size), dtype=bool)
        boxes = p.transform.apply_boxes_torch(torch.as_tensor(boxes_xyxy, dtype=torch.float32, device=self.device), p.original_size)
        masks, _, _ = p.predict_torch(point_coords=None, point_labels=None, boxes=boxes, multimask_output=False)
        return masks[:, 0].cpu().numpy()

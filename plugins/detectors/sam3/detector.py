"""SAM3 instance detection for the goal and its confusers (transformers ``Sam3Model``).

Two ways in, same decoder:
- ``features.shared["sam3_vision"]`` present (the C-RADIOv4 encoder): a
  :class:`~aecnav_plugins._perception_common.LazyFeatures` whose value is a (1, C, h, w) float32
  tensor, C = SAM3's ViT width (1024), that stands in for SAM3's ViT trunk output. It goes through
  ``model.vision_encoder.neck`` (the FPN) and on into the DETR encoder/decoder and mask decoder;
  SAM3's ViT never runs. With ``shared_grid="trunk"`` the features are first resampled (bilinear)
  to the grid of SAM3's own trunk, ``image_size / patch_size`` (72 x 72 for ``facebook/sam3``): the
  neck, the DETR stages and the mask decoder were trained on that grid, and NVIDIA's RADIO + SAM3
  demo (mranzinger/sam3-radio) feeds RADIO 1152 px to produce exactly it (docs/perception.md).
- otherwise SAM3 encodes ``obs.rgb`` itself at ``resolution`` x ``resolution``.

All prompts (goal first, then up to three confusers) run as one batch over the same vision
features; instances are fused across prompts by mask IoU, so each detection carries the goal score
and the best confuser score (:func:`~aecnav_plugins._perception_common.torch_ops.merge_prompt_instances`).
Scores are SAM3's ``sigmoid(pred_logit) * sigmoid(presence_logit)``.
"""

from __future__ import annotations

import contextlib
from typing import Any

import numpy as np

from aecnav_cli.kinds import Detection, Detector, Features, Observation
from aecnav_plugins._perception_common import load_pretrained, prompts_of, require
from aecnav_plugins._perception_common.detections import detections_from_scores
from aecnav_plugins.detectors.sam3 import Sam3Settings

_BACKEND = "detector sam3"

require("torch", backend=_BACKEND, extra="sam3")
require("transformers", backend=_BACKEND, extra="sam3")

import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402

from aecnav_plugins._perception_common.torch_ops import (  # noqa: E402
    image_tensor,
    masks_to_image,
    merge_prompt_instances,
    resolve_device,
)


def trunk_grid(config: Any) -> tuple[int, int]:
    """(h, w) tokens of SAM3's ViT trunk for a ``Sam3Config``: its image_size / patch_size (72 x 72)."""
    vit = config.vision_config.backbone_config
    side = int(vit.image_size) // int(vit.patch_size)
    return side, side


def resample_grid(trunk: torch.Tensor, grid_hw: tuple[int, int]) -> torch.Tensor:
    """(1, C, h, w) trunk features -> (1, C, *grid_hw), bilinear (antialiased when shrinking)."""
    if tuple(trunk.shape[-2:]) == tuple(grid_hw):
        return trunk
    shrink = trunk.shape[-2] > grid_hw[0] or trunk.shape[-1] > grid_hw[1]
    return F.interpolate(trunk, size=tuple(grid_hw), mode="bilinear", align_corners=False, antialias=shrink)


def text_embeds_arg(text_output: Any) -> torch.Tensor:
    """What ``Sam3Model.forward(text_embeds=...)`` takes, on every transformers release since 5.0.

    ``get_text_features`` returns an output whose ``pooler_output`` (P, L, D) is the projected text.
    transformers 5.0 to 5.5 use ``text_embeds`` as that tensor (and the docstring still says so);
    5.12 to 5.27 read ``text_embeds.pooler_output``. The tensor is returned with a
    ``pooler_output`` attribute naming itself (a detached alias, so no reference cycle), which both
    readings accept, so no version has to be detected.
    """
    pooled = text_output if isinstance(text_output, torch.Tensor) else text_output.pooler_output
    pooled.pooler_output = pooled.detach()
    return pooled


def _sam3_classes():
    try:
        from transformers import Sam3Model, Sam3Processor
        from transformers.models.sam3.modeling_sam3 import Sam3VisionEncoderOutput
    except ImportError as exc:  # transformers older than 5.0
        from aecnav_cli.errors import BackendUnavailable

        raise BackendUnavailable(
            f"{_BACKEND} needs transformers with Sam3Model (5.4 to 5.27.1; 5.0 to 5.3 also need torchvision): pip install 'aecnav[sam3]' ({exc})"
        ) from exc
    return Sam3Model, Sam3Processor, Sam3VisionEncoderOutput


class Sam3Detector(Detector):
    """SAM3 prompted with the goal and its confusers; see the module docstring.

    ``model`` and ``tokenizer`` may be passed in (tests build tiny random ones); otherwise they are
    loaded from ``settings.model_id`` once per process. ``tokenizer(texts, padding=..., max_length=...,
    truncation=True, return_tensors="pt")`` must return ``input_ids`` and ``attention_mask``.
    """

    def __init__(self, settings: Sam3Settings | None = None, *, model: Any = None, tokenizer: Any = None):
        self.settings = settings or Sam3Settings()
        Sam3Model, Sam3Processor, self._VisionOutput = _sam3_classes()
        self.device = resolve_device(self.settings.device)
        how = f"request access at https://huggingface.co/{self.settings.model_id}, then `hf auth login` and run once online (or `hf download {self.settings.model_id}`)"
        if model is None:
            model = load_pretrained(
                Sam3Model.from_pretrained, self.settings.model_id, backend=_BACKEND,
                weights=f"SAM3 ({self.settings.model_id})", how=how, revision=self.settings.revision,
            )
        if tokenizer is None:
            tokenizer = load_pretrained(
                Sam3Processor.from_pretrained, self.settings.model_id, backend=_BACKEND,
                weights=f"SAM3 processor ({self.settings.model_id})", how=how, revision=self.settings.revision,
            ).tokenizer
        self.model = model.to(self.device).eval()
        if not self._bf16():
            self.model.float()  # one dtype on the CPU: transformers 5 loads the checkpoint's dtype
        self.tokenizer = tokenizer
        self.trunk_channels = int(self.model.config.vision_config.backbone_config.hidden_size)
        self.trunk_grid = trunk_grid(self.model.config)
        """(h, w) grid SAM3's heads were trained on; shared features are resampled to it (shared_grid="trunk")."""
        self.last_shared_grid: tuple[int, int] | None = None
        """The (h, w) grid the neck received from shared features at the last detect() (tests, benchmarks)."""
        self.prompts: list[str] = []
        self._text_embeds: Any = None
        self._text_mask: torch.Tensor | None = None
        self.text_encodings = 0
        """How many times prompts were embedded (once per episode)."""
        self.last_used_shared = False
        """Whether the last detect() consumed shared features (for tests and benchmarks)."""

    def _bf16(self) -> bool:
        return self.settings.precision == "bf16" or (self.settings.precision == "auto" and self.device.type == "cuda")

    def _autocast(self):
        if self._bf16():
            return torch.autocast(self.device.type, dtype=torch.bfloat16)
        return contextlib.nullcontext()

    @torch.inference_mode()
    def reset(self, goal: str, confusers: list[str], seed: int) -> None:
        """Embed the goal and up to three confusers once for the episode."""
        self.prompts = prompts_of(goal, confusers)
        tok = self.tokenizer(
            self.prompts, padding="max_length", max_length=self.settings.max_text_tokens,
            truncation=True, return_tensors="pt",
        )
        ids = tok["input_ids"].to(self.device)
        self._text_mask = tok["attention_mask"].to(self.device)
        with self._autocast():
            self._text_embeds = text_embeds_arg(self.model.get_text_features(input_ids=ids, attention_mask=self._text_mask, return_dict=True))
        self.text_encodings += 1

    def _vision_embeds(self, obs: Observation, features: Features | None):
        shared = features.shared.get("sam3_vision") if (features is not None and self.settings.use_shared_features) else None
        self.last_used_shared = shared is not None
        if shared is not None:
            trunk = shared() if callable(shared) else shared
            if trunk.ndim != 4 or trunk.shape[1] != self.trunk_channels:
                raise ValueError(
                    f"shared['sam3_vision'] must be (1, {self.trunk_channels}, h, w) SAM3-trunk features, got {tuple(trunk.shape)}"
                )
            trunk = trunk.to(self.device, torch.float32)
            if self.settings.shared_grid == "trunk":
                trunk = resample_grid(trunk, self.trunk_grid)
            self.last_shared_grid = tuple(trunk.shape[-2:])
            fpn, pos = self.model.vision_encoder.neck(trunk)
            return self._VisionOutput(fpn_hidden_states=fpn, fpn_position_encoding=pos)
        side = self.settings.resolution
        pixels = image_tensor(obs.rgb, (side, side), self.device, mean=(0.5, 0.5, 0.5), std=(0.5, 0.5, 0.5))
        return self.model.get_vision_features(pixel_values=pixels)

    @torch.inference_mode()
    def detect(self, obs: Observation, features: Features | None) -> list[Detection]:
        """Instances of the goal and the confusers in ``obs``, masks at the observation resolution."""
        if self._text_embeds is None:
            raise RuntimeError("Sam3Detector.detect() before reset(goal, confusers, seed)")
        p = len(self.prompts)
        with self._autocast():
            vision = self._vision_embeds(obs, features)
            batched = self._VisionOutput(
                fpn_hidden_states=tuple(f.expand(p, -1, -1, -1) for f in vision.fpn_hidden_states),
                fpn_position_encoding=tuple(e.expand(p, -1, -1, -1) for e in vision.fpn_position_encoding),
            )
            out = self.model(vision_embeds=batched, text_embeds=self._text_embeds, attention_mask=self._text_mask)
        scores = (out.pred_logits.float().sigmoid() * out.presence_logits.float().sigmoid()).flatten()  # (P*Q,)
        q = out.pred_logits.shape[1]
        mask_logits = out.pred_masks.float().flatten(0, 1)  # (P*Q, h, w)
        boxes = out.pred_boxes.float().flatten(0, 1)  # (P*Q, 4) xyxy in [0, 1]
        prompt_idx = torch.arange(p, device=scores.device).repeat_interleave(q)
        sel = torch.nonzero(scores >= self.settings.min_score).flatten()
        if sel.numel() == 0:
            return []
        low_res = mask_logits[sel] > self.settings.mask_threshold
        keep, per_prompt, _ = merge_prompt_instances(low_res, scores[sel], prompt_idx[sel], p, self.settings.iou_match)
        keep = keep[: self.settings.max_detections]
        per_prompt = per_prompt[: self.settings.max_detections]
        h_img, w_img = obs.rgb.shape[:2]
        masks = masks_to_image(mask_logits[sel][keep.to(sel.device)], (h_img, w_img), self.settings.mask_threshold)
        px_boxes = (boxes[sel][keep.to(sel.device)].cpu().numpy() * np.array([w_img, h_img, w_img, h_img])).tolist()
        return detections_from_scores(masks, per_prompt.numpy(), self.prompts, px_boxes)

    def close(self) -> None:
        self._text_embeds = None


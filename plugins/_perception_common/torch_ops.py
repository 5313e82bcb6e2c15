"""Torch helpers of the real perception backends: device, image tensors, cosines, masks.

Imported by factory modules only (it imports torch).
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import torch
import torch.nn.functional as F

from aecnav_plugins._perception_common import resolve_device_name


def resolve_device(name: str) -> torch.device:
    """``"auto"`` -> cuda when available, else cpu; ``"cuda:1"``, ``"cpu"`` as given."""
    return torch.device(resolve_device_name(name, torch.cuda.is_available))


def image_tensor(
    rgb: np.ndarray,
    size_hw: tuple[int, int],
    device: torch.device,
    mean: Sequence[float] | None = None,
    std: Sequence[float] | None = None,
    mode: str = "bilinear",
) -> torch.Tensor:
    """(H, W, 3) uint8 RGB -> (1, 3, h, w) float32 on ``device``, resized to ``size_hw`` (``mode``:
    bilinear, or bicubic as LAVIS/BLIP-2 preprocess), antialiased.

    Values in [0, 1], then ``(x - mean) / std`` per channel when ``mean``/``std`` are given.
    The resize ignores the aspect ratio, as the SigLIP, BLIP-2 and SAM3 processors do.
    """
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"expected an (H, W, 3) uint8 RGB image, got {rgb.shape} {rgb.dtype}")
    x = torch.from_numpy(np.ascontiguousarray(rgb)).to(device).permute(2, 0, 1)[None].float() / 255.0
    if tuple(x.shape[-2:]) != tuple(size_hw):
        x = F.interpolate(x, size=tuple(size_hw), mode=mode, align_corners=False, antialias=True)
        x = x.clamp_(0.0, 1.0)
    if mean is not None and std is not None:
        m = torch.tensor(mean, dtype=x.dtype, device=device).view(1, 3, 1, 1)
        s = torch.tensor(std, dtype=x.dtype, device=device).view(1, 3, 1, 1)
        x = (x - m) / s
    return x


def cosine(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """Cosine of every row of ``a`` (..., D) with every row of ``b`` (K, D) -> (..., K), float32."""
    a = F.normalize(a.float(), dim=-1)
    b = F.normalize(b.float(), dim=-1)
    return a @ b.T


def masks_to_image(mask_logits: torch.Tensor, size_hw: tuple[int, int], threshold: float = 0.0) -> np.ndarray:
    """(K, h, w) mask logits -> (K, H, W) bool at the observation resolution (bilinear, then > threshold)."""
    if mask_logits.shape[0] == 0:
        return np.zeros((0, *size_hw), dtype=bool)
    up = F.interpolate(mask_logits[:, None].float(), size=tuple(size_hw), mode="bilinear", align_corners=False)
    return (up[:, 0] > threshold).cpu().numpy()


def mask_iou(a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
    """IoU of every mask of ``a`` (N, h, w) bool with every mask of ``b`` (M, h, w) bool -> (N, M)."""
    fa = a.flatten(1).float()
    fb = b.flatten(1).float()
    inter = fa @ fb.T
    union = fa.sum(1)[:, None] + fb.sum(1)[None, :] - inter
    return torch.where(union > 0, inter / union.clamp(min=1.0), torch.zeros_like(inter))


def merge_prompt_instances(
    masks: torch.Tensor, scores: torch.Tensor, prompt_idx: torch.Tensor, num_prompts: int, iou_match: float
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Fuse the instances found by several prompts into objects scored against every prompt.

    The detector is prompted with the goal (prompt 0) and its confusers (1..); the same object is
    usually found by several prompts. Greedy NMS over all instances (best score first, mask IoU >=
    ``iou_match``) picks one representative per object; the object's score for prompt k is the best
    score of a prompt-k instance overlapping it by ``iou_match`` (0 when none does).

    Args:
        masks: (N, h, w) bool instance masks at a common (low) resolution.
        scores: (N,) float in [0, 1].
        prompt_idx: (N,) long, the prompt that produced each instance.
        num_prompts: P, goal included.
        iou_match: IoU at which two instances are the same object.

    Returns:
        keep: (K,) long indices of the representatives into the N instances, best first;
        per_prompt: (K, P) float, the object's score for each prompt;
        iou: (K, N) float, IoU of each representative with every instance.
    """
    n = int(scores.shape[0])
    if n == 0:
        return (
            torch.zeros(0, dtype=torch.long),
            torch.zeros(0, num_prompts),
            torch.zeros(0, 0),
        )
    order = torch.argsort(scores, descending=True)
    iou = mask_iou(masks, masks)
    suppressed = torch.zeros(n, dtype=torch.bool)
    keep: list[int] = []
    # A loop over instances (at most a few hundred), not over pixels.
    for i in order.tolist():
        if suppressed[i]:
            continue
        keep.append(i)
        suppressed |= iou[i].cpu() >= iou_match
    keep_t = torch.tensor(keep, dtype=torch.long)
    iou_k = iou[keep_t].cpu()
    match = iou_k >= iou_match  # (K, N); each representative matches itself
    onehot = F.one_hot(prompt_idx.cpu().long(), num_prompts).bool()  # (N, P)
    contrib = scores.cpu().float()[None, :, None] * (match[:, :, None] & onehot[None]).float()  # (K, N, P)
    per_prompt = contrib.amax(dim=1)
    return keep_t, per_prompt, iou_k

"""A small stand-in for NVlabs RADIO's ``RADIOModel`` with its documented output structure.

The RADIO code is not on PyPI and its weights cannot be downloaded here, so the encoder is tested
against this module, which reproduces what ``radio/radio_model.py`` and the adaptors do:

- input in [0, 1], normalised inside by an input conditioner (OpenAI-CLIP mean/std) that casts the
  image to the checkpoint's ``dtype`` (``radio/input_conditioner.py``);
- the patch tokens pass through ``feature_normalizer`` (PHI-S: ``(x - mean) @ tx.T``,
  ``radio/feature_normalizer.py``); the summary tokens do not;
- ``forward(x)`` -> ``RadioOutput(summary, features)`` (features NLC) or, with adaptors,
  ``{"backbone": RadioOutput, name: adaptor(AdaptorInput(images, summary=all_summary[:, head_idx],
  features=normalised all_feat))}``; adaptor outputs are cast with ``.to(torch.float32)``;
- ``hub_dtype``: what ``hubconf.py`` does with the checkpoint's ``args.dtype``: the backbone, the
  conditioner and the normaliser in that dtype, the adaptors left in float32; the adaptors cast
  their inputs to their own dtype, as ``GenericAdaptor.forward`` does;
- attributes ``patch_size``, ``min_resolution_step``, ``adaptors`` (an ``nn.ModuleDict``);
- the siglip2-g adaptor has ``head_mlp``, ``feat_mlp``, ``tokenizer(list[str]) -> BatchEncoding``
  and ``encode_text(tokens, normalize=False)``.

Only the widths are toy-sized; the backbone is a patchify conv, not a ViT.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
from torch import nn


class RadioOutput(NamedTuple):
    summary: torch.Tensor
    features: torch.Tensor

    def to(self, *args, **kwargs) -> "RadioOutput":
        return RadioOutput(self.summary.to(*args, **kwargs), self.features.to(*args, **kwargs))


class AdaptorInput(NamedTuple):
    images: torch.Tensor
    summary: torch.Tensor
    features: torch.Tensor
    feature_fmt: str = "NLC"
    patch_size: int = 16


def _mlp(d_in: int, d_out: int) -> nn.Module:
    return nn.Sequential(nn.Linear(d_in, 32), nn.GELU(), nn.Linear(32, d_out))


class SiglipAdaptorStandIn(nn.Module):
    """The siglip2-g adaptor: summary and feature MLPs plus a text tower (here an embedding bag)."""

    def __init__(self, embed_dim: int, text_dim: int, head_idx: int):
        super().__init__()
        self.head_idx = head_idx
        self.head_mlp = _mlp(embed_dim, text_dim)
        self.feat_mlp = _mlp(embed_dim, text_dim)
        self.words = nn.EmbeddingBag(997, text_dim)
        self.text_calls = 0

    def tokenizer(self, texts: list[str]):
        from transformers import BatchEncoding

        ids = [[sum(map(ord, w)) % 997 for w in t.split()] + [0] * (8 - len(t.split())) for t in texts]
        return BatchEncoding({"input_ids": torch.tensor([i[:8] for i in ids])})

    def encode_text(self, tokens, normalize: bool = False) -> torch.Tensor:
        self.text_calls += 1
        emb = self.words(tokens["input_ids"])
        return nn.functional.normalize(emb, dim=-1) if normalize else emb

    def forward(self, inp: AdaptorInput) -> RadioOutput:
        dt = self.head_mlp[0].weight.dtype
        return RadioOutput(self.head_mlp(inp.summary.to(dt)), self.feat_mlp(inp.features.to(dt)))


class Sam3AdaptorStandIn(nn.Module):
    """The sam3 adaptor: a feature MLP to SAM3's trunk width (the summary head is unused by SAM3)."""

    def __init__(self, embed_dim: int, sam3_dim: int, head_idx: int):
        super().__init__()
        self.head_idx = head_idx
        self.head_mlp = _mlp(embed_dim, sam3_dim)
        self.feat_mlp = _mlp(embed_dim, sam3_dim)
        self.calls = 0

    def forward(self, inp: AdaptorInput) -> RadioOutput:
        self.calls += 1
        dt = self.head_mlp[0].weight.dtype
        return RadioOutput(self.head_mlp(inp.summary.to(dt)), self.feat_mlp(inp.features.to(dt)))


class FeatureNormalizerStandIn(nn.Module):
    """RADIO's ``FeatureNormalizer``: ``(x - mean) @ tx.T`` with buffers ``mean`` (C,), ``tx`` (C, C)."""

    def __init__(self, embed_dim: int):
        super().__init__()
        self.register_buffer("mean", torch.randn(embed_dim) * 0.5)
        self.register_buffer("tx", torch.eye(embed_dim) * 2.0 + torch.randn(embed_dim, embed_dim) * 0.3)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return (x - self.mean) @ self.tx.T


class InputConditionerStandIn(nn.Module):
    """RADIO's ``InputConditioner``: ``(x - mean) / std``, then cast to ``dtype`` when set."""

    def __init__(self, dtype: torch.dtype | None = None):
        super().__init__()
        self.dtype = dtype
        self.register_buffer("norm_mean", torch.tensor([0.48145466, 0.4578275, 0.40821073]).view(1, 3, 1, 1))
        self.register_buffer("norm_std", torch.tensor([0.26862954, 0.26130258, 0.27577711]).view(1, 3, 1, 1))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        y = (x - self.norm_mean) / self.norm_std
        return y.to(self.dtype) if self.dtype is not None else y


class RadioStandIn(nn.Module):
    """RADIOModel-shaped: two summary (CLS) tokens, patch features, adaptors by name."""

    patch_size = 16
    min_resolution_step = 16

    def __init__(self, embed_dim: int = 24, text_dim: int = 16, sam3_dim: int = 32, seed: int = 0,
                 hub_dtype: torch.dtype | None = None):
        super().__init__()
        torch.manual_seed(seed)
        self.embed_dim = embed_dim
        self.input_conditioner = InputConditionerStandIn()
        self.patchify = nn.Conv2d(3, embed_dim, self.patch_size, stride=self.patch_size)
        self.cls = nn.Linear(embed_dim, 2 * embed_dim)
        self.feature_normalizer = FeatureNormalizerStandIn(embed_dim)
        if hub_dtype is not None:  # hubconf.py: mod.to(dtype=dtype); conditioner.dtype = dtype; FeatureNormalizer(dtype=dtype)
            for m in (self.patchify, self.cls, self.feature_normalizer):
                m.to(hub_dtype)
            self.input_conditioner.dtype = hub_dtype
        self.adaptors = nn.ModuleDict(
            {"siglip2-g": SiglipAdaptorStandIn(embed_dim, text_dim, 0), "sam3": Sam3AdaptorStandIn(embed_dim, sam3_dim, 1)}
        )

    def tokens(self, x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """(all_summary (B, 2, C), raw patch tokens (B, N, C)): what the backbone emits, before the normaliser."""
        x = self.input_conditioner(x)
        feat = self.patchify(x).flatten(2).transpose(1, 2)  # (B, N, C) NLC
        all_summary = self.cls(feat.mean(1)).view(-1, 2, self.embed_dim)  # (B, 2 teachers, C)
        return all_summary, feat

    def forward(self, x: torch.Tensor):
        all_summary, raw = self.tokens(x)
        feat = self.feature_normalizer(raw)
        ret = RadioOutput(all_summary.flatten(1), feat)
        if not self.adaptors:
            return ret
        out = {"backbone": ret}
        for name, adaptor in self.adaptors.items():
            ada_input = AdaptorInput(images=x, summary=all_summary[:, adaptor.head_idx].float(), features=feat)
            out[name] = adaptor(ada_input).to(torch.float32)
        return out

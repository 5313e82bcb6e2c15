"""C-RADIOv4 encoder: scene score, patch scores and lazy SAM3-adaptor features from one pass.

Per frame (paper Eq. 1-3), with the image resized to ``resolution`` x ``resolution`` in [0, 1]
(RADIO normalises internally):

- ``out = radio(x)`` -> ``{"backbone": (summary, features), "siglip2-g": (summary, features)}``;
- scene score = cos(``out["siglip2-g"].summary``, e_g);
- patch scores = cos(``head_mlp(t_i)``, e_g) on the (h, w) = (res/16, res/16) grid: the language
  adaptor's *summary* MLP applied to every patch token t_i ("the same adaptor f", Eq. 3; the RADSeg
  recipe). t_i is the patch token as the backbone emits it, *before* RADIO's ``feature_normalizer``
  (PHI-S): RADIO feeds that MLP the raw summary token (``radio_model.py`` ``_extract_final``: only
  ``all_feat`` passes the normaliser), so the raw patch token is the input it was trained on; the
  normalised ``out["backbone"].features`` are what the adaptors' *feature* MLPs read, and RADIO's
  forward hands them those. The raw tokens are taken with a forward hook on ``feature_normalizer``
  (an ``nn.Identity`` in checkpoints without one, where the two are the same tensor).
  ``patch_projection="feature_head"`` uses the adaptor's patch features instead;
- ``shared["sam3_vision"]``: a :class:`~aecnav_plugins._perception_common.LazyFeatures`. Its value
  is the ``sam3`` adaptor's output, a (1, C, h', w') float32 tensor on the encoder's device
  (C = 1024, SAM3's ViT width; h', w' = the patch grid times the adaptor's upsample factor, 42 x 42
  at 672 px), i.e. a drop-in for SAM3's ViT trunk output. It is computed on first access only: the
  ``sam3`` adaptor is wrapped in :class:`DeferredAdaptor`, so RADIO's forward hands it the exact
  ``AdaptorInput`` it builds and gets a thunk back. A closed gate never touches it and pays nothing.

The goal text is embedded once per episode, with the hub adaptor's own tokenizer and text tower
(``adaptor.tokenizer`` / ``adaptor.encode_text``, which canonicalise prompts) or, for Hugging Face
checkpoints whose adaptors have none, the SigLIP2 text tower of ``text_model_id``.
"""

from __future__ import annotations

import contextlib
import math
from typing import Any

import numpy as np

from aecnav_cli.kinds import Encoder, Features, Observation
from aecnav_plugins._perception_common import LazyFeatures, canonical_prompt, require
from aecnav_plugins.encoders.radio import RadioSettings

require("torch", backend="encoder c-radio-v4", extra="radio")

import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402
from torch import nn  # noqa: E402

from aecnav_plugins._perception_common.siglip_text import SiglipTextEmbedder  # noqa: E402
from aecnav_plugins._perception_common.torch_ops import cosine, image_tensor, resolve_device  # noqa: E402
from aecnav_plugins.encoders.radio.loading import BACKEND, load_radio, load_text_tower  # noqa: E402


class _LazyAdaptorOutput(LazyFeatures):
    """What :class:`DeferredAdaptor` returns to RADIO's forward; ``.to()`` is a no-op RADIO calls."""

    __slots__ = ()

    def to(self, *args: Any, **kwargs: Any) -> "_LazyAdaptorOutput":
        return self


class DeferredAdaptor(nn.Module):
    """Wraps a RADIO adaptor so that RADIO's forward defers it: returns a thunk, not its output."""

    def __init__(self, adaptor: nn.Module, autocast_fn: Any):
        super().__init__()
        self.inner = adaptor
        self._autocast_fn = autocast_fn
        self.calls = 0
        """How many times the real adaptor ran."""
        if hasattr(adaptor, "head_idx"):  # RADIO reads it to pick the adaptor's summary token
            self.head_idx = adaptor.head_idx

    def _run(self, ada_input: Any) -> Any:
        self.calls += 1
        with torch.inference_mode(), self._autocast_fn():
            return self.inner(ada_input)

    def forward(self, ada_input: Any) -> _LazyAdaptorOutput:
        return _LazyAdaptorOutput(lambda: self._run(ada_input), "radio sam3 adaptor")


def _to_nchw(feats: torch.Tensor, grid_hw: tuple[int, int]) -> torch.Tensor:
    """(B, N, C) NLC on a grid_hw grid (times an integer upsample factor) -> (B, C, h, w) float32."""
    if feats.ndim == 4:
        return feats.float()
    b, n, c = feats.shape
    u = math.isqrt(n // (grid_hw[0] * grid_hw[1]))
    h, w = grid_hw[0] * u, grid_hw[1] * u
    if h * w != n:
        raise ValueError(f"sam3 adaptor returned {n} tokens, not a multiple of the {grid_hw} patch grid")
    return feats.float().transpose(1, 2).reshape(b, c, h, w).contiguous()


def _param_dtype(module: nn.Module) -> torch.dtype:
    """The dtype of a module's first parameter (RADIO's GenericAdaptor casts its inputs to it too)."""
    return next(module.parameters()).dtype


class _NormalizerInput:
    """Forward hook on RADIO's ``feature_normalizer``: keeps the patch tokens it was given (raw, pre PHI-S)."""

    def __init__(self) -> None:
        self.tokens: torch.Tensor | None = None

    def __call__(self, module: nn.Module, args: tuple, output: Any) -> None:
        self.tokens = args[0]


class RadioEncoder(Encoder):
    """C-RADIOv4 + SigLIP2-g + SAM3 adaptors; see the module docstring.

    ``model`` may be passed in (tests use a stand-in with RADIO's output structure); otherwise it
    is loaded per ``settings`` once. ``text_fn``/``tokenizer`` override the text tower.
    """

    def __init__(self, settings: RadioSettings | None = None, *, model: Any = None, text_fn: Any = None, tokenizer: Any = None):
        self.settings = s = settings or RadioSettings()
        self.device = resolve_device(s.device)
        if model is None:
            model = load_radio(s)
        inner = getattr(model, "radio_model", model)  # the HF wrapper keeps the RADIOModel here
        if s.language_adaptor not in inner.adaptors:
            raise ValueError(f"{BACKEND}: the model has no '{s.language_adaptor}' adaptor (has: {list(inner.adaptors)})")
        step = int(getattr(inner, "min_resolution_step", inner.patch_size))
        if s.resolution % step:
            raise ValueError(f"{BACKEND}: resolution {s.resolution} is not a multiple of {step}; try {round(s.resolution / step) * step}")
        self.patch_size = int(inner.patch_size)
        self.grid = (s.resolution // self.patch_size, s.resolution // self.patch_size)
        self.sam3: DeferredAdaptor | None = None
        if s.sam3_adaptor:
            if s.sam3_adaptor not in inner.adaptors:
                raise ValueError(f"{BACKEND}: the model has no '{s.sam3_adaptor}' adaptor (has: {list(inner.adaptors)})")
            adaptor = inner.adaptors[s.sam3_adaptor]
            if isinstance(adaptor, DeferredAdaptor):  # a model shared with an earlier encoder
                adaptor = adaptor.inner
            self.sam3 = DeferredAdaptor(adaptor, self._autocast)
            inner.adaptors[s.sam3_adaptor] = self.sam3
        self.model = model.to(self.device).eval()
        if not self._bf16():
            # one dtype: the hub build casts the backbone (and its normaliser) to the checkpoint's
            # dtype while the adaptors stay float32; without autocast the mixed model cannot run
            self.model.float()
            conditioner = getattr(inner, "input_conditioner", None)
            if getattr(conditioner, "dtype", None) is not None:  # it casts the image to this dtype
                conditioner.dtype = torch.float32
        self._raw_tokens = _NormalizerInput()
        normalizer = getattr(inner, "feature_normalizer", None)
        if normalizer is None:
            raise ValueError(f"{BACKEND}: the model has no feature_normalizer (not a RADIOModel: {type(inner).__name__})")
        normalizer.register_forward_hook(self._raw_tokens)
        self.language = inner.adaptors[s.language_adaptor]
        if text_fn is None and hasattr(self.language, "encode_text"):
            self._embed = self._embed_with_adaptor
        else:
            if text_fn is None:
                text_fn, tokenizer = load_text_tower(s, self.device)
            if isinstance(text_fn, nn.Module) and not self._bf16():
                text_fn.float()  # transformers 5 loads in the checkpoint's dtype
            self._siglip = SiglipTextEmbedder(text_fn, tokenizer, self.device, s.prompt_template)
            self._embed = self._siglip.embed
        self.text_calls = 0
        """How many times the goal text was embedded (once per episode)."""
        self.goal_embedding: torch.Tensor | None = None
        """(1, D) unit goal embedding e_g in the language adaptor's space."""

    def _bf16(self) -> bool:
        s = self.settings
        return s.precision == "bf16" or (s.precision == "auto" and self.device.type == "cuda")

    def _autocast(self):
        if self._bf16():
            return torch.autocast(self.device.type, dtype=torch.bfloat16)
        return contextlib.nullcontext()

    @torch.inference_mode()
    def _embed_with_adaptor(self, names: list[str]) -> torch.Tensor:
        prompts = [canonical_prompt(self.settings.prompt_template.format(n.replace("_", " "))) for n in names]
        tokens = self.language.tokenizer(prompts).to(self.device)
        return F.normalize(self.language.encode_text(tokens).float(), dim=-1)

    def reset(self, goal: str, confusers: list[str], seed: int) -> None:
        """Embed the goal once for the episode."""
        with self._autocast():
            self.goal_embedding = self._embed([goal])
        self.text_calls += 1

    @torch.inference_mode()
    def encode(self, obs: Observation) -> Features:
        """Scene score, (h, w) patch scores, and the lazy ``sam3_vision`` features of ``obs.rgb``."""
        if self.goal_embedding is None:
            raise RuntimeError("RadioEncoder.encode() before reset(goal, confusers, seed)")
        side = self.settings.resolution
        x = image_tensor(obs.rgb, (side, side), self.device)  # [0, 1]; RADIO conditions internally
        with self._autocast():
            out = self.model(x)
            lang = out[self.settings.language_adaptor]
            scene = cosine(lang.summary, self.goal_embedding)[0, 0]
            if self.settings.patch_projection == "summary_head":
                raw = self._raw_tokens.tokens  # (1, N, C) patch tokens before feature_normalizer
                self._raw_tokens.tokens = None
                patch_emb = self.language.head_mlp(raw.to(_param_dtype(self.language.head_mlp)))
            else:
                patch_emb = lang.features
            patches = cosine(patch_emb[0].reshape(-1, patch_emb.shape[-1]), self.goal_embedding)[:, 0]
        hp, wp = self.grid
        u = math.isqrt(patches.numel() // (hp * wp))  # an upsampling feature head gives a finer grid
        shared: dict[str, Any] = {"image_size": obs.rgb.shape[:2]}
        if self.sam3 is not None:
            thunk = out[self.settings.sam3_adaptor]
            shared["sam3_vision"] = LazyFeatures(lambda: _to_nchw(thunk().features, self.grid), "C-RADIOv4 sam3 adaptor (1, C, h, w)")
        return Features(
            scene_score=float(scene),
            patch_scores=patches.view(hp * u, wp * u).float().cpu().numpy().astype(np.float32),
            shared=shared,
        )

    def close(self) -> None:
        self.goal_embedding = None

"""SigLIP2 encoder: scene score from the pooled embedding, patch scores from the patch tokens.

SigLIP pools patch tokens with a multi-head attention-pooling ("MAP") head: a learned probe
attends over the tokens, then ``x + MLP(LayerNorm(x))``. Patch tokens themselves are not in the
text space. To score each patch we send it through the same head as if the probe attended to that
patch alone (attention weight 1 on patch i): ``o_i = out_proj(W_v t_i + b_v)``, ``z_i = o_i +
MLP(LN(o_i))``. This is the MaskCLIP trick applied to SigLIP's MAP head; the pooled embedding is
the attention-weighted mix of exactly these value paths before the MLP, so ``z_i`` lives in the
space the text is compared in.
"""

from __future__ import annotations

import contextlib
from typing import Any

import numpy as np

from aecnav_cli.kinds import Encoder, Features, Observation
from aecnav_plugins._perception_common import load_pretrained, require
from aecnav_plugins.encoders.siglip2 import Siglip2Settings

_BACKEND = "encoder siglip2"
require("torch", backend=_BACKEND, extra="siglip2")
require("transformers", backend=_BACKEND, extra="siglip2")

import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402

from aecnav_plugins._perception_common.siglip_text import SiglipTextEmbedder  # noqa: E402
from aecnav_plugins._perception_common.torch_ops import cosine, image_tensor, resolve_device  # noqa: E402


def map_head_per_patch(head: Any, tokens: torch.Tensor) -> torch.Tensor:
    """Each token through a SigLIP MAP head as if the probe attended to it alone.

    Args:
        head: ``SiglipMultiheadAttentionPoolingHead`` (``attention`` = nn.MultiheadAttention,
            ``layernorm``, ``mlp``).
        tokens: (B, N, D) last hidden states (after the vision tower's post-layernorm).

    Returns:
        (B, N, D) per-patch embeddings in the pooled-embedding space.
    """
    att = head.attention
    d = att.embed_dim
    if att.in_proj_weight is not None:
        w_v, b_v = att.in_proj_weight[2 * d :], (att.in_proj_bias[2 * d :] if att.in_proj_bias is not None else None)
    else:
        w_v, b_v = att.v_proj_weight, (att.in_proj_bias[2 * d :] if att.in_proj_bias is not None else None)
    o = att.out_proj(F.linear(tokens, w_v, b_v))
    return o + head.mlp(head.layernorm(o))


class Siglip2Encoder(Encoder):
    """SigLIP2 (FixRes) image/text encoder; see the module docstring.

    ``model`` (a ``SiglipModel``-like object with ``vision_model``, ``get_text_features``) and
    ``tokenizer`` may be passed in; otherwise they are loaded from ``settings.model_id`` once.
    """

    def __init__(self, settings: Siglip2Settings | None = None, *, model: Any = None, tokenizer: Any = None):
        self.settings = settings or Siglip2Settings()
        from transformers import AutoModel, AutoTokenizer

        self.device = resolve_device(self.settings.device)
        mid = self.settings.model_id
        how = f"run once online, or `hf download {mid}` (then HF_HUB_OFFLINE=1 works)"
        if model is None:
            model = load_pretrained(AutoModel.from_pretrained, mid, backend=_BACKEND, weights=f"SigLIP2 ({mid})", how=how,
                                    revision=self.settings.revision)
        if tokenizer is None:
            tokenizer = load_pretrained(AutoTokenizer.from_pretrained, mid, backend=_BACKEND, weights=f"SigLIP2 tokenizer ({mid})", how=how,
                                        revision=self.settings.revision)
        if getattr(model.config, "model_type", "") == "siglip2":
            raise ValueError(f"{_BACKEND}: '{mid}' is a NaFlex checkpoint; set model_id to a FixRes one such as google/siglip2-base-patch16-224")
        self.model = model.to(self.device).eval()
        if not self._bf16():
            self.model.float()  # one dtype on the CPU: transformers 5 loads the checkpoint's dtype
        vcfg = self.model.config.vision_config
        self.image_size = int(vcfg.image_size)
        self.grid = self.image_size // int(vcfg.patch_size)
        self.text = SiglipTextEmbedder(
            self.model.get_text_features, tokenizer, self.device, self.settings.prompt_template,
            self.settings.max_text_tokens, self.settings.canonicalize,
        )
        self.goal_embedding: torch.Tensor | None = None
        """(1, D) unit goal text embedding e_g, set by reset()."""

    def _bf16(self) -> bool:
        s = self.settings
        return s.precision == "bf16" or (s.precision == "auto" and self.device.type == "cuda")

    def _autocast(self):
        if self._bf16():
            return torch.autocast(self.device.type, dtype=torch.bfloat16)
        return contextlib.nullcontext()

    def reset(self, goal: str, confusers: list[str], seed: int) -> None:
        """Embed the goal once for the episode."""
        with self._autocast():
            self.goal_embedding = self.text.embed([goal])

    @torch.inference_mode()
    def encode(self, obs: Observation) -> Features:
        """Scene score and (grid, grid) patch scores of ``obs.rgb``; cosines in [-1, 1]."""
        if self.goal_embedding is None:
            raise RuntimeError("Siglip2Encoder.encode() before reset(goal, confusers, seed)")
        px = image_tensor(obs.rgb, (self.image_size, self.image_size), self.device, mean=(0.5,) * 3, std=(0.5,) * 3)
        with self._autocast():
            out = self.model.vision_model(pixel_values=px)
            scene = cosine(out.pooler_output, self.goal_embedding)[0, 0]
            patches = None
            if self.settings.patch_scores:
                z = map_head_per_patch(self.model.vision_model.head, out.last_hidden_state)
                patches = cosine(z[0], self.goal_embedding)[:, 0].view(self.grid, self.grid)
        return Features(
            scene_score=float(scene),
            patch_scores=None if patches is None else patches.cpu().numpy().astype(np.float32),
            shared={"image_size": obs.rgb.shape[:2]},
        )

    def close(self) -> None:
        self.goal_embedding = None

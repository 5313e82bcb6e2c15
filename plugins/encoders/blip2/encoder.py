"""BLIP-2 ITC scene score, computed as LAVIS/VLFM do, with the text side cached per episode.

``Blip2ForImageTextRetrieval(..., use_image_text_matching_head=False)`` returns the max over the 32
Q-Former query embeddings of their cosine with the text [CLS] embedding (not temperature-scaled);
this is what VLFM calls the BLIP-2 "cosine". Here the two halves are split so the text half runs
once per episode: text = normalize(text_projection(QFormer(text)[:, 0])), image = normalize(
vision_projection(QFormer(queries | ViT(image)))), score = max_q image_q . text.
The prompt gets LAVIS's ``pre_caption`` cleanup (the transformers processor does not apply it).
"""

from __future__ import annotations

import contextlib
import re
from typing import Any

from aecnav_cli.kinds import Encoder, Features, Observation
from aecnav_plugins._perception_common import load_pretrained, require
from aecnav_plugins.encoders.blip2 import Blip2Settings

_BACKEND = "encoder blip2"
require("torch", backend=_BACKEND, extra="baselines")
require("transformers", backend=_BACKEND, extra="baselines")

import torch  # noqa: E402
import torch.nn.functional as F  # noqa: E402

from aecnav_plugins._perception_common.torch_ops import image_tensor, resolve_device  # noqa: E402

OPENAI_CLIP_MEAN = (0.48145466, 0.4578275, 0.40821073)
OPENAI_CLIP_STD = (0.26862954, 0.26130258, 0.27577711)


def pre_caption(caption: str, max_words: int = 50) -> str:
    """LAVIS ``BlipCaptionProcessor.pre_caption``: lower case, ``.!"()*#:;~`` to spaces, at most 50 words."""
    caption = re.sub(r"([.!\"()*#:;~])", " ", caption.lower())
    caption = re.sub(r"\s{2,}", " ", caption).rstrip("\n").strip(" ")
    return " ".join(caption.split(" ")[:max_words])


class Blip2Encoder(Encoder):
    """BLIP-2 ITC encoder; see the module docstring. ``model``/``tokenizer`` may be passed in."""

    def __init__(self, settings: Blip2Settings | None = None, *, model: Any = None, tokenizer: Any = None):
        self.settings = s = settings or Blip2Settings()
        from transformers import AutoProcessor, Blip2ForImageTextRetrieval

        self.device = resolve_device(s.device)
        how = f"run once online, or `hf download {s.model_id}` (then HF_HUB_OFFLINE=1 works)"
        if model is None:
            model = load_pretrained(Blip2ForImageTextRetrieval.from_pretrained, s.model_id, backend=_BACKEND,
                                    weights=f"BLIP-2 ITM ({s.model_id})", how=how, revision=s.revision)
        if tokenizer is None:
            tokenizer = load_pretrained(AutoProcessor.from_pretrained, s.model_id, backend=_BACKEND,
                                        weights=f"BLIP-2 processor ({s.model_id})", how=how, revision=s.revision).tokenizer
        self.model = model.to(self.device).eval()
        if not self._bf16():
            self.model.float()  # one dtype on the CPU: transformers 5 loads the checkpoint's dtype
        self.tokenizer = tokenizer
        self.image_size = int(self.model.config.vision_config.image_size)
        self.text_calls = 0
        """How many times the prompt was embedded (once per episode)."""
        self.text_embedding: torch.Tensor | None = None
        """(1, E) unit text [CLS] embedding of the goal prompt."""

    def _bf16(self) -> bool:
        s = self.settings
        return s.precision == "bf16" or (s.precision == "auto" and self.device.type == "cuda")

    def _autocast(self):
        if self._bf16():
            return torch.autocast(self.device.type, dtype=torch.bfloat16)
        return contextlib.nullcontext()

    def prompt(self, goal: str) -> str:
        """The cleaned prompt, e.g. ``seems like there is a chair ahead``."""
        return pre_caption(self.settings.prompt_template.format(goal.replace("_", " ").replace("|", "/")))

    @torch.inference_mode()
    def reset(self, goal: str, confusers: list[str], seed: int) -> None:
        """Embed the goal prompt once for the episode."""
        tok = self.tokenizer([self.prompt(goal)], padding="max_length", max_length=self.settings.max_text_tokens,
                             truncation=True, return_tensors="pt")
        m = self.model
        with self._autocast():
            emb = m.embeddings(input_ids=tok["input_ids"].to(self.device))
            out = m.qformer(query_embeds=emb, query_length=0, attention_mask=tok["attention_mask"].to(self.device), return_dict=True)
            cls = out.last_hidden_state[:, 0, :].to(m.text_projection.weight.dtype)
            self.text_embedding = F.normalize(m.text_projection(cls).float(), dim=-1)
        self.text_calls += 1

    @torch.inference_mode()
    def encode(self, obs: Observation) -> Features:
        """ITC cosine of ``obs.rgb`` with the goal prompt; no patch scores."""
        if self.text_embedding is None:
            raise RuntimeError("Blip2Encoder.encode() before reset(goal, confusers, seed)")
        m = self.model
        px = image_tensor(obs.rgb, (self.image_size, self.image_size), self.device, OPENAI_CLIP_MEAN, OPENAI_CLIP_STD, mode="bicubic")
        with self._autocast():
            img = m.vision_model(pixel_values=px, return_dict=True).last_hidden_state
            queries = m.query_tokens.expand(img.shape[0], -1, -1)
            mask = torch.ones(img.shape[:-1], dtype=torch.long, device=img.device)
            q = m.qformer(query_embeds=queries, encoder_hidden_states=img, encoder_attention_mask=mask, return_dict=True)
            q = q.last_hidden_state.to(m.vision_projection.weight.dtype)
            q_emb = F.normalize(m.vision_projection(q).float(), dim=-1)  # (1, Q, E)
        score = (q_emb[0] @ self.text_embedding[0]).max()
        return Features(scene_score=float(score), patch_scores=None, shared={"image_size": obs.rgb.shape[:2]})

    def close(self) -> None:
        self.text_embedding = None

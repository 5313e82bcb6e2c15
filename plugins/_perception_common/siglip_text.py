"""SigLIP / SigLIP2 text embeddings: the goal text e_g of Eq. 2-3 (imports torch).

SigLIP2's text tower pools the *last* token (sticky EOS), so prompts are padded to
``max_length`` (64) with ``padding="max_length"``, as the model was trained; a shorter padding
changes the embedding. Prompts are canonicalised as RADIO does (lower case, no punctuation).
"""

from __future__ import annotations

from typing import Any

import torch
import torch.nn.functional as F

from aecnav_plugins._perception_common import canonical_prompt


def pooled(output: Any) -> torch.Tensor:
    """``pooler_output`` of a transformers output, or the tensor itself (transformers 4.x returned tensors)."""
    return output if isinstance(output, torch.Tensor) else output.pooler_output


class SiglipTextEmbedder:
    """Embed category names with a SigLIP(2) text tower: ``embed(names) -> (K, D)`` L2-normalised.

    Args:
        text_fn: ``text_fn(input_ids=..., attention_mask=...)`` -> output with ``pooler_output``
            (``SiglipModel.get_text_features`` or ``SiglipTextModel.__call__``).
        tokenizer: a transformers tokenizer (GemmaTokenizerFast for SigLIP2).
        template: ``"this is a photo of {}"``; ``{}`` receives the canonicalised name.
        max_length: the padded length; 64 for SigLIP2.
    """

    def __init__(self, text_fn: Any, tokenizer: Any, device: torch.device, template: str = "this is a photo of {}",
                 max_length: int = 64, canonicalize: bool = True):
        self.text_fn = text_fn
        self.tokenizer = tokenizer
        self.device = device
        self.template = template
        self.max_length = max_length
        self.canonicalize = canonicalize
        self.calls = 0
        """How many times embed() ran (the encoders call it once per episode)."""

    def prompts(self, names: list[str]) -> list[str]:
        """The exact strings fed to the tokenizer."""
        texts = [self.template.format(n.replace("_", " ")) for n in names]
        return [canonical_prompt(t) for t in texts] if self.canonicalize else texts

    @torch.inference_mode()
    def embed(self, names: list[str]) -> torch.Tensor:
        """(K, D) float32 unit vectors, one per name."""
        tok = self.tokenizer(self.prompts(names), padding="max_length", max_length=self.max_length,
                             truncation=True, return_tensors="pt")
        kwargs = {"input_ids": tok["input_ids"].to(self.device)}
        if "attention_mask" in tok and getattr(self.tokenizer, "model_input_names", None) and "attention_mask" in self.tokenizer.model_input_names:
            kwargs["attention_mask"] = tok["attention_mask"].to(self.device)
        self.calls += 1
        return F.normalize(pooled(self.text_fn(**kwargs)).float(), dim=-1)

"""Encoder ``c-radio-v4``: C-RADIOv4-SO400M with the SigLIP2-g and SAM3 adaptors (the paper's encoder).

One backbone pass per frame gives the scene score (SigLIP2-adapted summary vs the goal text), the
patch scores (the same SigLIP2 summary adaptor applied to every patch, Eq. 3) and, lazily, the SAM3
adaptor features the ``sam3`` detector consumes (``Features.shared["sam3_vision"]``).
Extra: ``pip install 'aecnav[radio]'``. RADIO code: NVIDIA Source Code License (non-commercial);
C-RADIO weights: NVIDIA Open Model License.
"""

from __future__ import annotations

import os
from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field

from aecnav_cli.hookspecs import hookimpl


class RadioSettings(BaseModel):
    """Settings of the ``c-radio-v4`` encoder."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    source: Literal["torch.hub", "huggingface"] = Field("torch.hub", description="torch.hub: NVlabs/RADIO hubconf (adaptors with their text tower); huggingface: AutoModel with trust_remote_code (text tower from text_model_id)")
    hub_repo: str = Field("NVlabs/RADIO", description="torch.hub repo 'owner/name', or a local clone of NVlabs/RADIO (loaded with source='local')")
    version: str = Field("c-radio_v4-so400m", description="RADIO version string, or the path of a local .pth.tar checkpoint")
    hf_repo: str = Field("nvidia/C-RADIOv4-SO400M", description="Hugging Face repo (or local directory) for source=huggingface")
    text_model_id: str = Field("google/siglip2-giant-opt-patch16-384", description="SigLIP2 checkpoint whose text tower embeds prompts when the adaptor has none (source=huggingface)")
    language_adaptor: str = Field("siglip2-g", description="the text-aligned adaptor head (f in Eq. 2-3)")
    sam3_adaptor: str = Field("sam3", description="the adaptor whose features feed the sam3 detector; empty string: none")
    patch_projection: Literal["summary_head", "feature_head"] = Field("summary_head", description="summary_head: apply the language adaptor's summary MLP to every backbone patch (paper Eq. 3, RADSeg); feature_head: the adaptor's own patch features (not text-grounded per RADIO issue #81)")
    resolution: int = Field(672, ge=16, le=4096, description="square input side in pixels, a multiple of the patch size 16 (672 = 42 x 42 patches)")
    device: str = Field("auto", description="torch device: auto (cuda when available, else cpu), cpu, cuda, ...")
    precision: Literal["auto", "fp32", "bf16"] = Field("auto", description="auto: bf16 autocast on CUDA (RADIO's recommendation), fp32 on CPU")
    prompt_template: str = Field("this is a photo of {}", description="text prompt; {} receives the goal name; RADIO's canonicalisation is applied")
    trust_remote_code: bool = Field(False, description="allow running code that this section names (RADIO's hubconf.py or the Hugging Face repo's modelling code, always needed by this encoder); "
                                    "the --trust-remote-code flag sets it; see docs/security.md")
    revision: Optional[str] = Field(None, description="git ref of hub_repo for torch.hub (a tag, branch or commit), or the Hugging Face revision of hf_repo: a commit hash pins it (recorded with the results); null: the default branch, which can change under you")


    def remote_code(self) -> str:
        """The code this section runs that is not part of aecnav (always some: RADIO is not on PyPI);
        the trust check shows it (aecnav_cli.trust)."""
        if self.source == "huggingface":
            return f"source=huggingface runs the modelling code of {self.hf_repo} (trust_remote_code)"
        local = os.path.isdir(self.hub_repo)
        repo = self.hub_repo if local or not self.revision or ":" in self.hub_repo else f"{self.hub_repo}:{self.revision}"
        pinned = "" if local or ":" in repo else " (unpinned: its default branch; set encoder.revision to pin it)"
        return f"torch.hub runs hubconf.py and the model code of {repo}{pinned}"


@hookimpl
def register_backends(register):
    register(
        "encoder",
        "c-radio-v4",
        settings=RadioSettings,
        factory="aecnav_plugins.encoders.radio.encoder:RadioEncoder",
        description="C-RADIOv4-SO400M + SigLIP2-g adaptor (scene and patch scores) + lazy SAM3-adaptor features (paper)",
        requires=("torch", "transformers", "timm", "torchvision", "einops"),
        extra="radio",
    )

"""Detector ``sam3``: SAM3 (transformers ``Sam3Model``) prompted with the goal and its confusers.

When the encoder's ``Features.shared["sam3_vision"]`` carries the C-RADIOv4 ``sam3`` adaptor
features, they replace SAM3's own ViT and go straight into its neck and decoders (no re-encode).
Extra: ``pip install 'aecnav[sam3]'``. The ``facebook/sam3`` weights are gated on Hugging Face.
"""

from __future__ import annotations

from typing import Literal, Optional

from pydantic import BaseModel, ConfigDict, Field

from aecnav_cli.hookspecs import hookimpl


class Sam3Settings(BaseModel):
    """Settings of the ``sam3`` detector."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    model_id: str = Field("facebook/sam3", description="Hugging Face repo id or local directory of the transformers SAM3 weights (gated: request access, then `hf auth login`)")
    device: str = Field("auto", description="torch device: auto (cuda when available, else cpu), cpu, cuda, cuda:1, ...")
    precision: Literal["auto", "fp32", "bf16"] = Field("auto", description="auto: bf16 autocast on CUDA, fp32 on CPU")
    resolution: int = Field(1008, ge=16, le=4096, description="input side in pixels when SAM3 encodes the image itself (the checkpoint was trained at 1008)")
    use_shared_features: bool = Field(True, description="use the encoder's shared['sam3_vision'] features when present instead of re-encoding the image")
    shared_grid: Literal["trunk", "as_given"] = Field("trunk", description="trunk: resample shared features (42 x 42 from C-RADIOv4 at 672 px) bilinearly to the grid SAM3's heads were trained on "
                                                      "(its ViT's image_size / patch_size: 1008 / 14 = 72 x 72), as mranzinger/sam3-radio feeds them (RADIO at 1152 px); as_given: the encoder's grid unchanged")
    min_score: float = Field(0.3, ge=0.0, le=1.0, description="instances whose best prompt score (sigmoid(logit) * sigmoid(presence)) is below this are dropped")
    iou_match: float = Field(0.5, gt=0.0, le=1.0, description="mask IoU at which instances found by different prompts are the same object")
    mask_threshold: float = Field(0.0, ge=-100.0, le=100.0, description="mask logit threshold (0 = probability 0.5)")
    max_detections: int = Field(20, ge=1, le=1000, description="keep at most this many objects per frame, best first")
    max_text_tokens: int = Field(32, ge=1, le=512, description="CLIP tokenizer length (padding='max_length'), as SAM3's processor uses")
    revision: Optional[str] = Field(None, description="Hugging Face revision of model_id: a commit hash pins it (recorded with the results); null: the default branch, which can change under you")


@hookimpl
def register_backends(register):
    register(
        "detector",
        "sam3",
        settings=Sam3Settings,
        factory="aecnav_plugins.detectors.sam3.detector:Sam3Detector",
        description="SAM3 (transformers) prompted with goal + confusers; consumes C-RADIOv4 sam3-adaptor features when shared",
        requires=("torch", "transformers"),
        extra="sam3",
    )

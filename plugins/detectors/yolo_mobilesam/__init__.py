"""Detector ``yolo-mobilesam``: VLFM's detection stack, the paper's baseline perception.

YOLOv7 boxes for COCO classes (code and weights from the user's own YOLOv7 checkout: GPL-3.0, not
on PyPI), GroundingDINO (transformers) for every other prompt, then one MobileSAM ``vit_t`` mask
per box. With the ``blip2`` encoder this is "w/o evidence-gated perception" (Tables III and IV).
Extra: ``pip install 'aecnav[baselines]'`` plus ``mobile_sam`` (MobileSAM, Apache-2.0).
"""

from __future__ import annotations

from typing import Optional

from pydantic import BaseModel, ConfigDict, Field

from aecnav_cli.hookspecs import hookimpl


class YoloMobileSamSettings(BaseModel):
    """Settings of the ``yolo-mobilesam`` detector (defaults: VLFM's)."""

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    device: str = Field("auto", description="torch device: auto (cuda when available, else cpu), cpu, cuda, ...")
    yolov7_dir: str = Field("", description="path of a WongKinYiu/yolov7 checkout (GPL-3.0); empty: GroundingDINO handles COCO classes too")
    yolov7_weights: str = Field("", description="YOLOv7 checkpoint, e.g. <yolov7_dir>/yolov7-e6e.pt (VLFM's); empty: <yolov7_dir>/yolov7-e6e.pt")
    yolov7_image_size: int = Field(640, ge=32, le=4096, description="YOLOv7 inference size, pixels")
    yolo_conf_threshold: float = Field(0.25, ge=0.0, le=1.0, description="YOLOv7 NMS confidence threshold")
    yolo_iou_threshold: float = Field(0.45, ge=0.0, le=1.0, description="YOLOv7 NMS IoU threshold")
    coco_threshold: float = Field(0.8, ge=0.0, le=1.0, description="keep YOLOv7 boxes of a prompt at or above this confidence (VLFM's coco_threshold)")
    gdino_model_id: str = Field("IDEA-Research/grounding-dino-tiny", description="GroundingDINO checkpoint (Swin-T OGC, as VLFM) or local directory")
    gdino_box_threshold: float = Field(0.35, ge=0.0, le=1.0, description="GroundingDINO box threshold (VLFM)")
    gdino_text_threshold: float = Field(0.25, ge=0.0, le=1.0, description="GroundingDINO text threshold (VLFM)")
    non_coco_threshold: float = Field(0.4, ge=0.0, le=1.0, description="keep GroundingDINO boxes at or above this score (VLFM's non_coco_threshold)")
    mobile_sam_checkpoint: str = Field("", description="MobileSAM weights mobile_sam.pt (from the MobileSAM GitHub repo); empty: $MOBILE_SAM_CHECKPOINT")
    allow_random_weights: bool = Field(False, description="build MobileSAM vit_t with random weights when no checkpoint is given (tests and speed benchmarks only)")
    iou_match: float = Field(0.5, gt=0.0, le=1.0, description="mask IoU at which boxes of different prompts are the same object")
    max_boxes: int = Field(20, ge=1, le=1000, description="segment at most this many boxes per frame, best first")
    trust_remote_code: bool = Field(False, description="allow running code that this section names (the YOLOv7 checkout's modules on sys.path and its pickled checkpoint, needed when yolov7_dir is set); "
                                    "the --trust-remote-code flag sets it; see docs/security.md")
    revision: Optional[str] = Field(None, description="Hugging Face revision of gdino_model_id: a commit hash pins it (recorded with the results); null: the default branch, which can change under you")


    def remote_code(self) -> str | None:
        """The code this section runs that is not part of aecnav: the YOLOv7 checkout, when one is set."""
        if not self.yolov7_dir:
            return None
        return f"yolov7_dir puts {self.yolov7_dir} on sys.path and unpickles its checkpoint"


@hookimpl
def register_backends(register):
    register(
        "detector",
        "yolo-mobilesam",
        settings=YoloMobileSamSettings,
        factory="aecnav_plugins.detectors.yolo_mobilesam.detector:YoloMobileSamDetector",
        description="VLFM's stack: YOLOv7 (COCO) / GroundingDINO boxes + MobileSAM masks (paper baseline)",
        requires=("torch", "transformers", "PIL", "mobile_sam", "timm", "torchvision"),
        extra="baselines",
    )

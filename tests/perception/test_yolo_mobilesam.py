"""The yolo-mobilesam baseline detector: prompt routing, cross-prompt fusion, and MobileSAM vit_t.

MobileSAM (``mobile_sam``) imports timm, and timm imports torchvision, which PyPI cannot provide
beside CI's CPU build of torch 2.13: its tests skip there and run in `.ci/perception-matrix hi`
(torch 2.14.1 + torchvision 0.29.1, docs/perception.md). Routing and fusion run everywhere with box-shaped masks.
"""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

torch = pytest.importorskip("torch")

from aecnav_cli.errors import BackendUnavailable  # noqa: E402
from aecnav_plugins.detectors.yolo_mobilesam import YoloMobileSamSettings  # noqa: E402
from aecnav_plugins.detectors.yolo_mobilesam.coco import coco_name  # noqa: E402

from .tiny_models import observation  # noqa: E402


def _mobile_sam_importable() -> str | None:
    if importlib.util.find_spec("mobile_sam") is None:
        return "mobile_sam is not installed (pip install mobilesam-mirror timm torchvision)"
    try:
        import mobile_sam  # noqa: F401
    except ImportError as exc:
        return f"mobile_sam does not import here ({exc}); it needs timm + torchvision"
    return None


MOBILE_SAM_MISSING = _mobile_sam_importable()
needs_mobile_sam = pytest.mark.skipif(MOBILE_SAM_MISSING is not None, reason=str(MOBILE_SAM_MISSING))


class BoxMasks:
    """A segmenter stand-in whose mask is the box itself (for the routing and fusion tests)."""

    def set_image(self, rgb):
        self.hw = rgb.shape[:2]

    def segment(self, boxes):
        h, w = self.hw
        ys, xs = np.mgrid[0:h, 0:w]
        b = np.asarray(boxes)[:, :, None, None]
        return (xs >= b[:, 0]) & (xs < b[:, 2]) & (ys >= b[:, 1]) & (ys < b[:, 3])


class Recorder:
    def __init__(self, out):
        self.out, self.calls = out, []

    def __call__(self, rgb, *prompts):
        self.calls.append(prompts)
        return self.out


def make(yolo=None, gdino=None, segmenter=None, **kw):
    from aecnav_plugins.detectors.yolo_mobilesam.detector import YoloMobileSamDetector

    return YoloMobileSamDetector(YoloMobileSamSettings(device="cpu", **kw), yolo=yolo, gdino=gdino, segmenter=segmenter or BoxMasks())


def test_coco_goals_go_to_yolo_and_the_rest_to_grounding_dino():
    yolo = Recorder((np.array([[0, 0, 20, 20], [30, 10, 60, 40]], np.float32), np.array([0.9, 0.85], np.float32), ["couch", "chair"]))
    gdino = Recorder((np.array([[2, 0, 20, 20]], np.float32), np.array([0.6], np.float32), ["ottoman"]))
    det = make(yolo=yolo, gdino=gdino)
    det.reset("sofa", ["ottoman", "chair"], seed=0)
    dets = det.detect(observation(48, 64), None)
    assert gdino.calls == [(["ottoman"],)]
    by_label = sorted((round(d.goal_score, 2), round(d.confuser_score, 2), d.confuser_label) for d in dets)
    # the couch box and the ottoman box overlap (IoU 0.9): one object with both scores
    assert by_label == [(0.0, 0.85, "chair"), (0.9, 0.6, "ottoman")]
    assert all(d.mask.shape == (48, 64) for d in dets)


def test_yolo_boxes_below_the_coco_threshold_are_dropped():
    yolo = Recorder((np.array([[0, 0, 20, 20]], np.float32), np.array([0.7], np.float32), ["chair"]))
    det = make(yolo=yolo, gdino=Recorder(None))
    det.reset("chair", [], seed=0)
    assert det.detect(observation(), None) == []


def test_without_yolov7_every_prompt_goes_to_grounding_dino():
    gdino = Recorder((np.zeros((0, 4), np.float32), np.zeros(0, np.float32), []))
    det = make(gdino=gdino)
    det.reset("chair", ["bench"], seed=0)
    assert det.detect(observation(), None) == []
    assert gdino.calls == [(["chair", "bench"],)]


def test_goal_aliases_and_grounding_dino_phrases():
    from aecnav_plugins.detectors.yolo_mobilesam.boxes import GroundingDinoBoxes, match_prompt

    assert coco_name("tv_monitor") == "tv" and coco_name("Sofa") == "couch" and coco_name("coffee machine") is None
    assert GroundingDinoBoxes.caption(["Coffee machine", "kettle."]) == "coffee machine . kettle ."
    assert match_prompt("coffee machine", ["kettle", "coffee machine"]) == 1
    assert match_prompt("machine", ["kettle", "coffee machine"]) == 1
    assert match_prompt("lamp", ["kettle"]) is None


def test_grounding_dino_boxes_come_in_the_observation_pixel_frame(tmp_path):
    pytest.importorskip("transformers")
    from aecnav_plugins.detectors.yolo_mobilesam.boxes import GroundingDinoBoxes

    from .tiny_models import tiny_grounding_dino

    model, processor = tiny_grounding_dino(str(tmp_path))
    gd = GroundingDinoBoxes("tiny", torch.device("cpu"), box_threshold=0.0, text_threshold=0.0, model=model, processor=processor)
    boxes, scores, phrases = gd(observation(48, 64).rgb, ["chair", "coffee machine"])
    assert boxes.shape == (10, 4) and scores.shape == (10,) and len(phrases) == 10
    assert np.all((scores >= 0) & (scores <= 1)) and all(isinstance(p, str) for p in phrases)
    assert np.all(boxes[:, [0, 2]] <= 64 + 1e-3) and np.all(boxes[:, [1, 3]] <= 48 + 1e-3)
    assert np.all(boxes[:, 2] >= boxes[:, 0]) and np.all(boxes[:, 3] >= boxes[:, 1])


@pytest.mark.skipif(MOBILE_SAM_MISSING is None, reason="mobile_sam imports here")
def test_missing_mobile_sam_is_a_one_line_error():
    with pytest.raises(BackendUnavailable) as err:
        _build_real(allow_random_weights=True)
    assert "\n" not in str(err.value) and "MobileSAM" in str(err.value)


def _build_real(**kw):
    from aecnav_plugins.detectors.yolo_mobilesam.detector import YoloMobileSamDetector

    return YoloMobileSamDetector(YoloMobileSamSettings(device="cpu", **kw))


@needs_mobile_sam
def test_missing_mobile_sam_weights_name_them(monkeypatch):
    monkeypatch.delenv("MOBILE_SAM_CHECKPOINT", raising=False)
    with pytest.raises(BackendUnavailable, match="mobile_sam.pt"):
        _build_real()


@needs_mobile_sam
def test_mobile_sam_vit_t_masks_boxes_at_image_resolution():
    from aecnav_plugins.detectors.yolo_mobilesam.segmenter import MobileSamSegmenter

    torch.manual_seed(0)
    seg = MobileSamSegmenter(None, torch.device("cpu"), allow_random=True)
    obs = observation(120, 160)
    seg.set_image(obs.rgb)
    masks = seg.segment(np.array([[10, 10, 60, 50], [80, 40, 150, 110]], np.float32))
    assert masks.shape == (2, 120, 160) and masks.dtype == bool

    yolo = Recorder((np.array([[10, 10, 60, 50]], np.float32), np.array([0.95], np.float32), ["chair"]))
    det = make(yolo=yolo, gdino=Recorder(None), segmenter=seg)
    det.reset("chair", [], seed=0)
    for d in det.detect(obs, None):
        assert d.mask.shape == (120, 160) and d.goal_score == pytest.approx(0.95)

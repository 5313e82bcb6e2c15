"""The sam3 detector on a tiny random transformers Sam3Model (real code path, toy width)."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from aecnav_cli.errors import BackendUnavailable  # noqa: E402
from aecnav_cli.kinds import Features  # noqa: E402
from aecnav_plugins._perception_common import LazyFeatures  # noqa: E402
from aecnav_plugins._perception_common.torch_ops import image_tensor, merge_prompt_instances  # noqa: E402
from aecnav_plugins.detectors.sam3 import Sam3Settings  # noqa: E402

from .tiny_models import observation, tiny_sam3, word_tokenizer  # noqa: E402

SIDE = 56  # 4 x 4 patches of 14 px


@pytest.fixture(scope="module")
def detector():
    from aecnav_plugins.detectors.sam3.detector import Sam3Detector

    settings = Sam3Settings(device="cpu", resolution=SIDE, min_score=0.0, iou_match=0.5)
    return Sam3Detector(settings, model=tiny_sam3(), tokenizer=word_tokenizer())


def test_detections_have_masks_at_observation_resolution_and_scores_in_unit_interval(detector):
    detector.reset("chair", ["sofa", "bench", "stool"], seed=0)
    assert detector.prompts == ["chair", "sofa", "bench", "stool"]
    obs = observation(48, 64)
    dets = detector.detect(obs, Features(scene_score=0.0))
    assert dets, "min_score=0 keeps every non-empty instance; a random model has some"
    for d in dets:
        assert d.mask.shape == (48, 64) and d.mask.dtype == bool and d.mask.any()
        assert 0.0 <= d.goal_score <= 1.0 and 0.0 <= d.confuser_score <= 1.0
        assert (d.confuser_label in {"sofa", "bench", "stool"}) == (d.confuser_score > 0)
        x0, y0, x1, y1 = d.box_xyxy
        assert -1 <= x0 <= x1 <= 65 and -1 <= y0 <= y1 <= 49


def test_injected_trunk_features_give_the_same_detections_as_self_encoding(detector):
    detector.reset("chair", ["sofa"], seed=0)
    obs = observation(40, 40, seed=3)
    own = detector.detect(obs, Features(scene_score=0.0))
    assert detector.last_used_shared is False

    model = detector.model
    with torch.inference_mode():
        pixels = image_tensor(obs.rgb, (SIDE, SIDE), detector.device, mean=(0.5,) * 3, std=(0.5,) * 3)
        tokens = model.vision_encoder.backbone(pixels).last_hidden_state  # (1, 16, 32)
        trunk = tokens.view(1, 4, 4, 32).permute(0, 3, 1, 2).contiguous()
    lazy = LazyFeatures(lambda: trunk, "sam3 trunk")
    injected = detector.detect(obs, Features(scene_score=0.0, shared={"sam3_vision": lazy}))
    assert detector.last_used_shared is True and lazy.computed
    assert len(own) == len(injected) > 0
    for a, b in zip(own, injected):
        np.testing.assert_array_equal(a.mask, b.mask)
        assert a.goal_score == pytest.approx(b.goal_score, abs=1e-5)
        assert a.confuser_score == pytest.approx(b.confuser_score, abs=1e-5)


def test_shared_features_of_another_grid_run_without_re_encoding(detector):
    detector.reset("chair", ["sofa"], seed=0)
    calls = []
    orig = detector.model.get_vision_features
    detector.model.get_vision_features = lambda **kw: calls.append(1) or orig(**kw)
    try:
        feats = torch.randn(1, 32, 6, 7)  # a RADIO-like grid that is not SAM3's own
        dets = detector.detect(observation(30, 35), Features(scene_score=0.0, shared={"sam3_vision": LazyFeatures(lambda: feats)}))
    finally:
        detector.model.get_vision_features = orig
    assert calls == []
    assert all(d.mask.shape == (30, 35) for d in dets)


def test_shared_features_with_the_wrong_width_are_rejected(detector):
    detector.reset("chair", [], seed=0)
    bad = Features(scene_score=0.0, shared={"sam3_vision": LazyFeatures(lambda: torch.zeros(1, 16, 4, 4))})
    with pytest.raises(ValueError, match="sam3_vision"):
        detector.detect(observation(), bad)


def test_prompts_are_embedded_once_per_episode(detector):
    before = detector.text_encodings
    detector.reset("bed", ["sofa", "table"], seed=1)
    text_calls = []
    orig = detector.model.get_text_features
    detector.model.get_text_features = lambda **kw: text_calls.append(1) or orig(**kw)
    try:
        for s in range(3):
            detector.detect(observation(seed=s), Features(scene_score=0.0))
    finally:
        detector.model.get_text_features = orig
    assert detector.text_encodings == before + 1
    assert text_calls == []


def test_instances_of_goal_and_confuser_on_one_object_fuse_into_one_detection():
    masks = torch.zeros(3, 8, 8, dtype=torch.bool)
    masks[0, :4, :4] = True  # goal prompt
    masks[1, :4, :3] = True  # confuser 1, same object (IoU 0.75)
    masks[2, 5:, 5:] = True  # confuser 2, elsewhere
    keep, per_prompt, _ = merge_prompt_instances(masks, torch.tensor([0.6, 0.8, 0.5]), torch.tensor([0, 1, 2]), 3, 0.5)
    assert keep.tolist() == [1, 2]
    np.testing.assert_allclose(per_prompt.numpy(), [[0.6, 0.8, 0.0], [0.0, 0.0, 0.5]])


def test_missing_weights_fail_in_one_line_naming_them(monkeypatch, tmp_path):
    from aecnav_plugins.detectors.sam3.detector import Sam3Detector

    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    with pytest.raises(BackendUnavailable) as err:
        Sam3Detector(Sam3Settings(model_id=str(tmp_path / "no-sam3-here"), device="cpu"))
    msg = str(err.value)
    assert "\n" not in msg
    assert "SAM3" in msg and "no-sam3-here" in msg and "hf auth login" in msg and "HF_HUB_OFFLINE" in msg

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


def test_text_embeds_are_a_tensor_that_also_reads_as_an_output():
    """transformers 5.0-5.5 take text_embeds as the pooled tensor, 5.12-5.27 read .pooler_output;
    the detector's argument is both (the cross-version job runs this file on each end)."""
    from transformers.modeling_outputs import BaseModelOutputWithPooling

    from aecnav_plugins.detectors.sam3.detector import text_embeds_arg

    pooled = torch.randn(2, 5, 8)
    arg = text_embeds_arg(BaseModelOutputWithPooling(last_hidden_state=torch.zeros(2, 5, 8), pooler_output=pooled))
    assert isinstance(arg, torch.Tensor) and arg is pooled
    torch.testing.assert_close(arg.pooler_output, pooled)
    assert arg.pooler_output is not arg  # a detached alias: no reference cycle


def test_the_text_path_matches_the_model_embedding_the_prompts_itself(detector):
    """Cached text embeddings (reset) give the same outputs as Sam3Model encoding input_ids itself."""
    detector.reset("chair", ["sofa"], seed=0)
    model = detector.model
    obs = observation(40, 40, seed=5)
    with torch.inference_mode():
        pixels = image_tensor(obs.rgb, (SIDE, SIDE), detector.device, mean=(0.5,) * 3, std=(0.5,) * 3)
        vision = model.get_vision_features(pixel_values=pixels.expand(2, -1, -1, -1))
        tok = detector.tokenizer(detector.prompts, padding="max_length", max_length=detector.settings.max_text_tokens,
                                 truncation=True, return_tensors="pt")
        own = model(vision_embeds=vision, input_ids=tok["input_ids"], attention_mask=tok["attention_mask"])
        cached = model(vision_embeds=vision, text_embeds=detector._text_embeds, attention_mask=detector._text_mask)
    torch.testing.assert_close(cached.pred_logits, own.pred_logits)
    torch.testing.assert_close(cached.pred_masks, own.pred_masks)


def test_the_paper_config_feeds_sam3_the_grid_its_heads_were_trained_on(tmp_path):
    """configs/paper/hm3d_v2.yaml: C-RADIOv4 at 672 px gives a 42 x 42 sam3-adaptor grid; the SAM3
    neck receives SAM3's own trunk grid, image_size / patch_size = 1008 / 14 = 72 x 72."""
    from pathlib import Path

    from transformers import Sam3Config

    from aecnav_cli.config import load_config
    from aecnav_plugins.detectors.sam3.detector import Sam3Detector, trunk_grid
    from aecnav_plugins.encoders.radio.encoder import RadioEncoder

    from .radio_standin import RadioStandIn

    assert trunk_grid(Sam3Config()) == (72, 72)  # the facebook/sam3 architecture
    cfg = load_config(Path(__file__).resolve().parents[2] / "configs/paper/hm3d_v2.yaml")
    enc_s = cfg.encoder.settings.model_copy(update={"device": "cpu"})
    det_s = cfg.detector.settings.model_copy(update={"device": "cpu", "min_score": 0.0})
    assert enc_s.resolution == 672 and det_s.shared_grid == "trunk"
    enc = RadioEncoder(enc_s, model=RadioStandIn())
    det = Sam3Detector(det_s, model=tiny_sam3(image_size=1008), tokenizer=word_tokenizer())
    seen = []
    det.model.vision_encoder.neck.register_forward_pre_hook(lambda m, args: seen.append(tuple(args[0].shape)))
    enc.reset("chair", [], seed=0)
    det.reset("chair", [], seed=0)
    obs = observation(48, 64)
    feats = enc.encode(obs)
    assert feats.patch_scores.shape == (42, 42)
    dets = det.detect(obs, feats)
    assert seen == [(1, 32, 72, 72)] and det.last_used_shared
    assert all(d.mask.shape == (48, 64) for d in dets)
    as_given = Sam3Detector(det_s.model_copy(update={"shared_grid": "as_given"}), model=det.model, tokenizer=word_tokenizer())
    as_given.reset("chair", [], seed=0)
    as_given.detect(obs, enc.encode(obs))
    assert seen[-1] == (1, 32, 42, 42)


def test_a_checkpoint_in_half_precision_runs_on_the_cpu_in_float32():
    """transformers 5 loads a checkpoint in its own dtype; the CPU path makes the model float32."""
    from aecnav_plugins.detectors.sam3.detector import Sam3Detector

    det = Sam3Detector(Sam3Settings(device="cpu", resolution=SIDE, min_score=0.0), model=tiny_sam3().to(torch.bfloat16),
                       tokenizer=word_tokenizer())
    assert {p.dtype for p in det.model.parameters()} == {torch.float32}
    det.reset("chair", ["sofa"], seed=0)
    dets = det.detect(observation(), Features(scene_score=0.0))
    assert dets and all(0.0 <= d.goal_score <= 1.0 for d in dets)

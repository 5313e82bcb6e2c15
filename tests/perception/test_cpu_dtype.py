"""Each real backend runs on the CPU in one dtype, float32, whatever dtype its checkpoint was saved in.

transformers 5 loads a checkpoint in its own dtype (``dtype="auto"``), and RADIO's hubconf casts the
backbone to the checkpoint's; on the CPU there is no autocast to reconcile a half-precision weight
with a float32 input. Each test hands the backend a tiny model cast to bfloat16 and checks that the
backend made it float32 and that it gives the float32 model's answer (to bfloat16 rounding of the weights).
The RADIO and SAM3 cases are in test_radio.py and test_sam3.py.
"""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from .tiny_models import observation, tiny_blip2_retrieval, tiny_grounding_dino, tiny_siglip, word_tokenizer  # noqa: E402


def _dtypes(model) -> set:
    return {p.dtype for p in model.parameters()} | {b.dtype for b in model.buffers() if b.is_floating_point()}


def _rounded(model):
    """The same model with its weights rounded to bfloat16 and kept in float32 (the reference)."""
    return model.to(torch.bfloat16).float()


def test_siglip2_encoder_runs_a_bfloat16_checkpoint_in_float32():
    from aecnav_plugins.encoders.siglip2 import Siglip2Settings
    from aecnav_plugins.encoders.siglip2.encoder import Siglip2Encoder

    half = Siglip2Encoder(Siglip2Settings(device="cpu"), model=tiny_siglip().to(torch.bfloat16), tokenizer=word_tokenizer())
    ref = Siglip2Encoder(Siglip2Settings(device="cpu"), model=_rounded(tiny_siglip()), tokenizer=word_tokenizer())
    assert _dtypes(half.model) == {torch.float32}
    for enc in (half, ref):
        enc.reset("chair", [], seed=0)
    a, b = half.encode(observation()), ref.encode(observation())
    assert a.scene_score == pytest.approx(b.scene_score, abs=1e-5)
    np.testing.assert_allclose(a.patch_scores, b.patch_scores, atol=1e-5)


def test_blip2_encoder_runs_a_bfloat16_checkpoint_in_float32():
    from aecnav_plugins.encoders.blip2 import Blip2Settings
    from aecnav_plugins.encoders.blip2.encoder import Blip2Encoder

    half = Blip2Encoder(Blip2Settings(device="cpu"), model=tiny_blip2_retrieval().to(torch.bfloat16), tokenizer=word_tokenizer())
    ref = Blip2Encoder(Blip2Settings(device="cpu"), model=_rounded(tiny_blip2_retrieval()), tokenizer=word_tokenizer())
    assert _dtypes(half.model) == {torch.float32}
    for enc in (half, ref):
        enc.reset("chair", [], seed=0)
    assert half.encode(observation()).scene_score == pytest.approx(ref.encode(observation()).scene_score, abs=1e-5)


def test_grounding_dino_boxes_run_a_bfloat16_checkpoint_in_float32(tmp_path):
    from aecnav_plugins.detectors.yolo_mobilesam.boxes import GroundingDinoBoxes

    model, processor = tiny_grounding_dino(str(tmp_path))
    gd = GroundingDinoBoxes("tiny", torch.device("cpu"), box_threshold=0.0, text_threshold=0.0,
                            model=model.to(torch.bfloat16), processor=processor)
    assert _dtypes(gd.model) == {torch.float32}
    boxes, scores, names = gd(observation(96, 128).rgb, ["chair", "sofa"])
    assert boxes.dtype == np.float32 and len(boxes) == len(scores) == len(names)

"""The blip2 encoder on a tiny random Blip2ForImageTextRetrieval."""

from __future__ import annotations

import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from aecnav_cli.errors import BackendUnavailable  # noqa: E402
from aecnav_plugins._perception_common.torch_ops import image_tensor  # noqa: E402
from aecnav_plugins.encoders.blip2 import Blip2Settings  # noqa: E402

from .tiny_models import observation, tiny_blip2_retrieval, word_tokenizer  # noqa: E402


@pytest.fixture(scope="module")
def encoder():
    from aecnav_plugins.encoders.blip2.encoder import Blip2Encoder

    return Blip2Encoder(Blip2Settings(device="cpu"), model=tiny_blip2_retrieval(), tokenizer=word_tokenizer())


def test_score_equals_the_models_own_itc_cosine(encoder):
    from aecnav_plugins.encoders.blip2.encoder import OPENAI_CLIP_MEAN, OPENAI_CLIP_STD

    encoder.reset("chair", ["sofa"], seed=0)
    obs = observation(40, 52, seed=1)
    f = encoder.encode(obs)
    assert f.patch_scores is None and f.patch_score is None  # the gate stays open
    tok = encoder.tokenizer(["seems like there is a chair ahead"], padding="max_length", max_length=32, return_tensors="pt")
    px = image_tensor(obs.rgb, (30, 30), torch.device("cpu"), OPENAI_CLIP_MEAN, OPENAI_CLIP_STD, mode="bicubic")
    with torch.inference_mode():
        ref = encoder.model(pixel_values=px, input_ids=tok["input_ids"], attention_mask=tok["attention_mask"],
                            use_image_text_matching_head=False).logits_per_image
    assert -1 <= f.scene_score <= 1
    assert f.scene_score == pytest.approx(float(ref[0, 0]), abs=1e-5)


def test_prompt_is_vlfms_with_lavis_cleanup(encoder):
    assert encoder.prompt("coffee_machine") == "seems like there is a coffee machine ahead"
    assert encoder.prompt("TV (Monitor)") == "seems like there is a tv monitor ahead"


def test_text_is_embedded_once_per_episode_and_images_change_the_score(encoder):
    before = encoder.text_calls
    encoder.reset("bed", [], seed=0)
    scores = {encoder.encode(observation(seed=s)).scene_score for s in range(3)}
    assert encoder.text_calls == before + 1
    assert len(scores) == 3


def test_missing_weights_fail_in_one_line(monkeypatch, tmp_path):
    from aecnav_plugins.encoders.blip2.encoder import Blip2Encoder

    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    with pytest.raises(BackendUnavailable) as err:
        Blip2Encoder(Blip2Settings(model_id="Salesforce/blip2-itm-vit-g", device="cpu"))
    assert "\n" not in str(err.value) and "Salesforce/blip2-itm-vit-g" in str(err.value) and "hf download" in str(err.value)

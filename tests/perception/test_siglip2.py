"""The siglip2 encoder on a tiny random SiglipModel (the class SigLIP2 FixRes checkpoints load as)."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from aecnav_cli.errors import BackendUnavailable  # noqa: E402
from aecnav_plugins._perception_common.torch_ops import image_tensor  # noqa: E402
from aecnav_plugins.encoders.siglip2 import Siglip2Settings  # noqa: E402

from .tiny_models import observation, tiny_siglip, word_tokenizer  # noqa: E402


@pytest.fixture(scope="module")
def encoder():
    from aecnav_plugins.encoders.siglip2.encoder import Siglip2Encoder

    return Siglip2Encoder(Siglip2Settings(device="cpu"), model=tiny_siglip(), tokenizer=word_tokenizer())


def test_scores_are_cosines_on_the_patch_grid(encoder):
    encoder.reset("chair", ["sofa"], seed=0)
    f = encoder.encode(observation(48, 64))
    assert -1.0 <= f.scene_score <= 1.0
    assert f.patch_scores.shape == (4, 4) and f.patch_scores.dtype == np.float32
    assert np.all(np.abs(f.patch_scores) <= 1.0 + 1e-6)
    assert f.patch_score == pytest.approx(float(f.patch_scores.max()))
    assert f.shared["image_size"] == (48, 64)


def test_scene_score_is_the_cosine_of_the_models_own_embeddings(encoder):
    encoder.reset("sofa", [], seed=0)
    obs = observation(40, 40, seed=5)
    f = encoder.encode(obs)
    m = encoder.model
    with torch.inference_mode():
        px = image_tensor(obs.rgb, (32, 32), encoder.device, mean=(0.5,) * 3, std=(0.5,) * 3)
        img = m.get_image_features(pixel_values=px)
        img = img if isinstance(img, torch.Tensor) else img.pooler_output
        tok = encoder.text.tokenizer(["this is a photo of sofa"], padding="max_length", max_length=64, return_tensors="pt")
        txt = m.get_text_features(input_ids=tok["input_ids"], attention_mask=tok["attention_mask"])
        txt = txt if isinstance(txt, torch.Tensor) else txt.pooler_output
    assert f.scene_score == pytest.approx(float(torch.nn.functional.cosine_similarity(img, txt)[0]), abs=1e-5)


def test_per_patch_head_equals_the_pooling_head_on_a_single_token(encoder):
    from aecnav_plugins.encoders.siglip2.encoder import map_head_per_patch

    head = encoder.model.vision_model.head
    token = torch.randn(2, 1, 32)  # one token: the probe's attention weight on it is exactly 1
    with torch.inference_mode():
        np.testing.assert_allclose(map_head_per_patch(head, token)[:, 0].numpy(), head(token).numpy(), atol=1e-5)


def test_goal_text_is_embedded_once_per_episode(encoder):
    before = encoder.text.calls
    encoder.reset("bed", ["sofa"], seed=0)
    for s in range(3):
        encoder.encode(observation(seed=s))
    assert encoder.text.calls == before + 1


def test_prompts_are_canonicalised_as_radio_does(encoder):
    assert encoder.text.prompts(["Coffee_Machine!", "TV-monitor"]) == [
        "this is a photo of coffee machine", "this is a photo of tvmonitor"]


def test_missing_weights_fail_in_one_line_and_respect_hf_hub_offline(monkeypatch, tmp_path):
    from aecnav_plugins.encoders.siglip2.encoder import Siglip2Encoder

    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    seen = {}
    import transformers

    real = transformers.AutoModel.from_pretrained

    def spy(repo, **kw):
        seen.update(kw)
        return real(repo, **kw)

    monkeypatch.setattr(transformers.AutoModel, "from_pretrained", spy)
    with pytest.raises(BackendUnavailable) as err:
        Siglip2Encoder(Siglip2Settings(model_id="google/siglip2-base-patch16-224", device="cpu"))
    msg = str(err.value)
    assert seen.get("local_files_only") is True
    assert "\n" not in msg and "google/siglip2-base-patch16-224" in msg and "hf download" in msg

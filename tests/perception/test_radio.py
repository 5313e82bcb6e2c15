"""The c-radio-v4 encoder against a RADIO stand-in (tests/perception/radio_standin.py) that
reproduces RADIOModel's documented output structure; the real code and weights are not on PyPI.
"""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from aecnav_cli.errors import BackendUnavailable  # noqa: E402
from aecnav_cli.kinds import Features  # noqa: E402
from aecnav_plugins._perception_common.torch_ops import image_tensor  # noqa: E402
from aecnav_plugins.encoders.radio import RadioSettings  # noqa: E402

from .radio_standin import RadioStandIn  # noqa: E402
from .tiny_models import observation, tiny_sam3, word_tokenizer  # noqa: E402

RES = 64  # 4 x 4 patches of 16 px


def make_encoder(**kw):
    from aecnav_plugins.encoders.radio.encoder import RadioEncoder

    return RadioEncoder(RadioSettings(**{"device": "cpu", "resolution": RES, **kw}), model=RadioStandIn())


def test_scene_and_patch_scores_are_cosines_with_the_goal_in_the_adaptor_space():
    enc = make_encoder()
    enc.reset("chair", ["sofa"], seed=0)
    obs = observation(48, 64)
    f = enc.encode(obs)
    assert f.patch_scores.shape == (4, 4) and f.patch_scores.dtype == np.float32
    assert -1 <= f.scene_score <= 1 and np.all(np.abs(f.patch_scores) <= 1 + 1e-6)

    lang = enc.model.adaptors["siglip2-g"]
    with torch.inference_mode():
        x = image_tensor(obs.rgb, (RES, RES), torch.device("cpu"))
        out = enc.model(x)
        e_g = torch.nn.functional.normalize(lang.encode_text(lang.tokenizer(["this is a photo of chair"])), dim=-1)
        scene = torch.nn.functional.cosine_similarity(out["siglip2-g"].summary, e_g)[0]
        _, raw = enc.model.tokens(x)  # the patch tokens before RADIO's feature_normalizer
        per_patch = torch.nn.functional.cosine_similarity(lang.head_mlp(raw[0]), e_g)
    assert f.scene_score == pytest.approx(float(scene), abs=1e-5)
    np.testing.assert_allclose(f.patch_scores.ravel(), per_patch.numpy(), atol=1e-5)


def test_patch_scores_read_the_tokens_the_summary_head_was_trained_on_not_the_normalised_features():
    """RADIO feeds head_mlp the raw summary token and only the patch features pass feature_normalizer
    (PHI-S); so the summary head applied per patch must read the raw patch tokens, and the adaptors'
    feature heads (the sam3 adaptor) the normalised ones, exactly as RADIO's forward hands them."""
    enc = make_encoder()
    enc.reset("chair", [], seed=0)
    obs = observation(seed=4)
    f = enc.encode(obs)
    lang, sam3 = enc.model.adaptors["siglip2-g"], enc.sam3.inner
    with torch.inference_mode():
        x = image_tensor(obs.rgb, (RES, RES), torch.device("cpu"))
        _, raw = enc.model.tokens(x)
        normalised = enc.model.feature_normalizer(raw)
        e_g = enc.goal_embedding
        on_raw = torch.nn.functional.cosine_similarity(lang.head_mlp(raw[0]), e_g)
        on_normalised = torch.nn.functional.cosine_similarity(lang.head_mlp(normalised[0]), e_g)
        sam3_expected = sam3.feat_mlp(normalised)[0].T.reshape(1, -1, 4, 4)
    np.testing.assert_allclose(f.patch_scores.ravel(), on_raw.numpy(), atol=1e-5)
    assert np.abs(f.patch_scores.ravel() - on_normalised.numpy()).max() > 1e-2  # the old path differs
    torch.testing.assert_close(f.shared["sam3_vision"](), sam3_expected)


def test_a_hub_build_with_a_half_precision_backbone_runs_on_the_cpu_in_float32():
    """hubconf.py casts the backbone to the checkpoint's dtype and leaves the adaptors in float32;
    on the CPU the encoder makes the whole model (and the conditioner's cast) float32."""
    from aecnav_plugins.encoders.radio.encoder import RadioEncoder

    model = RadioStandIn(hub_dtype=torch.bfloat16)
    assert {p.dtype for p in model.parameters()} == {torch.bfloat16, torch.float32}  # the mixed build
    enc = RadioEncoder(RadioSettings(device="cpu", resolution=RES), model=model)
    assert {p.dtype for p in enc.model.parameters()} | {b.dtype for b in enc.model.buffers()} == {torch.float32}
    assert enc.model.input_conditioner.dtype == torch.float32
    enc.reset("chair", [], seed=0)
    f = enc.encode(observation())
    assert f.patch_scores.dtype == np.float32 and np.isfinite(f.patch_scores).all()
    assert f.shared["sam3_vision"]().dtype == torch.float32


def test_feature_head_projection_uses_the_adaptors_patch_features():
    a, b = make_encoder(), make_encoder(patch_projection="feature_head")
    for e in (a, b):
        e.reset("chair", [], seed=0)
    fa, fb = a.encode(observation(seed=2)), b.encode(observation(seed=2))
    assert fa.scene_score == pytest.approx(fb.scene_score)
    assert not np.allclose(fa.patch_scores, fb.patch_scores)


def test_sam3_adaptor_runs_only_when_its_features_are_read():
    enc = make_encoder()
    enc.reset("chair", [], seed=0)
    sam3 = enc.sam3.inner
    f = enc.encode(observation())
    assert sam3.calls == 0, "a closed gate must cost nothing"
    lazy = f.shared["sam3_vision"]
    v1, v2 = lazy(), lazy.get()
    assert sam3.calls == 1 and v1 is v2
    assert tuple(v1.shape) == (1, 32, 4, 4) and v1.dtype == torch.float32


def test_goal_text_is_embedded_once_per_episode():
    enc = make_encoder()
    enc.reset("sofa", ["bed"], seed=0)
    for s in range(3):
        enc.encode(observation(seed=s))
    assert enc.model.adaptors["siglip2-g"].text_calls == 1 and enc.text_calls == 1


def test_text_tower_from_transformers_when_the_adaptor_has_none():
    from aecnav_plugins.encoders.radio.encoder import RadioEncoder

    from .tiny_models import tiny_siglip

    text = tiny_siglip().text_model  # a 32-wide text space, so the stand-in's adaptor projects to 32
    model = RadioStandIn(text_dim=32)
    enc = RadioEncoder(RadioSettings(device="cpu", resolution=RES), model=model, text_fn=text, tokenizer=word_tokenizer())
    enc.reset("chair", [], seed=0)
    f = enc.encode(observation())
    assert enc._siglip.calls == 1 and -1 <= f.scene_score <= 1


def test_radio_sam3_features_drive_the_sam3_detector_without_re_encoding():
    from aecnav_plugins.detectors.sam3 import Sam3Settings
    from aecnav_plugins.detectors.sam3.detector import Sam3Detector

    enc = make_encoder()
    det = Sam3Detector(Sam3Settings(device="cpu", resolution=56, min_score=0.0), model=tiny_sam3(), tokenizer=word_tokenizer())
    enc.reset("chair", ["sofa"], seed=0)
    det.reset("chair", ["sofa"], seed=0)
    called = []
    orig = det.model.get_vision_features
    det.model.get_vision_features = lambda **kw: called.append(1) or orig(**kw)
    obs = observation(40, 50)
    dets = det.detect(obs, enc.encode(obs))
    assert called == [] and det.last_used_shared and enc.sam3.inner.calls == 1
    assert all(d.mask.shape == (40, 50) for d in dets)


def test_resolution_must_be_a_multiple_of_the_patch_size():
    with pytest.raises(ValueError, match="multiple of 16"):
        make_encoder(resolution=70)


def test_missing_radio_weights_fail_in_one_line_naming_them(monkeypatch, tmp_path):
    from aecnav_plugins.encoders.radio.encoder import RadioEncoder

    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.setattr(torch.hub, "get_dir", lambda: str(tmp_path))  # an empty hub cache
    with pytest.raises(BackendUnavailable) as err:
        RadioEncoder(RadioSettings(device="cpu"))
    msg = str(err.value)
    assert "\n" not in msg
    assert "c-radio_v4-so400m" in msg and "huggingface.co/nvidia/C-RADIOv4-SO400M" in msg and "HF_HUB_OFFLINE" in msg


def test_torch_hub_is_called_as_the_radio_readme_does(monkeypatch, tmp_path):
    from aecnav_plugins.encoders.radio.encoder import RadioEncoder

    calls = []
    monkeypatch.setattr(torch.hub, "load", lambda *a, **kw: calls.append((a, kw)) or RadioStandIn())
    RadioEncoder(RadioSettings(device="cpu", resolution=RES, trust_remote_code=True))
    (repo, entry), kw = calls[0]
    assert (repo, entry) == ("NVlabs/RADIO", "radio_model")
    assert kw["version"] == "c-radio_v4-so400m" and kw["adaptor_names"] == ["siglip2-g", "sam3"]
    assert kw["source"] == "github" and kw["trust_repo"] is True and kw["skip_validation"] is True

    RadioEncoder(RadioSettings(device="cpu", resolution=RES, hub_repo=str(tmp_path), trust_remote_code=True))
    assert calls[1][0][0] == str(tmp_path) and calls[1][1]["source"] == "local" and "trust_repo" not in calls[1][1]


def test_a_package_missing_for_the_radio_code_names_the_extra(monkeypatch):
    from aecnav_plugins.encoders.radio.encoder import RadioEncoder

    def load(*a, **kw):
        raise ModuleNotFoundError("No module named 'timm'", name="timm")

    monkeypatch.setattr(torch.hub, "load", load)
    with pytest.raises(BackendUnavailable, match=r"'timm'.*aecnav\[radio\]"):
        RadioEncoder(RadioSettings(device="cpu", resolution=RES, trust_remote_code=True))

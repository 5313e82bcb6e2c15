"""Real-weight checks (``pytest -m weights tests/perception``): each skips with the reason when its
weights are not in the local caches. Nothing is downloaded: HF_HUB_OFFLINE is set for them."""

from __future__ import annotations

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("transformers")

from aecnav_cli.errors import BackendUnavailable  # noqa: E402
from aecnav_cli.kinds import Features  # noqa: E402

from .tiny_models import observation  # noqa: E402

pytestmark = pytest.mark.weights


@pytest.fixture(autouse=True)
def offline(monkeypatch):
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")


def build_or_skip(factory):
    try:
        return factory()
    except BackendUnavailable as exc:
        pytest.skip(f"weights absent: {exc}")


def test_siglip2_base_scores_a_frame():
    from aecnav_plugins.encoders.siglip2 import Siglip2Settings
    from aecnav_plugins.encoders.siglip2.encoder import Siglip2Encoder

    enc = build_or_skip(lambda: Siglip2Encoder(Siglip2Settings()))
    enc.reset("chair", [], seed=0)
    f = enc.encode(observation(480, 640))
    assert f.patch_scores.shape == (14, 14) and -1 <= f.scene_score <= 1


def test_blip2_itm_scores_a_frame():
    from aecnav_plugins.encoders.blip2 import Blip2Settings
    from aecnav_plugins.encoders.blip2.encoder import Blip2Encoder

    enc = build_or_skip(lambda: Blip2Encoder(Blip2Settings()))
    enc.reset("chair", [], seed=0)
    assert -1 <= enc.encode(observation(480, 640)).scene_score <= 1


def test_c_radio_v4_feeds_sam3_on_its_shared_features():
    from aecnav_plugins.detectors.sam3 import Sam3Settings
    from aecnav_plugins.detectors.sam3.detector import Sam3Detector
    from aecnav_plugins.encoders.radio import RadioSettings
    from aecnav_plugins.encoders.radio.encoder import RadioEncoder

    enc = build_or_skip(lambda: RadioEncoder(RadioSettings()))
    det = build_or_skip(lambda: Sam3Detector(Sam3Settings()))
    enc.reset("chair", ["sofa", "bench", "stool"], seed=0)
    det.reset("chair", ["sofa", "bench", "stool"], seed=0)
    obs = observation(480, 640)
    f = enc.encode(obs)
    assert f.patch_scores.shape == (42, 42)
    assert tuple(f.shared["sam3_vision"]().shape) == (1, 1024, 42, 42)
    for d in det.detect(obs, f):
        assert d.mask.shape == (480, 640)
    assert det.last_used_shared


def test_sam3_alone_detects_on_its_own_encoder():
    from aecnav_plugins.detectors.sam3 import Sam3Settings
    from aecnav_plugins.detectors.sam3.detector import Sam3Detector

    det = build_or_skip(lambda: Sam3Detector(Sam3Settings()))
    det.reset("chair", ["sofa"], seed=0)
    dets = det.detect(observation(480, 640), Features(scene_score=0.0))
    assert all(d.mask.shape == (480, 640) and 0 <= d.goal_score <= 1 for d in dets)


def test_yolo_mobilesam_with_grounding_dino_and_mobile_sam_weights():
    from aecnav_plugins.detectors.yolo_mobilesam import YoloMobileSamSettings
    from aecnav_plugins.detectors.yolo_mobilesam.detector import YoloMobileSamDetector

    det = build_or_skip(lambda: YoloMobileSamDetector(YoloMobileSamSettings()))
    det.reset("coffee machine", ["kettle"], seed=0)
    dets = det.detect(observation(480, 640), None)
    assert all(d.mask.shape == (480, 640) for d in dets)
    assert isinstance(dets, list) and np.all([0 <= d.goal_score <= 1 for d in dets])

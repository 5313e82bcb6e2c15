"""Evidence-gated perception: the gate, its counters, and the detector contract check."""

import numpy as np
import pytest

from aecnav_cli.kinds import Detection, Detector, Encoder, Features
from aecnav_cli.nav.params import GateConfig
from aecnav_cli.nav.perception import Gate, check_detections, perceive

from .scene import CHAIR, frame, pose


def _features(max_patch):
    if max_patch is None:
        return Features(scene_score=0.1)
    return Features(scene_score=0.1, patch_scores=np.array([[0.0, max_patch]], np.float32))


def test_gate_opens_above_tau_gate_and_counts_skips():
    gate = Gate(GateConfig(tau_gate=0.08))
    opened = [gate.is_open(_features(s)) for s in (0.05, 0.08, 0.081, 0.2, -0.1)]
    assert opened == [False, False, True, True, False]
    assert (gate.calls, gate.skips) == (5, 3)
    assert gate.skip_rate == pytest.approx(0.6)
    gate.reset()
    assert (gate.calls, gate.skips, gate.skip_rate) == (0, 0, 0.0)


def test_encoder_without_patch_scores_leaves_gate_open():
    gate = Gate(GateConfig())
    assert gate.is_open(_features(None))
    assert gate.is_open(Features(scene_score=0.0, patch_scores=np.zeros((0, 0), np.float32)))
    assert gate.skips == 0 and gate.calls == 2


def test_disabled_gate_is_always_open():
    gate = Gate(GateConfig(enabled=False))
    assert all(gate.is_open(_features(-1.0)) for _ in range(3))
    assert gate.skips == 0


class _Enc(Encoder):
    def __init__(self, patch):
        self.patch = patch

    def reset(self, goal, confusers, seed):
        pass

    def encode(self, obs):
        return _features(self.patch)


class _Det(Detector):
    def __init__(self, dets):
        self.dets = dets
        self.calls = 0

    def reset(self, goal, confusers, seed):
        pass

    def detect(self, obs, features):
        self.calls += 1
        return self.dets


def test_perceive_skips_the_detector_when_the_gate_is_shut():
    obs, ids = frame([CHAIR], pose(0.0, 0.0))
    d = _Det([Detection(ids == 1, 0.7, 0.1)])
    shut = perceive(obs, _Enc(0.01), d, Gate(GateConfig()))
    assert not shut.gate_open and shut.detections == [] and d.calls == 0
    opened = perceive(obs, _Enc(0.3), d, Gate(GateConfig()))
    assert opened.gate_open and len(opened.detections) == 1 and d.calls == 1


def test_detection_contract_violations_name_the_problem():
    obs, ids = frame([CHAIR], pose(0.0, 0.0))
    with pytest.raises(ValueError, match="mask"):
        check_detections([Detection(ids[::2] == 1, 0.7, 0.1)], obs, "mydet")
    with pytest.raises(ValueError, match="mydet.*goal_score"):
        check_detections([Detection(ids == 1, 1.5, 0.1)], obs, "mydet")
    with pytest.raises(ValueError, match="mask"):
        check_detections([Detection((ids == 1).astype(np.uint8), 0.5, 0.1)], obs, "mydet")

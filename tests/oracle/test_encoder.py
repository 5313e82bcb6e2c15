"""The oracle encoder: gate-friendly patch scores, a semantic prior in the scene score, determinism."""

import numpy as np

from aecnav_plugins.encoders.oracle.encoder import OracleEncoder
from tests.oracle.frames import CENTRE, frame

TAU_GATE = 0.08  # the paper's gate threshold (GateConfig.tau_gate)


def _patch(enc, obs, n=300):
    return np.array([enc.encode(obs).patch_score for _ in range(n)])


def test_visible_goal_opens_the_gate_and_an_empty_view_mostly_does_not():
    enc = OracleEncoder()
    enc.reset("chair", [], 0)
    with_goal = _patch(enc, frame([("chair", CENTRE, 2.0)]))
    empty = _patch(enc, frame([], room_type="bathroom"))
    assert np.mean(with_goal > TAU_GATE) > 0.95 and 0.09 < np.median(with_goal) < 0.22
    assert np.mean(empty > TAU_GATE) < 0.15


def test_confusers_raise_spurious_peaks_unrelated_objects_do_not():
    enc = OracleEncoder()
    enc.reset("chair", [], 1)
    confuser = _patch(enc, frame([("armchair", CENTRE, 2.0)], room_type="bathroom"))
    unrelated = _patch(enc, frame([("towel", CENTRE, 2.0)], room_type="bathroom"))
    assert np.median(confuser) > TAU_GATE > np.median(unrelated)


def test_scene_score_carries_the_room_prior_and_the_goal():
    enc = OracleEncoder()
    enc.reset("bed", [], 2)
    bedroom = np.mean([enc.encode(frame([], "bedroom")).scene_score for _ in range(100)])
    kitchen = np.mean([enc.encode(frame([], "kitchen")).scene_score for _ in range(100)])
    with_bed = np.mean([enc.encode(frame([("bed", (20, 110, 20, 140), 2.0)], "bedroom")).scene_score for _ in range(100)])
    near_obj = np.mean([enc.encode(frame([("nightstand", CENTRE, 2.0)], "kitchen")).scene_score for _ in range(100)])
    assert kitchen < bedroom - 0.05 and bedroom < with_bed - 0.05
    assert near_obj > kitchen + 0.01  # a nightstand suggests a bed nearby
    assert 0.0 <= kitchen and with_bed < 0.35


def test_patch_grid_localises_the_goal():
    enc = OracleEncoder()
    enc.reset("toilet", [], 3)
    f = enc.encode(frame([("toilet", (0, 60, 0, 80), 1.5)], "bathroom"))  # top-left quarter
    r, c = np.unravel_index(np.argmax(f.patch_scores), f.patch_scores.shape)
    assert f.patch_scores.shape == (42, 42) and r < 21 and c < 21


def test_same_seed_same_scores():
    obs = frame([("sofa", CENTRE, 2.5)])

    def run(seed):
        enc = OracleEncoder()
        enc.reset("couch", [], seed)
        return [enc.encode(obs).patch_scores.tobytes() for _ in range(5)]

    assert run(4) == run(4) and run(4) != run(5)


def test_every_oracle_knob_is_a_described_setting():
    from aecnav_plugins.detectors.oracle.settings import OracleDetectorSettings
    from aecnav_plugins.encoders.oracle.settings import OracleEncoderSettings

    for model in (OracleEncoderSettings, OracleDetectorSettings):
        assert model.model_config["extra"] == "forbid" and model.model_config["frozen"]
        for name, field in model.model_fields.items():
            assert field.description and len(field.description) > 20, name

"""The oracle encoder: gate-friendly patch scores, a semantic prior in the scene score, determinism."""

import warnings

import numpy as np
import pytest

from aecnav_cli.errors import AecnavError, UnknownGoalError
from aecnav_plugins.encoders.oracle.encoder import OracleEncoder as _OracleEncoder
from aecnav_plugins.encoders.oracle.settings import OracleEncoderSettings
from tests.oracle.frames import CENTRE, frame

TAU_GATE = 0.08  # the paper's gate threshold (GateConfig.tau_gate)


def OracleEncoder(**kw):  # noqa: N802: the distribution tests below draw many frames, so they use the i.i.d. model
    return _OracleEncoder(OracleEncoderSettings(**{"noise_model": "iid", **kw}))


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


def test_iid_model_same_seed_same_scores():
    obs = frame([("sofa", CENTRE, 2.5)])

    def run(seed):
        enc = OracleEncoder()
        enc.reset("couch", [], seed)
        return [enc.encode(obs).patch_scores.tobytes() for _ in range(5)]

    assert run(4) == run(4) and run(4) != run(5)
    assert len(set(run(4))) == 5  # i.i.d.: the same view scores differently each time


def _visible(**kw):
    enc = _OracleEncoder(OracleEncoderSettings(**kw))
    assert enc.settings.noise_model == "visible"  # the default
    return enc


def _with_scene(obs, scene_id):
    obs.truth.extra["scene_id"] = scene_id
    return obs


def test_visible_model_same_view_same_scores_whatever_the_seed_or_history():
    obs, other = frame([("sofa", CENTRE, 2.5)]), frame([("table", CENTRE, 2.5)])
    enc = _visible()
    enc.reset("sofa", [], 1)
    a = enc.encode(obs)
    enc.encode(other)
    enc.reset("sofa", [], 99)
    b = enc.encode(obs)
    assert a.scene_score == b.scene_score and a.patch_scores.tobytes() == b.patch_scores.tobytes()
    assert enc.encode(other).scene_score != a.scene_score


def test_visible_model_error_is_a_fixed_offset_per_thing_mixed_by_pixel_share():
    enc = _visible(scene_prior_weight=0.0, scene_goal_weight=0.0)  # leave only base + error
    enc.reset("bed", [], 0)
    base = enc.settings.scene_base
    # the same two things (a towel box and the room surface) at the same shares, elsewhere in the image
    left = frame([("towel", (0, 40, 0, 40), 2.0)], room_type="bathroom")
    right = frame([("towel", (80, 120, 120, 160), 2.0)], room_type="bathroom")
    assert enc.encode(left).scene_score == pytest.approx(enc.encode(right).scene_score, abs=1e-12)
    # a view filled by one thing is off by exactly that thing's offset; a mixed view by the share-weighted mean
    full = enc.encode(frame([("towel", (0, 120, 0, 160), 2.0)])).scene_score - base
    wall = enc.encode(frame([])).scene_score - base
    share = 40 * 40 / (120 * 160)
    mixed = enc.encode(left).scene_score - base
    assert mixed == pytest.approx(share * full + (1 - share) * wall, abs=1e-9)


def test_visible_model_offsets_differ_per_house_and_goal_with_the_set_spread():
    enc = _visible(scene_prior_weight=0.0, scene_goal_weight=0.0, scene_noise_std=0.01)
    enc.reset("bed", [], 0)
    wall = [enc.encode(_with_scene(frame([]), f"seed0/house{i}.house.json")).scene_score for i in range(400)]
    assert 0.008 < np.std(wall) < 0.012 and abs(np.mean(wall) - enc.settings.scene_base) < 0.002
    enc.reset("toilet", [], 0)
    other_goal = [enc.encode(_with_scene(frame([]), f"seed0/house{i}.house.json")).scene_score for i in range(400)]
    assert abs(np.corrcoef(wall, other_goal)[0, 1]) < 0.2


def test_unknown_goal_is_a_one_line_error_or_a_documented_uniform_prior():
    enc = _visible(unknown_goal="error")
    with pytest.raises(UnknownGoalError, match="does not know the goal 'coffee mug'.*unknown_goal=uniform") as err:
        enc.reset("coffee mug", [], 0)
    assert isinstance(err.value, AecnavError) and "\n" not in str(err.value)
    enc = _visible()  # the default: the uniform prior, with a warning once per goal
    with pytest.warns(UserWarning, match="does not know the goal 'coffee mug'.*unknown_goal=uniform"):
        enc.reset("coffee mug", [], 0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        enc.reset("coffee mug", [], 1)  # not again
        enc.reset("bed", [], 0)  # a known goal: no warning
    enc.reset("coffee mug", [], 0)
    kitchen, bedroom = (enc.encode(frame([], room_type=t)) for t in ("kitchen", "bedroom"))
    assert kitchen.shared["semantic_prior"] == bedroom.shared["semantic_prior"] > 0
    assert enc.encode(frame([("coffee_mug", CENTRE, 2.0)])).patch_score > TAU_GATE  # the goal itself still responds


def test_truth_categories_are_normalised_like_prompts():
    enc = _visible()
    enc.reset("coffee_machine", [], 0)
    assert enc.encode(frame([("Coffee Machine", CENTRE, 2.0)])).patch_score > TAU_GATE


def test_every_oracle_knob_is_a_described_setting():
    from aecnav_plugins.detectors.oracle.settings import OracleDetectorSettings
    from aecnav_plugins.encoders.oracle.settings import OracleEncoderSettings

    for model in (OracleEncoderSettings, OracleDetectorSettings):
        assert model.model_config["extra"] == "forbid" and model.model_config["frozen"]
        for name, field in model.model_fields.items():
            assert field.description and len(field.description) > 20, name


@pytest.mark.parametrize("goal_in_view", [True, False])
def test_an_instance_only_between_the_strided_pixels_changes_nothing(goal_in_view):
    """The counts read every truth_stride-th pixel, the goal coverage every pixel: an id that only
    a pixel off the strided grid shows (here the highest id in the image) scores 0 and leaves the
    features as they are."""
    enc = _OracleEncoder(OracleEncoderSettings(noise_model="visible"))
    enc.reset("chair", [], 0)
    a = frame([("chair", CENTRE, 2.0)] if goal_in_view else [("towel", CENTRE, 2.0)])
    b = frame([("chair", CENTRE, 2.0)] if goal_in_view else [("towel", CENTRE, 2.0)])
    k = enc.settings.truth_stride
    assert k > 1
    b.truth.instance_ids[1, 1] = 99  # off the strided grid; no category
    fa, fb = enc.encode(a), enc.encode(b)
    assert fa.scene_score == fb.scene_score
    assert np.array_equal(fa.patch_scores, fb.patch_scores)
    assert (fa.patch_scores.max() > 0.1) == goal_in_view  # the goal's peak (goal_peak_mean 0.16), or none

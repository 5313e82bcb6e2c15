"""The oracle detector's error model against its settings (statistical tests with tolerances)."""

import numpy as np
import pytest

from aecnav_cli.kinds import Features
from aecnav_plugins.detectors.oracle.detector import OracleDetector, ragged
from aecnav_plugins.detectors.oracle.settings import OracleDetectorSettings
from aecnav_plugins.detectors.oracle.similarity import normalize, similarity
from tests.oracle.frames import CENTRE, frame

N = 3000
FEATS = Features(0.0)


def _tol(p: float, n: int) -> float:
    return 4.5 * np.sqrt(p * (1 - p) / n) + 1e-3  # 4.5 sigma of a binomial share


def _run(det, obs, n=N):
    return [det.detect(obs, FEATS) for _ in range(n)]


@pytest.mark.parametrize("p_miss", [0.2, 0.5])
def test_miss_rate_matches_p_miss(p_miss):
    det = OracleDetector(OracleDetectorSettings(p_miss=p_miss, fp_rate=0.0))
    det.reset("chair", [], seed=1)
    obs = frame([("chair", CENTRE, 1.5)])
    missed = np.mean([not any(d.mask[60, 80] for d in ds) for ds in _run(det, obs)])
    assert abs(missed - p_miss) < _tol(p_miss, N)


@pytest.mark.parametrize("fp_rate", [0.05, 0.2])
def test_false_positive_rate_matches_fp_rate(fp_rate):
    det = OracleDetector(OracleDetectorSettings(fp_rate=fp_rate))
    det.reset("chair", ["bench"], seed=2)
    obs = frame([("towel", CENTRE, 2.0)])  # unrelated to both prompts
    per_frame = [len(ds) for ds in _run(det, obs)]
    assert max(per_frame) <= 1
    assert abs(np.mean(per_frame) - fp_rate) < _tol(fp_rate, N)


def test_true_goal_scores_high_on_the_goal_prompt():
    det = OracleDetector(OracleDetectorSettings(p_miss=0.0, fp_rate=0.0))
    scores = []
    for seed in range(300):  # many episodes: the per-instance bias varies too
        det.reset("chair", ["armchair"], seed)
        scores += [d.goal_score for ds in _run(det, frame([("chair", CENTRE, 1.5)]), 5) for d in ds]
    q10, q50, q90 = np.percentile(scores, [10, 50, 90])
    assert 0.55 < q10 and 0.7 < q50 < 0.85 and q90 < 0.95


def test_confuser_scores_high_on_its_own_prompt_and_sometimes_passes_as_the_goal():
    det = OracleDetector(OracleDetectorSettings(p_miss=0.0, fp_rate=0.0))
    g, c = [], []
    for seed in range(300):
        det.reset("chair", ["armchair", "bench"], seed)
        for ds in _run(det, frame([("armchair", CENTRE, 1.5)]), 5):
            g += [d.goal_score for d in ds]
            c += [d.confuser_score for d in ds]
            assert all(d.confuser_label == "armchair" or d.confuser_score < 0.75 for d in ds)
    g, c = np.array(g), np.array(c)
    assert 0.45 < np.median(g) < 0.7  # looks like a chair
    assert np.mean(c > g) > 0.85  # but more like an armchair
    assert 0.2 < np.mean(g > 0.6) < 0.7  # and now and then passes as one


def test_scores_fall_with_distance_and_truncation():
    det = OracleDetector(OracleDetectorSettings(p_miss=0.0, fp_rate=0.0, score_noise_std=0.0))
    det.reset("bed", [], 3)
    near = det.detect(frame([("bed", CENTRE, 1.0)]), FEATS)[0].goal_score
    far = det.detect(frame([("bed", CENTRE, 5.0)]), FEATS)[0].goal_score
    cut = det.detect(frame([("bed", (40, 80, 0, 40), 1.0)]), FEATS)[0].goal_score
    assert far < near - 0.1 and cut < near - 0.05


def test_small_and_unrelated_instances_are_not_detected():
    det = OracleDetector(OracleDetectorSettings(p_miss=0.0, fp_rate=0.0))
    det.reset("toilet", ["sink"], 4)
    assert det.detect(frame([("toilet", (10, 12, 10, 12), 1.0)]), FEATS) == []  # 4 px
    assert det.detect(frame([("bed", CENTRE, 1.0)]), FEATS) == []


def test_masks_follow_the_instance_with_a_ragged_edge():
    det = OracleDetector(OracleDetectorSettings(p_miss=0.0, fp_rate=0.0))
    det.reset("sofa", [], 5)
    d = det.detect(frame([("sofa", CENTRE, 2.0)]), FEATS)[0]
    truth = np.zeros_like(d.mask)
    truth[40:80, 60:100] = True
    iou = (d.mask & truth).sum() / (d.mask | truth).sum()
    assert 0.85 < iou < 1.0
    assert d.box_xyxy is not None and abs(d.box_xyxy[0] - 60) <= 1 and abs(d.box_xyxy[2] - 100) <= 1
    assert np.array_equal(ragged(truth, 0.0, np.random.default_rng(0)), truth)


def test_same_seed_same_detections_other_seed_other_detections():
    obs = frame([("chair", CENTRE, 2.0), ("bench", (40, 80, 110, 150), 2.5)])

    def run(seed):
        det = OracleDetector()
        det.reset("Chair", ["bench", "stool"], seed)
        return [(round(d.goal_score, 12), round(d.confuser_score, 12), int(d.mask.sum())) for ds in _run(det, obs, 30) for d in ds]

    assert run(7) == run(7) and run(7) != run(8)


def test_prompt_names_are_normalised():
    assert normalize("Potted plant") == "plant" and normalize("TV") == "tv_monitor" and normalize("couch") == "sofa"
    assert normalize("tv monitor") == "tv_monitor" and normalize("trash can") == "trash_can"
    assert similarity("chair", "office chair") > 0.8 and similarity("chair", "table|chair") == 1.0
    assert similarity("bench", "chair") == similarity("chair", "bench") > 0.3
    assert similarity("bed", "coffee machine") < 0.1


def test_detect_without_truth_is_a_clear_error():
    det = OracleDetector()
    det.reset("chair", [], 0)
    obs = frame([])
    obs.truth = None
    with pytest.raises(ValueError, match="ground truth"):
        det.detect(obs, FEATS)


def test_truth_categories_spelt_otherwise_are_normalised_like_prompts():
    det = OracleDetector()
    det.reset("coffee_machine", [], 0)
    spelt = _run(det, frame([("Coffee Machine", CENTRE, 2.0)]), 40)
    assert np.mean([any(d.goal_score > 0.3 for d in ds) for ds in spelt]) > 0.5


def test_instance_stats_are_numpys_bincounts_and_boxes():
    from aecnav_plugins.detectors.oracle.detector import instance_stats

    rng = np.random.default_rng(4)
    ids = np.zeros((48, 64), np.int32)
    ids[5:20, 0:9] = 3  # at the left edge
    ids[30:48, 40:52] = 7  # at the bottom edge
    ids[rng.random(ids.shape) < 0.05] = 5  # scattered
    depth = rng.uniform(0.2, 6.0, ids.shape).astype(np.float32)
    depth[rng.random(ids.shape) < 0.2] = 0.0  # invalid pixels do not count towards the mean depth
    counts, depth_sum, depth_n, box = instance_stats(ids, depth)
    flat, valid = ids.ravel(), depth.ravel() > 0
    assert np.array_equal(counts, np.bincount(flat))
    assert np.array_equal(depth_sum, np.bincount(flat[valid], weights=depth.ravel()[valid], minlength=len(counts)))  # same bits
    assert np.array_equal(depth_n, np.bincount(flat[valid], minlength=len(counts)))
    for inst in (3, 5, 7):
        ys, xs = np.nonzero(ids == inst)
        assert tuple(box[inst]) == (ys.min(), ys.max(), xs.min(), xs.max())
    ids[0, 0] = -1
    with pytest.raises(ValueError, match="instance ids"):
        instance_stats(ids, depth)


def test_instance_stats_by_runs_equal_numpys_on_blocky_frames():
    """Frames of overlapping blocks (long runs, as rendered instances are) and scattered pixels: the
    run-by-run pass gives numpy's counts, depth sums (bit for bit) and boxes."""
    from aecnav_plugins.detectors.oracle.detector import instance_stats

    rng = np.random.default_rng(11)
    for _ in range(10):
        ids = np.zeros((120, 160), np.int32)
        for _ in range(int(rng.integers(1, 15))):
            r0, c0 = int(rng.integers(0, 110)), int(rng.integers(0, 150))
            ids[r0:r0 + int(rng.integers(1, 60)), c0:c0 + int(rng.integers(1, 90))] = int(rng.integers(1, 300))
        ids[rng.random(ids.shape) < 0.02] = int(rng.integers(1, 300))
        depth = rng.uniform(0.2, 6.0, ids.shape).astype(np.float32)
        depth[rng.random(ids.shape) < 0.2] = 0.0
        counts, depth_sum, depth_n, box = instance_stats(ids, depth)
        flat, valid = ids.ravel(), depth.ravel() > 0
        assert len(counts) == ids.max() + 1 and np.array_equal(counts, np.bincount(flat))
        assert np.array_equal(depth_sum, np.bincount(flat[valid], weights=depth.ravel()[valid], minlength=len(counts)))
        assert np.array_equal(depth_n, np.bincount(flat[valid], minlength=len(counts)))
        for inst in np.unique(ids):
            ys, xs = np.nonzero(ids == inst)
            assert tuple(box[inst]) == (ys.min(), ys.max(), xs.min(), xs.max())


@pytest.mark.parametrize("where", ["inside", "corner", "edge"])
def test_a_detection_worked_out_on_its_crop_equals_one_worked_out_on_the_whole_image(where):
    """The ragged band, its random flips and the box from a crop with a pixel to spare are those of
    the whole image, drawn from the generator in the same order."""
    h, w = 60, 80
    r0, r1, c0, c1 = {"inside": (20, 35, 30, 50), "corner": (0, 12, 0, 15), "edge": (40, 60, 10, 79)}[where]
    mask = np.zeros((h, w), bool)
    mask[r0:r1, c0:c1] = True
    mask[r0 + 2, c0 + 3] = False  # a hole: inner boundary pixels too
    crop = (max(r0 - 1, 0), min(r1 + 1, h), max(c0 - 1, 0), min(c1 + 1, w))
    whole, cropped = OracleDetector(), OracleDetector()
    for det in (whole, cropped):
        det.reset("chair", ["bench"], seed=9)
    scores = np.array([0.7, 0.3])
    a = whole._detection(mask, scores)
    b = cropped._detection(mask, scores, crop)
    assert np.array_equal(a.mask, b.mask) and a.box_xyxy == b.box_xyxy
    assert (a.mask != mask).any()  # the edge was made ragged
    assert whole._rng.random() == cropped._rng.random()  # and the same draws were used

"""The evidence terms of Eq. 6-7 against docs/METHOD.md's worked numbers, computed by hand."""

import math

import pytest

from aecnav_cli.nav.evidence import logit, miss_term, rescale_score, semantic_term
from aecnav_cli.nav.params import EvidenceConfig

CFG = EvidenceConfig()


def test_rescaling_maps_tau_det_to_half_and_stays_below_one():
    assert rescale_score(0.4, 0.4) == pytest.approx(0.5)
    assert rescale_score(0.7, 0.4) == pytest.approx(0.75)
    assert rescale_score(0.8, 0.4) == pytest.approx(0.5 + 0.5 * 0.4 / 0.6)
    assert rescale_score(1.0, 0.4) == pytest.approx(1 - 1e-6)
    assert math.isfinite(logit(rescale_score(1.0, 0.4)))
    assert logit(rescale_score(0.41, 0.4)) >= 0.0


def test_goal_dominated_detection_adds_alpha_logit_of_rescaled_goal_score():
    # s~_g = 0.75, logit = ln 3
    assert semantic_term(0.70, 0.45, 1.0, CFG) == pytest.approx(0.7 * math.log(3.0))
    assert semantic_term(0.70, 0.45, 1.0, CFG) == pytest.approx(0.769, abs=5e-4)


def test_overlap_rho_scales_the_semantic_term():
    assert semantic_term(0.70, 0.45, 0.5, CFG) == pytest.approx(0.5 * 0.7 * math.log(3.0))
    assert semantic_term(0.50, 0.80, 0.25, CFG) == pytest.approx(-0.25 * 0.7 * math.log(5.0))


def test_confuser_dominated_detection_lowers_belief_by_1_127():
    assert semantic_term(0.50, 0.80, 1.0, CFG) == pytest.approx(-0.7 * math.log(5.0))
    assert semantic_term(0.50, 0.80, 1.0, CFG) == pytest.approx(-1.127, abs=5e-4)


def test_scores_within_delta_are_neutral():
    assert semantic_term(0.62, 0.55, 1.0, CFG) == 0.0
    assert semantic_term(0.55, 0.62, 1.0, CFG) == 0.0


def test_margin_delta_is_inclusive_on_both_sides():
    assert semantic_term(0.50, 0.40, 1.0, CFG) > 0.0
    assert semantic_term(0.40, 0.50, 1.0, CFG) < 0.0


def test_without_confuser_branch_a_confuser_dominated_detection_gives_zero():
    cfg = EvidenceConfig(use_confuser=False)
    assert semantic_term(0.50, 0.80, 1.0, cfg) == 0.0
    assert semantic_term(0.70, 0.45, 1.0, cfg) == pytest.approx(0.7 * math.log(3.0))


def test_miss_fully_in_view_subtracts_0_401():
    expected = -0.3 * math.log((1 - 0.2083) / 0.2083)
    assert miss_term(1.0, CFG) == pytest.approx(expected)
    assert miss_term(1.0, CFG) == pytest.approx(-0.401, abs=5e-4)
    assert miss_term(0.5, CFG) == pytest.approx(expected / 2)

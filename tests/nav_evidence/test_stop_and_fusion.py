"""Commitment, the stop rule (stop_hits of stop_window, stop_distance) and the other fusion modes."""

import numpy as np
import pytest

from aecnav_cli.nav.evidence import Evidence
from aecnav_cli.nav.params import EvidenceConfig

from .scene import CHAIR, det, frame, pose

NEAR = np.array([2.5, 0.0])  # 0.3 m from the box face at x = 2.8
FAR = np.array([1.0, 0.0])


@pytest.fixture
def view():
    return frame([CHAIR], pose(0.0, 0.0))


def _away():
    return frame([CHAIR], pose(0.0, 0.0, yaw_rad=np.pi))[0]  # the chair is behind the camera


def test_stop_needs_two_confident_frames_and_proximity(view):
    obs, ids = view
    ev = Evidence(EvidenceConfig())
    ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    assert ev.committed() is None and not ev.should_stop(NEAR)  # l = 0.769 < tau_stop
    ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    assert ev.committed() is not None
    assert not ev.should_stop(NEAR)  # only one of the last five frames above tau_stop
    ev.update([], _away(), True)
    assert ev.should_stop(NEAR)
    assert not ev.should_stop(FAR)


def test_stop_distance_is_top_down_to_the_nearest_point(view):
    obs, ids = view
    ev = Evidence(EvidenceConfig(stop_hits=1))
    for _ in range(2):
        ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    c = ev.committed()
    assert c.distance_xy(np.array([2.35, 0.0])) == pytest.approx(0.45, abs=0.01)
    assert ev.should_stop(np.array([2.35, 0.0]))
    assert not ev.should_stop(np.array([2.25, 0.0]))  # 0.55 m from the face


def test_confident_frames_older_than_the_window_do_not_count(view):
    obs, ids = view
    ev = Evidence(EvidenceConfig(stop_hits=2, stop_window=2))
    for _ in range(2):
        ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    # l = 1.538; one miss in view -> 1.137 (still confident), the second -> 0.736 (not)
    ev.update([], obs, True)
    assert ev.should_stop(NEAR)
    ev.update([], obs, True)
    assert ev.committed() is None and not ev.should_stop(NEAR)


def test_commitment_falls_back_to_exploring_when_the_belief_drops(view):
    obs, ids = view
    ev = Evidence(EvidenceConfig())
    for _ in range(2):
        ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    assert ev.committed() is not None
    ev.update([det(ids, 1, 0.50, 0.80, "sofa")], obs, True)
    assert ev.committed() is None


def test_commitment_sticks_to_the_first_confident_cluster():
    other = ((2.8, 1.75, 0.0), (3.3, 2.25, 0.9))
    obs, ids = frame([CHAIR, other], pose(0.0, 0.0, yaw_rad=0.3))
    ev = Evidence(EvidenceConfig(use_miss=False))
    for _ in range(2):
        ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    first = ev.committed()
    for _ in range(3):
        ev.update([det(ids, 2, 0.95, 0.0)], obs, True)
    assert ev.clusters[1].belief > first.belief > 1.0
    assert ev.committed() is first


def test_average_fusion_commits_on_the_mean_goal_score(view):
    obs, ids = view
    ev = Evidence(EvidenceConfig(fusion="average", average_threshold=0.5))
    ev.update([det(ids, 1, 0.70, 0.10)], obs, True)
    ev.update([det(ids, 1, 0.50, 0.10)], obs, True)
    c = ev.clusters[0]
    assert c.mean_goal_score == pytest.approx(0.6)
    assert c.belief == 0.0 and ev.committed() is c
    ev.update([], obs, True)  # no miss term in this mode
    assert c.mean_goal_score == pytest.approx(0.6) and ev.should_stop(NEAR)
    ev.update([det(ids, 1, 0.20, 0.60, "sofa")], obs, True)  # no confuser term either, just the mean
    assert c.mean_goal_score == pytest.approx(1.4 / 3)
    assert ev.committed() is None


def test_no_consolidation_commits_to_the_first_goal_instance_and_stops_by_distance(view):
    obs, ids = view
    ev = Evidence(EvidenceConfig(fusion="none"))
    ev.update([det(ids, 1, 0.50, 0.80, "sofa")], obs, True)  # confuser wins: not a goal instance
    assert ev.committed() is None
    ev.update([det(ids, 1, 0.45, 0.45)], obs, True)
    c = ev.committed()
    assert c is not None and ev.should_stop(NEAR) and not ev.should_stop(FAR)
    ev.update([det(ids, 1, 0.0, 0.99, "sofa")], obs, True)
    ev.update([], obs, True)
    assert ev.committed() is c and len(ev.clusters) == 1


def test_reset_forgets_clusters_and_commitment(view):
    obs, ids = view
    ev = Evidence(EvidenceConfig())
    for _ in range(2):
        ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    ev.reset()
    assert ev.clusters == [] and ev.committed() is None and not ev.should_stop(NEAR)

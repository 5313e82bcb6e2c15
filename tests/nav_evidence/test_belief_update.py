"""Clusters and beliefs from synthetic RGB-D frames: association, the three terms end to end, clamps."""

import math

import numpy as np
import pytest

from aecnav_cli.kinds import Detection
from aecnav_cli.nav.evidence import Evidence, backproject_mask, visible_fraction, voxel_downsample
from aecnav_cli.nav.params import EvidenceConfig

from .scene import CHAIR, det, frame, pose

GOAL = 0.7 * math.log(3.0)  # s_g = 0.70, s_conf = 0.45
CONF = -0.7 * math.log(5.0)  # s_g = 0.50, s_conf = 0.80
MISS = -0.3 * math.log((1 - 0.2083) / 0.2083)


@pytest.fixture
def chair_view():
    return frame([CHAIR], pose(0.0, 0.0))


def test_backprojection_puts_mask_points_on_the_box_face(chair_view):
    obs, ids = chair_view
    pts = backproject_mask(ids == 1, obs.depth_m, obs.camera, obs.pose_world_from_cam, stride=4)
    assert len(pts) > 100
    assert np.allclose(pts[:, 0], 2.8, atol=1e-4)  # the face nearest to the camera
    assert pts[:, 1].min() >= -0.25 - 1e-3 and pts[:, 1].max() <= 0.25 + 1e-3
    assert pts[:, 2].min() >= -1e-3 and pts[:, 2].max() <= 0.9 + 1e-3


def test_voxel_downsample_keeps_one_point_per_voxel():
    pts = np.array([[0.01, 0.01, 0.01], [0.02, 0.02, 0.02], [0.51, 0.0, 0.0]])
    out = voxel_downsample(pts, 0.05)
    assert len(out) == 2
    assert np.allclose(sorted(out[:, 0]), [0.015, 0.51])


def test_new_cluster_starts_at_zero_and_takes_the_goal_term_at_once(chair_view):
    obs, ids = chair_view
    ev = Evidence(EvidenceConfig())
    ev.update([det(ids, 1, 0.70, 0.45)], obs, gate_open=True)
    assert len(ev.clusters) == 1
    assert ev.clusters[0].belief == pytest.approx(GOAL)


def test_two_views_from_the_same_pose_reach_1_538(chair_view):
    obs, ids = chair_view
    ev = Evidence(EvidenceConfig())
    for _ in range(2):
        ev.update([det(ids, 1, 0.70, 0.45)], obs, gate_open=True)
    assert len(ev.clusters) == 1
    assert ev.clusters[0].belief == pytest.approx(2 * GOAL)
    assert ev.clusters[0].belief == pytest.approx(1.538, abs=1e-3)
    assert ev.committed() is ev.clusters[0]


def test_same_object_from_two_viewpoints_fuses_with_partial_overlap():
    ev = Evidence(EvidenceConfig())
    obs1, ids1 = frame([CHAIR], pose(0.0, 0.0))
    obs2, ids2 = frame([CHAIR], pose(0.5, 1.6, yaw_rad=-0.6))  # from the left, sees the side too
    ev.update([det(ids1, 1, 0.70, 0.45)], obs1, True)
    ev.update([det(ids2, 1, 0.70, 0.45)], obs2, True)
    assert len(ev.clusters) == 1
    assert GOAL < ev.clusters[0].belief < 2 * GOAL  # rho < 1: the second view shows a new face as well
    assert ev.clusters[0].n_obs == 2


def test_two_objects_two_metres_apart_stay_separate():
    other = ((2.8, 1.75, 0.0), (3.3, 2.25, 0.9))
    obs, ids = frame([CHAIR, other], pose(0.0, 0.0, yaw_rad=0.3))
    assert (ids == 1).any() and (ids == 2).any()
    ev = Evidence(EvidenceConfig())
    ev.update([det(ids, 1, 0.70, 0.45), det(ids, 2, 0.50, 0.80, "sofa")], obs, True)
    assert len(ev.clusters) == 2
    beliefs = sorted(c.belief for c in ev.clusters)
    assert beliefs == pytest.approx([CONF, GOAL])
    assert {c.best_label for c in ev.clusters} == {"goal", "sofa"}


def test_confuser_view_lowers_a_fused_cluster(chair_view):
    obs, ids = chair_view
    ev = Evidence(EvidenceConfig())
    ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    ev.update([det(ids, 1, 0.50, 0.80, "sofa")], obs, True)
    assert ev.clusters[0].belief == pytest.approx(GOAL + CONF)
    ev.update([det(ids, 1, 0.62, 0.55)], obs, True)
    assert ev.clusters[0].belief == pytest.approx(GOAL + CONF)


def test_detections_below_tau_det_are_discarded(chair_view):
    obs, ids = chair_view
    ev = Evidence(EvidenceConfig())
    ev.update([det(ids, 1, 0.35, 0.30)], obs, True)
    assert ev.clusters == [] and ev.n_dropped == 1
    ev.update([det(ids, 1, 0.30, 0.45)], obs, True)  # kept: the confuser score passes tau_det
    assert len(ev.clusters) == 1 and ev.clusters[0].belief == pytest.approx(-0.7 * math.log(13 / 11))  # s~ = 13/24


def test_belief_is_clamped_to_l_min_and_l_max(chair_view):
    obs, ids = chair_view
    ev = Evidence(EvidenceConfig())
    for _ in range(10):
        ev.update([det(ids, 1, 0.99, 0.0)], obs, True)
    assert ev.clusters[0].belief == 4.0
    for _ in range(10):
        ev.update([det(ids, 1, 0.0, 0.99, "sofa")], obs, True)
    assert ev.clusters[0].belief == -4.0


def test_undetected_positive_cluster_in_view_takes_the_miss_term(chair_view):
    obs, ids = chair_view
    ev = Evidence(EvidenceConfig())
    ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    ev.update([], obs, gate_open=True)
    assert ev.clusters[0].belief == pytest.approx(GOAL + MISS)
    ev.update([], obs, gate_open=False)  # a closed gate is a frame without detections
    assert ev.clusters[0].belief == pytest.approx(GOAL + 2 * MISS)
    assert ev.clusters[0].n_miss == 2


def test_miss_term_skips_clusters_without_positive_belief(chair_view):
    obs, ids = chair_view
    ev = Evidence(EvidenceConfig())
    ev.update([det(ids, 1, 0.50, 0.80, "sofa")], obs, True)
    ev.update([], obs, True)
    assert ev.clusters[0].belief == pytest.approx(CONF)


def test_cluster_out_of_view_keeps_its_belief(chair_view):
    obs, ids = chair_view
    ev = Evidence(EvidenceConfig())
    ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    away, _ = frame([CHAIR], pose(0.0, 0.0, yaw_rad=math.pi))
    assert visible_fraction(ev.clusters[0].points_w, away, 0.2) == 0.0
    ev.update([], away, True)
    assert ev.clusters[0].belief == pytest.approx(GOAL)


def test_occluded_cluster_is_not_visible_and_keeps_its_belief(chair_view):
    obs, ids = chair_view
    ev = Evidence(EvidenceConfig())
    ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    wall = ((1.5, -1.0, 0.0), (1.6, 1.0, 2.0))
    blocked, _ = frame([CHAIR, wall], pose(0.0, 0.0))
    assert visible_fraction(ev.clusters[0].points_w, blocked, 0.2) == 0.0
    ev.update([], blocked, True)
    assert ev.clusters[0].belief == pytest.approx(GOAL)


def test_half_occluded_cluster_takes_about_half_the_miss_term(chair_view):
    obs, ids = chair_view
    ev = Evidence(EvidenceConfig())
    ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    half_wall = ((1.5, 0.0, 0.0), (1.6, 1.0, 2.0))  # hides the box's y > 0 half
    blocked, _ = frame([CHAIR, half_wall], pose(0.0, 0.0))
    v = visible_fraction(ev.clusters[0].points_w, blocked, 0.2)
    assert 0.35 < v < 0.65
    ev.update([], blocked, True)
    assert ev.clusters[0].belief == pytest.approx(GOAL + v * MISS)


def test_without_miss_term_unmatched_clusters_keep_their_belief(chair_view):
    obs, ids = chair_view
    ev = Evidence(EvidenceConfig(use_miss=False))
    ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    ev.update([], obs, True)
    assert ev.clusters[0].belief == pytest.approx(GOAL)


def test_cluster_points_are_capped():
    ev = Evidence(EvidenceConfig(max_points_per_cluster=50, mask_stride=1))
    for x, y, yaw in ((0.0, 0.0, 0.0), (0.5, 1.6, -0.6), (0.5, -1.6, 0.6)):
        obs, ids = frame([CHAIR], pose(x, y, yaw))
        ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
        assert len(ev.instance_points(det(ids, 1, 0.70, 0.45), obs)) <= 50
    assert len(ev.clusters) == 1 and len(ev.clusters[0].points_w) == 50


def test_a_chair_next_to_a_sofa_stays_a_cluster_of_its_own():
    sofa = ((2.8, 0.45, 0.0), (3.7, 2.45, 0.8))  # 0.2 m gap to the chair, its centre 1.5 m away
    obs, ids = frame([CHAIR, sofa], pose(0.0, 0.0, yaw_rad=0.25))
    ev = Evidence(EvidenceConfig())
    ev.update([det(ids, 2, 0.50, 0.80, "sofa")], obs, True)
    ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    assert len(ev.clusters) == 2
    assert ev.clusters[1].belief == pytest.approx(GOAL)


def test_a_partial_view_of_a_large_object_joins_its_cluster():
    bed = ((2.5, -1.0, 0.0), (4.5, 1.0, 0.6))
    near_half = frame([bed], pose(0.0, 0.0, yaw_rad=0.0))
    left_part = frame([bed], pose(1.0, 2.5, yaw_rad=-0.9))
    ev = Evidence(EvidenceConfig(use_miss=False))
    for obs, ids in (near_half, left_part):
        ev.update([det(ids, 1, 0.70, 0.45)], obs, True)
    assert len(ev.clusters) == 1 and ev.clusters[0].n_obs == 2


def test_mask_bleeding_onto_the_wall_behind_is_removed_as_outliers():
    wall = ((4.5, -3.0, -2.0), (4.6, 3.0, 3.0))
    obs, ids = frame([CHAIR, wall], pose(0.0, 0.0))
    chair = ids == 1
    bleed = np.zeros_like(chair)
    rows, cols = np.nonzero(chair)
    bleed[rows.min() : rows.max() + 1, cols.max() + 1 : cols.max() + 6] = True  # 5 px of wall beside it
    assert np.allclose(obs.depth_m[bleed], 4.5)
    ev = Evidence(EvidenceConfig())
    pts = ev.instance_points(Detection(chair | bleed, 0.7, 0.45), obs)
    assert pts[:, 0].max() < 3.0  # no wall points (x = 4.5) survive


def test_thin_masks_fall_back_to_full_resolution():
    obs, ids = frame([CHAIR], pose(0.0, 0.0))
    thin = np.zeros_like(ids, dtype=bool)
    rows, cols = np.nonzero(ids == 1)
    thin[rows.min() : rows.max() + 1, cols.min() + 1] = True  # one pixel column, off the stride grid
    pts = backproject_mask(thin, obs.depth_m, obs.camera, obs.pose_world_from_cam, stride=4)
    assert len(pts) == thin.sum()


def test_a_ragged_mask_edge_on_the_object_in_front_adds_no_points():
    table = ((2.0, -0.6, 0.0), (2.4, 0.6, 0.45))  # low, in front of the chair
    obs, ids = frame([CHAIR, table], pose(0.0, 0.0))
    chair = ids == 1
    rows, cols = np.nonzero(chair)
    edge = np.zeros_like(chair)
    bottom = rows.max()
    edge[bottom + 1, cols.min() : cols.max() + 1] = True  # one row of table pixels under the chair's mask
    assert (ids[edge] == 2).all()
    for erode, expect_table_points in ((0, True), (1, False)):
        ev = Evidence(EvidenceConfig(mask_erode_px=erode, mask_stride=1, outlier_std=0.0))
        pts = ev.instance_points(Detection(chair | edge, 0.7, 0.45), obs)
        assert ((pts[:, 0] < 2.7).any()) == expect_table_points

"""The verdict rules of the failure report on hand-made result lines (each kind, the near-goal check)."""

from __future__ import annotations

import pytest

from aecnav_cli.bench.failures import explain


def _cluster(cid=3, category="toilet", share=1.0, goal_share=1.0, on_goal=True, peak=2.0, final=1.9):
    return {"id": cid, "instance": 7, "category": category, "share": share, "goal_share": goal_share, "on_goal": on_goal,
            "label": "toilet", "belief_final": final, "belief_max": peak, "belief_max_step": 90, "first_step": 80,
            "committed_steps": [85, 120], "belief_history": [[80, 0.5], [90, peak], [120, final]],
            "evidence": {"n_obs": 12, "n_goal": 9, "n_confuser": 2, "n_miss": 4}}


def _record(cause, dtg, committed=None, goal_clusters=(), final_run=0, in_view_near=0, goal_px=0, stopped=True, frames=30):
    return {
        "episode_id": "e1", "scene_id": "h0", "object_category": "toilet", "success": False, "failure_cause": cause,
        "distance_to_goal": dtg, "steps": 500, "stopped_near_category": "sink", "last_reason": "explore", "error": None,
        "diagnostics": {
            "version": 1, "truth": True, "goal_instances": [7], "distance_kind": "geodesic",
            "distance_m": {"stride": 10, "steps": [0, 499], "values": [5.0, dtg]},
            "goal_in_view": {"window": 10, "frames": [], "frames_total": frames, "first_step": 80 if frames else None, "max_px": 900},
            "near_goal": {"radius_m": 0.25, "steps": final_run, "first_step": None, "final_run_steps": final_run,
                          "final_run_goal_in_view": in_view_near, "final_run_min_m": dtg if final_run else None},
            "clusters_total": 4, "commitments": [], "committed": committed, "committed_at_end": committed and committed["id"],
            "goal_clusters": list(goal_clusters), "goal_clusters_total": len(goal_clusters),
            "final": {"step": 499, "stopped": stopped, "xy": [0, 0], "yaw_deg": 0.0, "view_point_m": dtg, "goal_centre_m": 0.6,
                      "goal_bearing_deg": 10.0, "facing_goal": True, "goal_px": goal_px, "nearest_in_view": []},
        },
    }


def test_a_stop_for_the_goal_itself_near_a_view_point_is_a_scoring_matter_not_a_method_failure():
    f = explain(_record("stopped_at_distractor", 0.13, committed=_cluster(), goal_clusters=[_cluster()]))
    assert f["kind"] == "stop_at_goal_off_view_point" and f["near_goal"]
    assert f["near_goal_right"] is False and "scoring matter" in f["near_goal_why"] and "0.10 m" in f["near_goal_why"]


def test_a_stop_at_a_look_alike_beside_the_goal_is_a_right_failure():
    c = _cluster(category="sink", goal_share=0.0, on_goal=False)
    f = explain(_record("stopped_at_distractor", 0.16, committed=c))
    assert f["kind"] == "stop_at_lookalike_beside_goal" and f["near_goal_right"] is True
    assert "sink" in f["verdict"] and "the goal had no cluster" in f["verdict"]
    far = explain(_record("stopped_at_distractor", 3.0, committed=c))
    assert far["kind"] == "stop_at_lookalike" and not far["near_goal"] and "near_goal_why" not in far


@pytest.mark.parametrize("goal_px, right", [(0, True), (400, None)])
def test_a_cluster_merging_the_goal_and_a_look_alike_is_named_as_such(goal_px, right):
    c = _cluster(category="sink", share=0.66, goal_share=0.34, on_goal=False)
    f = explain(_record("stopped_at_distractor", 0.22, committed=c, goal_clusters=[c], goal_px=goal_px))
    assert f["kind"] == "stop_at_merged_cluster" and "merged the goal with a sink" in f["verdict"]
    assert f["near_goal_right"] is right


def test_stuck_at_the_goal_reads_like_the_issue_asks():
    c = _cluster(peak=1.6, final=0.3)
    f = explain(_record("stuck", 0.05, committed=c, final_run=440, in_view_near=0, stopped=False))
    assert f["kind"] == "stuck_at_goal"
    assert f["verdict"] == ("stuck at the goal: 0.05 m from a view point for 440 steps, goal in view in 0 of them, "
                            "committed cluster 3 (toilet, the goal) belief fell from 1.60 (step 90) to 0.30")
    assert f["near_goal_right"] is True and "never called STOP" in f["near_goal_why"]


def test_stuck_away_from_the_goal_and_explored_out():
    f = explain(_record("stuck", 2.5, stopped=False))
    assert f["kind"] == "stuck_away" and not f["near_goal"]
    seen = explain(_record("no_frontiers", 4.0, frames=12))
    unseen = explain(_record("no_frontiers", 4.0, frames=0))
    assert (seen["kind"], unseen["kind"]) == ("explored_goal_seen", "explored_goal_unseen")
    assert "goal in view in 12 frames, first at step 80" in seen["verdict"]


def test_errors_keep_their_message():
    f = explain({"episode_id": "e", "failure_cause": "timeout", "error": "past 60 s", "success": False})
    assert f["kind"] == "error" and f["verdict"] == "timeout: past 60 s" and not f["near_goal"]


def test_stuck_at_the_goal_names_the_test_of_the_stop_rule_that_failed():
    rec = _record("stuck", 0.07, committed=_cluster(peak=4.0, final=4.0), final_run=363, in_view_near=362, stopped=False)
    far = {"committed": 363, "near_and_confident": 0, "confident_but_far": 363, "near_not_confident": 0, "min_cluster_m": 0.78}
    rec["diagnostics"]["stop_rule"] = {"stop_distance_m": 0.5, "stop_hits": 2, "episode": far, "final_run": far, "final_cluster_m": 0.8}
    f = explain(rec)
    assert f["verdict"].endswith("; confident in 363 of 363 committed steps but never within 0.5 m of the cluster (nearest 0.78 m)")
    assert "confident but farther than 0.5 m from the cluster in 363" in f["evidence"][0]
    assert "confident but farther than 0.5 m" in f["near_goal_why"]
    unsure = {**far, "confident_but_far": 0, "near_not_confident": 300, "min_cluster_m": 0.3}
    rec["diagnostics"]["stop_rule"].update(final_run=unsure, episode=unsure)
    assert "but not confident enough in 300 of 363" in explain(rec)["verdict"]
    rec["diagnostics"]["stop_rule"].update(final_run=far, episode=far, reach_stop_m=0.9)  # the path's-end test on
    assert "never within 0.5 m (0.9 m at the path's end) of the cluster" in explain(rec)["verdict"]


def test_a_stop_for_the_goal_made_by_a_look_alike_part_of_its_cluster_is_the_methods_failure():
    c = _cluster(category="sofa", share=0.86, goal_share=0.86)
    rec = _record("stopped_at_distractor", 0.21, committed=c, goal_clusters=[c])
    rec["diagnostics"]["final"].update(
        cluster_point={"xy": [1, 0], "agent_m": 0.45, "instance": 2, "category": "table", "on_goal": False, "instance_m": 0.03},
        nearest_in_view=[{"instance": 2, "category": "table", "distance_m": 0.76}, {"instance": 7, "category": "sofa", "distance_m": 1.28}],
        goal_seen_m=1.28)
    f = explain(rec)
    assert f["kind"] == "stop_at_goal_by_other_part" and "lies on the table" in f["verdict"] and "sofa pixel 1.28 m" in f["verdict"]
    assert f["near_goal_right"] is True and "the method's" in f["near_goal_why"]
    rec["diagnostics"]["final"]["cluster_point"].update(on_goal=True, category="sofa", instance=7)
    assert explain(rec)["kind"] == "stop_at_goal_off_view_point"  # the nearest point on the goal: a view-point matter
    # a nearest point 0.45 m away on the floor, on nothing in view, while the sofa's nearest pixel is 1.28 m away
    rec["diagnostics"]["final"]["cluster_point"].update(on_goal=False, category="table", instance=2, instance_m=0.49, z_m=0.01)
    f = explain(rec)
    assert f["kind"] == "stop_at_goal_by_stray_point" and "0.45 m away on the floor, lies on no object in view" in f["verdict"]
    assert f["near_goal_right"] is True
    rec["diagnostics"]["final"]["goal_seen_m"] = 0.5  # the goal itself as near as the point: not a stray stop
    assert explain(rec)["kind"] == "stop_at_goal_off_view_point"

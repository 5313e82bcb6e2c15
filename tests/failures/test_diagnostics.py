"""The per-episode diagnostics every result carries, on small real episodes with forced outcomes."""

from __future__ import annotations

import json

from aecnav_cli.episode.diagnostics import MAX_BELIEF_POINTS, NEAR_GOAL_M, SERIES_STRIDE_STEPS, _subsample
from aecnav_cli.episode.runner import CLOCK_FIELDS


def test_stuck_episode_shows_the_agent_standing_at_the_goal_it_committed_to(forced_results):
    rec = forced_results["stuck"]
    assert rec["error"] is None and not rec["success"] and rec["failure_cause"] == "stuck"
    d = rec["diagnostics"]
    near = d["near_goal"]
    assert rec["distance_to_goal"] <= NEAR_GOAL_M
    assert near["final_run_steps"] == rec["steps"]  # it started on a view point and never left its 0.25 m
    assert 0 < near["final_run_goal_in_view"] <= near["final_run_steps"]
    c = d["committed"]
    assert c is not None and c["on_goal"] and c["category"] == rec["object_category"]
    assert c["instance"] in d["goal_instances"]
    assert c["evidence"]["n_obs"] >= c["evidence"]["n_goal"] > 0
    assert d["goal_clusters"] and d["goal_clusters"][0]["on_goal"]
    steps = [s for s, _ in c["belief_history"]]
    assert steps == sorted(steps) and len(steps) <= MAX_BELIEF_POINTS
    assert c["belief_max"] == max(b for _, b in c["belief_history"])
    # the forced cause: a stop distance of 0.01 m is never met, whatever the belief
    rule = d["stop_rule"]
    assert rule["stop_distance_m"] == 0.01 and rule["reach_stop_m"] == 0.0 and rule["final_run"]["near_and_confident"] == 0
    assert rule["final_run"]["confident_but_far"] > 0 and rule["final_run"]["min_cluster_m"] > 0.01


def test_distance_series_is_subsampled_and_ends_at_the_results_distance(forced_results):
    rec = forced_results["stuck"]
    series = rec["diagnostics"]["distance_m"]
    n = rec["steps"]
    assert series["steps"] == sorted(set(range(0, n, SERIES_STRIDE_STEPS)) | {n - 1})
    assert len(series["values"]) == len(series["steps"])
    # the last step's distance is measured before the final act: the agent stood still, so it matches the result
    assert abs(series["values"][-1] - rec["distance_to_goal"]) <= 0.01
    windows = rec["diagnostics"]["goal_in_view"]["frames"]
    assert len(windows) == -(-n // SERIES_STRIDE_STEPS) and sum(windows) == rec["diagnostics"]["goal_in_view"]["frames_total"]


def test_distractor_stop_names_the_wrong_object_and_where_the_agent_stood(forced_results):
    rec = forced_results["distractor"]
    assert rec["failure_cause"] == "stopped_at_distractor" and rec["distance_to_goal"] > 1.0
    d = rec["diagnostics"]
    c = d["committed"]
    assert c["on_goal"] is False and c["category"] not in (None, rec["object_category"])
    assert c["goal_share"] == 0.0
    assert d["committed_at_end"] == c["id"]
    fin = d["final"]
    assert fin["stopped"] and fin["step"] == rec["steps"] - 1
    assert fin["view_point_m"] <= rec["distance_to_goal"] + 1e-3  # straight-line <= geodesic
    assert fin["nearest_in_view"] and all(x["distance_m"] >= 0 for x in fin["nearest_in_view"])
    dists = [x["distance_m"] for x in fin["nearest_in_view"]]
    assert dists == sorted(dists)


def test_diagnostics_are_deterministic_and_compact(forced_results):
    a, b = forced_results["distractor"], forced_results["distractor_again"]
    assert a["diagnostics"] == b["diagnostics"]  # no clock reading in them; the recording changes nothing
    assert "diagnostics" not in CLOCK_FIELDS
    for key in ("stuck", "distractor"):
        assert len(json.dumps(forced_results[key]["diagnostics"])) < 6000


def test_belief_history_subsampling_keeps_the_first_the_peak_and_the_last():
    hist = [(i, float(i % 97 == 0) * 3.0 + i * 1e-3) for i in range(500)]
    peak = max(range(len(hist)), key=lambda i: hist[i][1])
    out = _subsample(hist, peak)
    assert len(out) <= MAX_BELIEF_POINTS
    assert out[0][0] == 0 and out[-1][0] == 499 and [peak, round(hist[peak][1], 3)] in out

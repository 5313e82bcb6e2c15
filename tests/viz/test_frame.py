"""The frame draws known things where they are: map cells, the trajectory's start, masks, the gate."""

from __future__ import annotations

import numpy as np
import pytest

from aecnav_cli.viz import palette as P
from aecnav_cli.viz.frame import caption_lines, frame_size, legend_height, render_frame, render_left
from aecnav_cli.viz.legend import plan_north_rad, value_bar_colours
from aecnav_cli.viz.recorder import MAP_MARGIN_CELLS, EpisodeRecorder

from . import viz_fakes as F


@pytest.fixture
def recorded(tmp_path):
    rec = EpisodeRecorder(tmp_path, "ep", video=False)
    F.record_episode(rec, n_steps=3)
    rec.close()
    return rec.last_record, rec.header


def _expected_px(rc, header):
    """By hand: the crop is the bounds plus the margin, scaled to the square panel, north up."""
    r0, r1 = F.BOUNDS[0] - MAP_MARGIN_CELLS, F.BOUNDS[1] + MAP_MARGIN_CELLS
    c0, c1 = F.BOUNDS[2] - MAP_MARGIN_CELLS, F.BOUNDS[3] + MAP_MARGIN_CELLS
    side = header["render"]["panel_h"]
    s = side / max(r1 - r0, c1 - c0)
    u = header["render"]["left_w"] + (rc[1] - c0 + 0.5) * s
    v = (r1 - rc[0] - 0.5) * s
    return int(v), int(u)


def test_frame_has_the_layout_size(recorded):
    record, header = recorded
    frame = render_frame(record, header)
    assert frame.shape == (*frame_size(header), 3) and frame.dtype == np.uint8
    # 160 x 120 camera at a 384-px panel: 512 px of RGB, a 384-px square map, a 64-px caption, a 64-px legend.
    assert frame.shape == (512, 896, 3)


def test_goal_cluster_drawn_in_goal_colour_at_its_map_cell(recorded):
    record, header = recorded
    frame = render_frame(record, header)
    v, u = _expected_px(F.GOAL_CELL, header)
    assert tuple(frame[v, u]) == P.STATUS["goal"]
    v, u = _expected_px(F.REJECTED_CELL, header)
    assert tuple(frame[v, u]) == P.STATUS["rejected"]


def test_cluster_colour_follows_its_belief(recorded):
    record, header = recorded
    record = dict(record, clusters=[dict(c, belief=0.3, committed=False) for c in record["clusters"]])
    frame = render_frame(record, header)
    v, u = _expected_px(F.GOAL_CELL, header)
    assert tuple(frame[v, u]) == P.STATUS["undecided"]


def test_trajectory_start_marker_at_the_start_cell(recorded):
    record, header = recorded
    frame = render_frame(record, header)
    v, u = _expected_px((50, 50), header)  # START_XY = (0, 0) lies in cell (50, 50)
    assert tuple(frame[v, u]) == P.START
    assert len(record["trajectory_xy"]) == 3


def test_obstacle_and_unknown_cells(recorded):
    record, header = recorded
    frame = render_frame(record, header)
    v, u = _expected_px(F.OBSTACLE_CELL, header)
    assert tuple(frame[v, u]) == P.OBSTACLE
    v, u = _expected_px((25, 25), header)  # inside the margin, never explored
    assert tuple(frame[v, u]) == P.UNKNOWN


def test_detection_masks_blend_the_colour_of_the_cluster_they_joined(recorded):
    record, header = recorded
    plain = render_left(dict(record, masks=None, detections=[]), header)
    drawn = render_left(record, header)
    H, W = header["render"]["panel_h"], header["render"]["left_w"]
    # mask 0 covers rows 40..79, cols 20..59 of the 120 x 160 camera: its centre, scaled to the panel
    v, u = int(60 * H / 120), int(40 * W / 160)
    want = (0.55 * plain[v, u] + 0.45 * np.asarray(P.STATUS["goal"], np.float32)).astype(np.uint8)
    assert np.array_equal(drawn[v, u], want)
    v, u = int(50 * H / 120), int(120 * W / 160)  # mask 1 joined the rejected cluster
    want = (0.55 * plain[v, u] + 0.45 * np.asarray(P.STATUS["rejected"], np.float32)).astype(np.uint8)
    assert np.array_equal(drawn[v, u], want)


def test_gate_badge_shows_a_closed_gate(recorded):
    record, header = recorded
    closed = render_left(dict(record, gate=dict(record["gate"], open=False, patch_score=0.05)), header)
    opened = render_left(record, header)
    assert tuple(closed[6, 6]) == P.GATE_CLOSED
    assert tuple(opened[6, 6]) == P.GATE_OPEN


def test_render_is_pure(recorded):
    record, header = recorded
    assert np.array_equal(render_frame(record, header), render_frame(record, header))


def test_legend_strip_shows_every_colour_the_panels_use(recorded):
    record, header = recorded
    frame = render_frame(record, header)
    legend = frame[-legend_height(header):]
    colours = {tuple(c) for c in legend.reshape(-1, 3)}
    for name in ("GOAL_TRUTH", "TRAJECTORY", "START", "PLAN_PATH", "CHOSEN", "UTILITY_LOW", "UTILITY_HIGH"):
        assert getattr(P, name) in colours, name
    for status in ("goal", "undecided", "rejected", "unassigned"):
        assert P.STATUS[status] in colours, status


def test_value_colour_bar_matches_the_map_cells():
    """The legend's value bar is the colour an explored cell of each value level gets on the map."""
    from aecnav_cli.viz.topdown import _base_layer

    q = np.array([[0, 128, 255]], np.uint8)
    cells = _base_layer({"map_obstacles": np.zeros((1, 3), bool), "map_explored": np.ones((1, 3), bool),
                         "map_valued": np.ones((1, 3), bool), "map_value": q})
    bar = value_bar_colours()
    assert np.array_equal(cells[0], bar[[0, 128, 255]])
    assert not np.array_equal(bar[0], bar[255])


def test_plan_north_follows_the_start_heading():
    """A start facing the house's +y (yaw 90 deg) puts the plan's up along the episode's +x (0 rad)."""
    from aecnav_cli.datasets.frames import planar_pose

    for yaw_deg, north_deg in ((90.0, 0.0), (0.0, 90.0), (180.0, -90.0)):
        T = np.linalg.inv(planar_pose(1.0, 2.0, 0.0, np.radians(yaw_deg)))
        got = np.degrees(plan_north_rad({"episode_from_house": T}))
        assert abs((got - north_deg + 180.0) % 360.0 - 180.0) < 1e-6, (yaw_deg, got)
    assert plan_north_rad({}) is None


def test_cluster_labels_say_what_the_belief_means(recorded):
    record, header = recorded
    lines = caption_lines(record, header)
    assert "belief +2.00 log-odds (goal)" in lines[2] and "COMMITTED" in lines[2]
    rejected = dict(record, clusters=[dict(c, belief=-3.0, committed=False) for c in record["clusters"]])
    assert "(not goal)" in caption_lines(rejected, header)[2]

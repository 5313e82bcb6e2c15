"""Issue 14's selection settings: the S readout and normalisation, and a switch per rule not in the paper."""

from __future__ import annotations

import math

import numpy as np
import pydantic
import pytest

from aecnav_cli.nav.explore import floored, minmax
from aecnav_cli.nav.params import ExploreConfig

from .grids import hand_maps
from .test_explore import agent_xy, by_side, corridor_maps, explorer, walled_square


def test_median_readout_ignores_unseen_cells_and_a_noise_spike_that_max_picks():
    maps = corridor_maps()
    maps.value[95:106, 140:150] = 0.2
    maps.confidence[95:106, 140:150] = 1.0
    maps.value[100, 148] = 0.9  # one noisy cell near the east frontier
    xy = agent_xy(maps, (100, 70))
    by = {}
    for readout in ("median", "max"):
        ex = explorer(semantic_readout=readout)
        ex.best_frontier(maps, xy, 0.0)
        by[readout] = by_side(ex.frontiers, col=100)
    assert by["max"]["east"].semantic == pytest.approx(0.9)
    assert by["median"]["east"].semantic == pytest.approx(0.2)
    # the west end was never seen: nothing to take a median of
    assert by["median"]["west"].semantic == 0.0


def test_floored_normalisation_keeps_a_weak_spread_weak_and_equals_minmax_on_a_wide_one():
    s = np.array([0.30, 0.31, 0.305])
    assert floored(s, 0.5) == pytest.approx([0.0, 0.02, 0.01])
    assert minmax(s) == pytest.approx([0.0, 1.0, 0.5])
    wide = np.array([0.1, 0.6, 0.35])
    assert floored(wide, 0.3) == pytest.approx(minmax(wide))
    assert floored(np.array([0.4, 0.4]), 0.0).tolist() == [0.0, 0.0]


def test_the_explorer_floors_s_at_the_value_maps_spread_over_seen_cells():
    maps = corridor_maps()
    maps.confidence[95:106, 50:150] = 1.0
    maps.value[95:106, 50:150] = 0.30
    maps.value[95:106, 140:150] = 0.31  # the east end is a hair better
    maps.value[100, 100] = 0.80  # elsewhere the map holds a real contrast of 0.5
    xy = agent_xy(maps, (100, 70))
    ex = explorer(semantic_norm="floored")
    ex.best_frontier(maps, xy, 0.0)
    assert ex.value_spread == pytest.approx(0.5)
    assert by_side(ex.frontiers, col=100)["east"].terms["S"] == pytest.approx(0.02, abs=1e-6)
    ex = explorer(semantic_norm="minmax")
    ex.best_frontier(maps, xy, 0.0)
    assert by_side(ex.frontiers, col=100)["east"].terms["S"] == pytest.approx(1.0)


def test_hysteresis_off_switches_on_the_first_call():
    maps = corridor_maps(end=151)
    maps.confidence[:] = 1.0
    xy = agent_xy(maps, (100, 100))
    maps.value[95:106, 50:60], maps.value[95:106, 141:151] = 0.5, 0.4
    kw = dict(lambda_info=0.0, lambda_dist=0.0, semantic_readout="max", semantic_norm="minmax")
    for off, expect in ((True, "east"), (False, "west")):
        ex = explorer(switch_margin=0.0 if off else 0.1, switch_calls=1 if off else 3, **kw)
        maps.value[95:106, 141:151] = 0.4
        assert by_side([ex.best_frontier(maps, xy, 0.0)], col=100).keys() == {"west"}
        maps.value[95:106, 141:151] = 0.6
        assert by_side([ex.best_frontier(maps, xy, 0.0)], col=100).keys() == {expect}


def test_patience_off_never_gives_a_target_up():
    maps = corridor_maps()
    ex = explorer(lambda_info=0.0, use_semantic=False, patience_calls=0)
    xy = agent_xy(maps, (100, 70))
    picks = [ex.best_frontier(maps, xy, 0.0).target_cell[1] < 100 for _ in range(40)]
    assert all(picks) and not ex.blacklist


def test_standing_on_it_blacklist_off_keeps_the_target():
    maps = corridor_maps()
    for on in (True, False):
        ex = explorer(lambda_info=0.0, use_semantic=False, blacklist_reached=on)
        near = ex.best_frontier(maps, agent_xy(maps, (100, 70)), 0.0)
        again = ex.best_frontier(maps, maps.cell_to_world(near.target_cell), 0.0)
        assert (again.target_cell[1] > 100) == on


def test_zero_gain_frontiers_are_candidates_when_the_drop_is_off():
    maps = corridor_maps()
    xy = agent_xy(maps, (100, 70))
    blind = dict(ray_range=0.01)  # rays too short to reach any cell: G = 0 everywhere
    assert explorer(**blind).best_frontier(maps, xy, 0.0) is None
    f = explorer(drop_zero_gain=False, **blind).best_frontier(maps, xy, 0.0)
    assert f is not None and f.info_gain == 0


def test_small_pockets_make_frontiers_when_the_pocket_filter_is_off():
    explored, obstacles = walled_square({"west": (96, 104)})  # a door to the unknown outside
    explored[99:102, 103:106] = False  # and a 3 x 3 unknown pocket (a chair's inside) mid-room
    maps = hand_maps(explored, obstacles)
    xy = agent_xy(maps, (95, 95))
    counts = {}
    for area in (1.0, 0.0):
        ex = explorer(min_pocket_area=area, min_frontier_cells=5, drop_zero_gain=False)
        ex.best_frontier(maps, xy, 0.0)
        counts[area] = len(ex.frontiers)
    assert counts[0.0] == counts[1.0] + 1


def _pocket_maps():
    """benchmarks/_scaling.py's fully explored 30 x 30 m map with 169 unknown pockets, one frontier each."""
    from .test_scaling_bench import _load

    return _load("_scaling").pocket_maps()


def test_a_candidate_cap_scores_the_nearest_frontiers_and_keeps_the_pursued_one():
    from aecnav_cli.nav.explore import Explorer

    maps, agent = _pocket_maps()
    full = Explorer(ExploreConfig(drop_zero_gain=False, max_candidates=0), maps.cfg)
    full.best_frontier(maps, agent, 0.0)
    capped = Explorer(ExploreConfig(drop_zero_gain=False, max_candidates=10), maps.cfg)
    capped.best_frontier(maps, agent, 0.0)
    assert len(full.frontiers) == 169 and len(capped.frontiers) == 10
    # the ten nearest by path (as a multiset of path lengths: pockets at equal distances may swap)
    assert sorted(f.cost_m for f in capped.frontiers) == sorted(f.cost_m for f in full.frontiers)[:10]
    far = max(full.frontiers, key=lambda f: f.cost_m)
    capped.current = far  # pursuing a frontier far outside the ten: it stays scored, and stays chosen
    chosen = capped.best_frontier(maps, agent, 0.0)
    assert len(capped.frontiers) == 11 and np.array_equal(chosen.target_cell, far.target_cell)
    assert ExploreConfig().max_candidates == 12 and len(full.frontiers) > 12  # so the default caps this map


@pytest.mark.parametrize("field, bad", [
    ("lambda_info", -1.0), ("lambda_dist", math.nan), ("ray_range", 0.0), ("ray_step_deg", math.inf),
    ("switch_calls", 0), ("patience_calls", -1), ("semantic_readout", "mean"), ("semantic_norm", "zscore"),
    ("min_pocket_area", -0.5), ("segment_radius", 0.0), ("max_candidates", -1),
])
def test_explore_settings_reject_values_outside_their_range(field, bad):
    with pytest.raises(pydantic.ValidationError):
        ExploreConfig(**{field: bad})


def test_every_explore_setting_has_a_description():
    for name, f in ExploreConfig.model_fields.items():
        assert f.description and len(f.description) > 20, name

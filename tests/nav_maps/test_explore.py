"""Explorer: frontier segments, shortest paths, information gain, cost, semantic term, Eq. 8, hysteresis."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.sparse import lil_matrix
from scipy.sparse.csgraph import dijkstra

from aecnav_cli.nav import _frontier_kernels as FK
from aecnav_cli.nav import _grid_kernels as K
from aecnav_cli.nav import explore as X
from aecnav_cli.nav.explore import Explorer, minmax
from aecnav_cli.nav.params import ExploreConfig, MapConfig

from .grids import hand_maps

N = 200


def walled_square(gaps: dict) -> tuple[np.ndarray, np.ndarray]:
    """An explored 21 x 21 square (rows/cols 90..110) walled at 89 and 111, with unknown gaps.

    gaps: side -> (first, last) cell along that wall left open (unknown).
    """
    explored = np.zeros((N, N), bool)
    obstacles = np.zeros((N, N), bool)
    explored[90:111, 90:111] = True
    obstacles[89, 89:112] = obstacles[111, 89:112] = True
    obstacles[89:112, 89] = obstacles[89:112, 111] = True
    for side, (a, b) in gaps.items():
        if side == "west":
            obstacles[a : b + 1, 89] = False
        elif side == "east":
            obstacles[a : b + 1, 111] = False
        elif side == "north":
            obstacles[111, a : b + 1] = False
    return explored, obstacles


def explorer(**kw) -> Explorer:
    return Explorer(ExploreConfig(**kw), MapConfig(size_cells=N))


def agent_xy(maps, rc=(100, 100)) -> np.ndarray:
    return maps.cell_to_world(np.array(rc))


def by_side(frontiers, col=None, row=None):
    if col is not None:
        return {("west" if f.target_cell[1] < col else "east"): f for f in frontiers}
    return {("south" if f.target_cell[0] < row else "north"): f for f in frontiers}



def corridor_maps(end: int = 150):
    """A walled strip of explored cells, rows 95-105, cols 50 to end - 1, open (unknown) at both ends
    (end=151: symmetric about col 100)."""
    explored = np.zeros((N, N), bool)
    explored[95:106, 50:end] = True
    obstacles = np.zeros((N, N), bool)
    obstacles[94, 49:end + 1] = obstacles[106, 49:end + 1] = True
    return hand_maps(explored, obstacles)

def test_minmax_normalises_to_unit_range_and_a_constant_term_to_zero():
    assert minmax([2.0, 4.0, 3.0]).tolist() == [0.0, 1.0, 0.5]
    assert minmax([7.0, 7.0, 7.0]).tolist() == [0.0, 0.0, 0.0]
    assert minmax([5.0]).tolist() == [0.0]


def test_frontier_segments_are_grouped_and_tiny_ones_dropped():
    explored, obstacles = walled_square({"west": (96, 104), "east": (99, 101)})  # 9 and 3 cells
    maps = hand_maps(explored, obstacles)
    ex = explorer(min_frontier_cells=5)
    ex.best_frontier(maps, agent_xy(maps), 0.0)
    assert len(ex.frontiers) == 1
    f = ex.frontiers[0]
    assert len(f.cells) == 9 and set(f.cells[:, 1]) == {90} and f.target_cell[1] == 90
    ex = explorer(min_frontier_cells=2)
    ex.best_frontier(maps, agent_xy(maps), 0.0)
    assert sorted(len(f.cells) for f in ex.frontiers) == [3, 9]


def test_open_room_beats_corridor_on_information_gain():
    explored, obstacles = walled_square({"west": (96, 104), "east": (96, 104)})
    obstacles[95, 112:190] = obstacles[105, 112:190] = True  # a known corridor beyond the east gap
    explored[95, 112:190] = explored[105, 112:190] = True
    maps = hand_maps(explored, obstacles)
    ex = explorer()
    ex.best_frontier(maps, agent_xy(maps), 0.0)
    side = by_side(ex.frontiers, col=100)
    assert side["west"].info_gain > 1.5 * side["east"].info_gain > 0
    assert side["west"].cost_m == pytest.approx(side["east"].cost_m, abs=0.1)  # the same distance


def test_near_frontier_beats_far_one_on_cost():
    maps = corridor_maps()
    ex = explorer(lambda_info=0.0, use_semantic=False)
    best = ex.best_frontier(maps, agent_xy(maps, (100, 70)), 0.0)
    side = by_side(ex.frontiers, col=100)
    near, far = side["west"], side["east"]
    # BFS path lengths: 20 and 79 cells of 0.05 m (straight along the strip)
    assert near.cost_m == pytest.approx(20 * 0.05, abs=0.06)
    assert far.cost_m == pytest.approx(79 * 0.05, abs=0.06)
    assert near.terms["C"] == 0.0 and far.terms["C"] == 1.0
    assert best is near
    assert np.array_equal(near.path_cells[0], [100, 70]) and np.array_equal(near.path_cells[-1], near.target_cell)


def test_utility_is_the_sum_of_normalised_terms_and_semantic_term_can_be_dropped():
    maps = corridor_maps()
    maps.value[95:106, 140:150] = 0.8  # the far end looks promising
    maps.confidence[95:106, 140:150] = 1.0  # (seen: the median readout reads only seen cells)
    xy = agent_xy(maps, (100, 70))
    ex = explorer(lambda_info=0.5, lambda_dist=0.5)
    best = ex.best_frontier(maps, xy, 0.0)
    for f in ex.frontiers:
        t = f.terms
        assert f.utility == pytest.approx(t["S"] + 0.5 * t["G"] - 0.5 * t["C"])
    far = by_side(ex.frontiers, col=100)["east"]
    assert far.semantic == pytest.approx(0.8) and best is far
    geometric = explorer(lambda_info=0.5, lambda_dist=0.5, use_semantic=False)
    assert geometric.best_frontier(maps, xy, 0.0) is by_side(geometric.frontiers, col=100)["west"]
    nearest = explorer(selection="nearest")
    f = nearest.best_frontier(maps, xy, 0.0)
    assert f.cost_m == min(g.cost_m for g in nearest.frontiers)


def test_current_frontier_is_kept_unless_another_beats_it_by_the_margin():
    maps = corridor_maps(end=151)
    xy = agent_xy(maps, (100, 100))  # equidistant from both ends
    maps.value[95:106, 50:60] = 0.5
    maps.value[95:106, 141:151] = 0.4
    for margin, expect in ((2.0, "west"), (0.1, "east")):
        # S alone decides, read and normalised as the paper says (a normalised 1.0 is the full spread)
        ex = explorer(switch_margin=margin, lambda_info=0.0, lambda_dist=0.0, semantic_readout="max", semantic_norm="minmax")
        assert by_side([ex.best_frontier(maps, xy, 0.0)], col=100).keys() == {"west"}
        maps.value[95:106, 141:151] = 0.6  # now the east end is better by a normalised 1.0
        picks = [by_side([ex.best_frontier(maps, xy, 0.0)], col=100).popitem()[0] for _ in range(X.SWITCH_CALLS)]
        # the challenger has to win SWITCH_CALLS calls in a row (the value map flickers from view to view)
        assert picks == ["west"] * (X.SWITCH_CALLS - 1) + [expect]
        maps.value[95:106, 141:151] = 0.4


def test_excluded_and_reached_targets_are_not_chosen_again():
    maps = corridor_maps()
    ex = explorer(lambda_info=0.0, use_semantic=False)
    near = ex.best_frontier(maps, agent_xy(maps, (100, 70)), 0.0)
    ex.exclude(near.target_cell)
    assert ex.best_frontier(maps, agent_xy(maps, (100, 70)), 0.0).target_cell[1] > 100
    ex.reset()
    near = ex.best_frontier(maps, agent_xy(maps, (100, 70)), 0.0)
    # standing on the chosen frontier while it persists: give it up
    again = ex.best_frontier(maps, maps.cell_to_world(near.target_cell), 0.0)
    assert again.target_cell[1] > 100


def test_shortest_paths_match_dijkstra_on_a_known_grid():
    rng = np.random.default_rng(3)
    passable = rng.random((25, 30)) > 0.25
    passable[0, 0] = True
    dist, parent = K.shortest_paths(passable, 0, 0)
    h, w = passable.shape
    g = lil_matrix((h * w, h * w))
    for r in range(h):
        for c in range(w):
            if not passable[r, c]:
                continue
            for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)):
                nr, nc = r + dr, c + dc
                if 0 <= nr < h and 0 <= nc < w and passable[nr, nc]:
                    if dr and dc and not (passable[r, nc] and passable[nr, c]):
                        continue
                    g[r * w + c, nr * w + nc] = 7 if dr and dc else 5
    ref = dijkstra(g.tocsr(), indices=0).reshape(h, w)
    assert np.array_equal(np.where(np.isinf(ref), -1, ref).astype(int), dist)
    # a walked-back path is 8-connected and as long as its distance
    r, c = np.argwhere(dist == dist.max())[0]
    path = K.walk_back(parent, r, c)
    steps = np.abs(np.diff(path, axis=0))
    assert steps.max() == 1 and passable[path[:, 0], path[:, 1]].all()
    assert (np.where(steps.sum(1) == 2, 7, 5)).sum() == dist[r, c]


def test_no_reachable_frontier_returns_none():
    explored, obstacles = walled_square({})
    maps = hand_maps(explored, obstacles)
    ex = explorer()
    assert ex.best_frontier(maps, agent_xy(maps), 0.0) is None and ex.frontiers == []


def test_information_gain_rays_count_unknown_cells_and_stop_at_obstacles():
    import math

    explored = np.zeros((60, 60), bool)
    obstacles = np.zeros((60, 60), bool)
    stamp = np.zeros((60, 60), np.int32)
    one_ray = (0.0, math.radians(5.0), 20.0)  # zero FOV: one ray, 20 cells long
    east = np.array([[30.0, 10.0, 0.0]])

    def count_new_cells(explored, obstacles, viewpoints, *args):  # one frontier owning every viewpoint
        return int(FK.path_gains_fast(explored, obstacles, viewpoints, np.array([0, len(viewpoints)]), *args)[0])

    assert count_new_cells(explored, obstacles, east, *one_ray, stamp, 1) == 20
    explored[30, 11:16] = True  # 5 known free cells on the way: not new
    assert count_new_cells(explored, obstacles, east, *one_ray, stamp, 2) == 15
    obstacles[30, 20] = True  # a known obstacle ends the ray: cells 16..19 remain
    assert count_new_cells(explored, obstacles, east, *one_ray, stamp, 3) == 4
    # two viewpoints seeing the same cells count them once; the batched call agrees per frontier
    twice = np.array([[30.0, 10.0, 0.0], [30.0, 12.0, 0.0]])
    assert count_new_cells(explored, obstacles, twice, *one_ray, stamp, 4) == 4
    gains = FK.path_gains_fast(explored, obstacles, np.concatenate([east, twice]), np.array([0, 1, 3]), *one_ray, stamp, 5)
    assert gains.tolist() == [4, 4]


def test_long_frontier_segments_are_split_into_pieces():
    from .grids import split_compiled

    line = np.column_stack([np.full(100, 50), np.arange(100)])  # 5 m of frontier
    pieces = split_compiled(line, 20.0)  # pieces within 1 m of their mean
    assert len(pieces) >= 3
    assert sorted(map(tuple, np.concatenate(pieces))) == sorted(map(tuple, line))  # each cell once
    for p in pieces:
        assert np.max(np.hypot(*(p - p.mean(axis=0)).T)) <= 20.0
    assert len(split_compiled(line[:30], 20.0)) == 1


def test_a_target_the_agent_never_gets_closer_to_is_given_up():
    maps = corridor_maps()
    ex = explorer(lambda_info=0.0, use_semantic=False)
    xy = agent_xy(maps, (100, 70))  # the agent never moves (say, a glass door in the way)
    picks = [ex.best_frontier(maps, xy, 0.0).target_cell[1] < 100 for _ in range(X.PATIENCE_CALLS + 2)]
    assert all(picks[: X.PATIENCE_CALLS]) and not picks[-1]
    assert len(ex.blacklist) == 1

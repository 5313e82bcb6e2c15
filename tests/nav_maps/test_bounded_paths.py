"""The path search that stops early (``nav.explore.max_candidates``): what it reaches is exact, what
it does not reach reads as unreached, and the controller gets the whole search when it needs more."""

from __future__ import annotations

import numpy as np
import pytest

from aecnav_cli.nav import _grid_kernels as K
from aecnav_cli.nav._grid_paths import paths_from
from aecnav_cli.nav.control import Controller
from aecnav_cli.nav.explore import Explorer
from aecnav_cli.nav.params import ControlConfig, ExploreConfig

from .grids import dial_reference, hand_maps


def _grid(seed: int, n: int = 90) -> np.ndarray:
    """Open floor with random wall blocks (passable True)."""
    rng = np.random.default_rng(seed)
    passable = np.ones((n, n), bool)
    for _ in range(40):
        r, c = rng.integers(0, n - 6, 2)
        passable[r:r + rng.integers(1, 6), c:c + rng.integers(1, 6)] = False
    passable[n // 2, n // 2] = True
    return passable


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_the_bounded_search_is_the_whole_search_up_to_where_it_stops(seed):
    passable = _grid(seed)
    n = passable.shape[0]
    full_d, full_p = K.shortest_paths(passable, n // 2, n // 2)
    labels = np.full(passable.shape, -1, np.int32)
    rng = np.random.default_rng(seed)
    spots = rng.integers(0, n, (30, 2))
    for i, (r, c) in enumerate(spots):
        labels[r, c] = i
    reached = [i for i, (r, c) in enumerate(spots) if full_d[r, c] >= 0]
    order = sorted(reached, key=lambda i: full_d[tuple(spots[i])])
    need, margin = 5, 10
    d, p = K.shortest_paths_bounded(passable, n // 2, n // 2, labels, need, -1, margin)
    stop = full_d[tuple(spots[order[need - 1]])] + margin  # the fifth label reached, then 10 units on
    on = d >= 0
    assert np.array_equal(on, (full_d >= 0) & (full_d <= stop))  # every cell within the stop, no other
    assert np.array_equal(d[on], full_d[on]) and np.array_equal(p[on], full_p[on])
    assert (p[~on] == -1).all()
    # a label that must be reached pushes the stop out to it
    far = order[-1]
    d2, _ = K.shortest_paths_bounded(passable, n // 2, n // 2, labels, need, far, margin)
    assert d2[tuple(spots[far])] == full_d[tuple(spots[far])] and (d2 >= 0).sum() > on.sum()
    # more labels needed than can be reached: the whole search
    d3, p3 = K.shortest_paths_bounded(passable, n // 2, n // 2, labels, 31, -1, margin)
    assert np.array_equal(d3, full_d) and np.array_equal(p3, full_p)


@pytest.mark.parametrize("seed", [0, 1, 2, 3])
def test_the_search_settles_cells_in_the_reference_order_to_the_same_parents(seed):
    # open floors tie often (a straight and a diagonal route of the same cost); the start and the walls
    # also touch the grid's edge, where the search takes its bounds-checked branch
    rng = np.random.default_rng(seed)
    h, w = rng.integers(12, 40, 2)
    passable = rng.random((h, w)) > (0.05 + 0.1 * (seed % 2))
    for r, c in ((0, 0), (h - 1, int(rng.integers(w))), (int(rng.integers(h)), int(rng.integers(w)))):
        passable[r, c] = True
        d, p = K.shortest_paths(passable, r, c)
        ref_d, ref_p = dial_reference(passable, r, c)
        assert np.array_equal(d, ref_d) and np.array_equal(p, ref_p)


def _long_hall():
    """A 2 m wide, 9 m long explored hall open to the unknown along its north side: many frontiers."""
    n = 220
    explored, obstacles = np.zeros((n, n), bool), np.zeros((n, n), bool)
    explored[100:140, 20:200] = True
    obstacles[140, 20:200] = True
    obstacles[100:141, 20] = obstacles[100:141, 199] = True
    return hand_maps(explored, obstacles)


def test_the_capped_explorer_searches_part_of_the_map_and_the_controller_all_of_it_when_it_must():
    maps = _long_hall()
    agent = maps.cell_to_world(np.array([120, 30]))
    ex = Explorer(ExploreConfig(max_candidates=2), maps.cfg)
    f = ex.best_frontier(maps, agent, 0.0)
    field = maps._paths_cache[1]  # the field the explorer planned on
    assert f is not None and not field.complete and len(ex.frontiers) <= 3
    assert 0 < (field.dist >= 0).sum() < (maps.navigable[100:140, 20:200]).sum()
    ctl = Controller(ControlConfig(initial_spin=False), maps.cfg)
    ctl.toward(maps.cell_to_world(f.target_cell), maps, agent, 0.0)
    assert maps._paths_cache[1] is field and not ctl.blocked  # the chosen frontier lies within the search
    far = np.array([120, 190])
    assert field.dist[tuple(far - field.origin)] < 0
    ctl.toward(maps.cell_to_world(far), maps, agent, 0.0)
    whole = maps._paths_cache[1]
    assert whole.complete and whole.dist[tuple(far - whole.origin)] > 0 and not ctl.blocked  # the far end: the whole search
    assert paths_from(maps, agent, bound=lambda: (None, 2, -1, 0)) is whole  # and the whole search serves the explorer too


def test_the_kept_frontier_pieces_never_mix_two_maps():
    first = _long_hall()
    explored, obstacles = first.explored.copy(), first.obstacles.copy()
    explored[60:100, 100:110] = True  # a side room: other frontiers on a map of the same size
    second = hand_maps(explored, obstacles)
    agent = first.cell_to_world(np.array([120, 30]))
    ex = Explorer(ExploreConfig(), first.cfg)
    ex.best_frontier(first, agent, 0.0)
    ex.best_frontier(second, agent, 0.0)
    fresh = Explorer(ExploreConfig(), second.cfg)
    fresh.best_frontier(second, agent, 0.0)
    assert sorted(map(len, (f.cells for f in ex.frontiers))) == sorted(map(len, (f.cells for f in fresh.frontiers)))
    assert len(ex.frontiers) == len(fresh.frontiers) > 0

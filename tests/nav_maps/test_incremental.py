"""The compiled, incremental planner against references: frontier detection against the cv2 passes it
replaced, G reuse between calls against a fresh explorer, and the maps' change log."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from aecnav_cli.nav import _frontier_detect as FD
from aecnav_cli.nav import _frontier_kernels as FK
from aecnav_cli.nav.explore import Explorer
from aecnav_cli.nav.params import ExploreConfig, MapConfig

from .grids import CAMERA, box_room, hand_maps, mapped, spin_frames
from .test_explore import agent_xy


def reference_segments(expl: np.ndarray, obst: np.ndarray, min_pocket: float, min_cells: int) -> list[list]:
    """The frontier detection of the pre-issue-13 explorer (two cv2 connected-component passes)."""
    unknown = (~expl).astype(np.uint8)
    n_unk, unk_lab, unk_stats, _ = cv2.connectedComponentsWithStats(unknown, connectivity=4)
    small = np.nonzero(unk_stats[:, cv2.CC_STAT_AREA] < min_pocket)[0]
    if small.size:
        is_small = np.zeros(n_unk, bool)
        is_small[small] = True
        unknown[is_small[unk_lab]] = 0
    cross = cv2.getStructuringElement(cv2.MORPH_CROSS, (3, 3))
    near = cv2.dilate(unknown, cross, borderType=cv2.BORDER_CONSTANT, borderValue=1).astype(bool)
    front = expl & ~obst & near
    n_lab, labels, stats, _ = cv2.connectedComponentsWithStats(front.astype(np.uint8), connectivity=8)
    out = []
    for lab in range(1, n_lab):
        if stats[lab, cv2.CC_STAT_AREA] >= min_cells:
            r, c = np.nonzero(labels == lab)
            out.append(list(zip(r.tolist(), c.tolist())))
    return out


@pytest.mark.parametrize("seed", range(6))
def test_frontier_segments_match_the_connected_component_passes_they_replaced(seed):
    rng = np.random.default_rng(seed)
    n = 120
    # blobs of explored space with obstacle specks and unknown holes of every size
    expl = cv2.dilate((rng.random((n, n)) < 0.02).astype(np.uint8), np.ones((15, 15), np.uint8)).astype(bool)
    holes = cv2.dilate((rng.random((n, n)) < 0.01).astype(np.uint8), np.ones((int(rng.integers(2, 8)),) * 2, np.uint8)).astype(bool)
    expl &= ~holes
    obst = (rng.random((n, n)) < 0.03) & expl
    mark, index = np.zeros((n, n), np.int32), np.full((n, n), -1, np.int32)
    min_pocket = float(rng.choice([0.0, 10.0, 40.0]))
    cells, off, nxt = FD.frontier_segments(expl, *FD.frontier_candidates(expl, obst), min_pocket, 3, mark, 1, index)
    got = [[tuple(x) for x in cells[off[i]:off[i + 1]].tolist()] for i in range(len(off) - 1)]
    assert got == reference_segments(expl, obst, min_pocket, 3)  # same segments, same order, same cell order
    assert (index == -1).all() and nxt >= 1


def test_g_is_reused_when_nothing_near_its_viewpoints_changed(monkeypatch):
    n = 400  # a walled 18 m corridor open at both ends: the west end's rays cannot reach the east end
    explored, obstacles = np.zeros((n, n), bool), np.zeros((n, n), bool)
    explored[195:206, 20:380] = True
    obstacles[194, 19:381] = obstacles[206, 19:381] = True
    maps = hand_maps(explored, obstacles)
    xy = agent_xy(maps, (200, 60))
    ex = Explorer(ExploreConfig(), MapConfig(size_cells=n))
    casts = []
    real = FK.path_gains_fast
    monkeypatch.setattr(FK, "path_gains_fast", lambda *a: casts.append(len(a[3]) - 1) or real(*a))
    ex.best_frontier(maps, xy, 0.0)
    first = {tuple(f.target_cell): f.info_gain for f in ex.frontiers}
    maps.touch(())  # a new version that changed no cell (a frame that saw nothing new)
    ex.best_frontier(maps, xy, 0.0)
    assert casts == [2]  # the second call cast nothing
    # reveal cells just past the east end: the east frontier's G must be recomputed, the west one reused
    maps.explored[195:206, 380:383] = True
    maps.touch((195, 206, 380, 383))
    ex.best_frontier(maps, xy, 0.0)
    assert casts == [2, 1]
    fresh = Explorer(ExploreConfig(), MapConfig(size_cells=n))
    fresh.best_frontier(maps, xy, 0.0)
    assert {tuple(f.target_cell): f.info_gain for f in ex.frontiers} == {tuple(f.target_cell): f.info_gain for f in fresh.frontiers}
    assert {tuple(f.target_cell): f.info_gain for f in ex.frontiers} != first
    maps.touch()  # a hand edit of unknown extent: everything is cast again
    ex.best_frontier(maps, xy, 0.0)
    assert casts == [2, 1, 2, 2]  # (the third is the fresh explorer's)


def test_the_change_log_boxes_every_cell_a_frame_changed():
    boxes = box_room(2.0, 1.5)
    frames = spin_frames(boxes, 0.0, 0.0, n=4)
    maps = mapped(boxes, frames[:1])
    for depth, T in frames[1:]:
        e0, o0 = maps.explored.copy(), maps.obstacles.copy()
        maps.integrate(depth, CAMERA, T, 0.3)
        version, box = maps.change_log[-1]
        assert version == maps.version
        changed = (maps.explored != e0) | (maps.obstacles != o0)
        inside = np.zeros_like(changed)
        if box:
            inside[box[0]:box[1], box[2]:box[3]] = True
        assert changed.any() and not (changed & ~inside).any()
        rows, cols = np.nonzero(changed)
        assert box == (rows.min(), rows.max() + 1, cols.min(), cols.max() + 1)
    # the same view again changes nothing: an empty box
    maps.integrate(*frames[-1][:1], CAMERA, frames[-1][1], 0.3)
    assert maps.change_log[-1][1] == ()


def test_the_value_spread_from_tiles_equals_the_whole_map_spread_frame_after_frame():
    boxes = box_room(2.0, 1.5)
    frames = spin_frames(boxes, 0.3, 0.2, n=6)
    maps = mapped(boxes, frames[:1])
    ex = Explorer(ExploreConfig(), MapConfig(size_cells=200))
    rng = np.random.default_rng(0)
    for depth, T in frames[1:]:
        maps.integrate(depth, CAMERA, T, float(rng.uniform(0.1, 0.5)))
        seen = maps.confidence > 0
        assert ex._spread.spread(maps) == pytest.approx(float(maps.value[seen].max() - maps.value[seen].min()), abs=1e-7)
    maps.value[seen] = 0.25  # a hand edit, declared: every tile is read again
    maps.touch()
    assert ex._spread.spread(maps) == 0.0


def test_a_frame_that_changed_no_cell_reuses_the_paths_and_frontiers_and_a_change_does_not(monkeypatch):
    from aecnav_cli.nav import _grid_kernels as K

    boxes = box_room(3.0, 2.0)
    frames = spin_frames(boxes, 0.0, 0.0, n=3)
    maps = mapped(boxes, frames[:2])
    ex = Explorer(ExploreConfig(), maps.cfg)
    searches, detections = [], []
    real_search, real_detect = K.shortest_paths, FD.frontier_candidates
    monkeypatch.setattr(K, "shortest_paths", lambda *a: searches.append(1) or real_search(*a))
    monkeypatch.setattr(FD, "frontier_candidates", lambda *a: detections.append(1) or real_detect(*a))
    xy = np.zeros(2)
    first = ex.best_frontier(maps, xy, 0.0)
    before = [(tuple(f.target_cell), f.info_gain, f.cost_m, f.path_cells.tobytes()) for f in ex.frontiers]
    maps.value[:] += 0.01  # the value map moves on every frame; S is read again
    maps.touch((), None)
    again = ex.best_frontier(maps, xy, 0.0)
    assert (len(searches), len(detections)) == (1, 1)  # no second search, no second detection
    assert [(tuple(f.target_cell), f.info_gain, f.cost_m, f.path_cells.tobytes()) for f in ex.frontiers] == before
    assert tuple(again.target_cell) == tuple(first.target_cell)
    with pytest.raises(ValueError):
        again.path_cells[0, 0] = -1  # the kept arrays are read-only: no caller can corrupt the next call's
    # a fresh explorer on the same maps agrees with the reused result
    fresh = Explorer(ExploreConfig(), maps.cfg)
    fresh.best_frontier(maps, xy, 0.0)
    assert [(tuple(f.target_cell), f.info_gain, f.cost_m) for f in fresh.frontiers] == [b[:3] for b in before]
    # a frame that changes cells: searched and detected again
    depth, T = frames[2]
    maps.integrate(depth, CAMERA, T, 0.3)
    assert maps.change_log[-1][1] != ()
    ex.best_frontier(maps, xy, 0.0)
    assert (len(searches), len(detections)) == (2, 3)  # the fresh explorer detected, but its search came from the cache

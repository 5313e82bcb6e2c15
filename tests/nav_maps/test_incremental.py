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
    fr, fc, nxt = FD.frontier_cells(expl, *FD.frontier_candidates(expl, obst), min_pocket, mark, 1)
    cells, off = FD.group_segments(fr, fc, expl.shape[1], 3, index)
    got = [[tuple(x) for x in cells[off[i]:off[i + 1]].tolist()] for i in range(len(off) - 1)]
    assert got == reference_segments(expl, obst, min_pocket, 3)  # same segments, same order, same cell order
    assert (index == -1).all() and nxt >= 1


@pytest.mark.parametrize("shape", [(1, 1), (1, 7), (6, 1), (2, 2), (37, 53)])
def test_frontier_candidates_are_the_explored_free_cells_on_the_edge_or_next_to_unknown(shape):
    rng = np.random.default_rng(sum(shape))
    whole_e = rng.random((shape[0] + 4, shape[1] + 6)) < 0.7
    whole_o = (rng.random(whole_e.shape) < 0.1) & whole_e
    expl, obst = whole_e[2:-2, 3:-3], whole_o[2:-2, 3:-3]  # a crop: a strided view, as the explorer passes
    padded = np.pad(~expl, 1, constant_values=True)  # beyond the crop's edge counts as unknown
    near = padded[:-2, 1:-1] | padded[2:, 1:-1] | padded[1:-1, :-2] | padded[1:-1, 2:]
    want_r, want_c = np.nonzero(expl & ~obst & near)
    got_r, got_c = FD.frontier_candidates(expl, obst)
    assert got_r.dtype == got_c.dtype == np.int64
    assert got_r.tolist() == want_r.tolist() and got_c.tolist() == want_c.tolist()  # raster order


def _corridor():
    """A walled 18 m corridor open at both ends: the west end's rays cannot reach the east end."""
    n = 400
    explored, obstacles = np.zeros((n, n), bool), np.zeros((n, n), bool)
    explored[195:206, 20:380] = True
    obstacles[194, 19:381] = obstacles[206, 19:381] = True
    return hand_maps(explored, obstacles)


def test_g_is_reused_for_the_viewpoints_whose_surroundings_did_not_change():
    maps = _corridor()
    n = maps.cfg.size_cells
    xy = agent_xy(maps, (200, 60))
    ex = Explorer(ExploreConfig(), MapConfig(size_cells=n))
    table = ex._gains
    ex.best_frontier(maps, xy, 0.0)
    first = {tuple(f.target_cell): f.info_gain for f in ex.frontiers}
    n_vps = sum(len(f.viewpoints) for f in ex.frontiers)
    assert table.casts == n_vps > 2  # every viewpoint cast once
    maps.touch(())  # a new version that changed no cell (a frame that saw nothing new)
    ex.best_frontier(maps, xy, 0.0)
    assert table.casts == n_vps  # the second call cast nothing
    # reveal cells just past the east end: the viewpoints within ray reach of them are cast again, no other
    maps.explored[195:206, 380:383] = True
    maps.touch((195, 206, 380, 383))
    ex.best_frontier(maps, xy, 0.0)
    reach = int(np.ceil(ex.cfg.ray_range / maps.cfg.cell_size)) + 2
    near = [v for f in ex.frontiers for v in f.viewpoints if v[1] + reach + 1 > 380 and v[1] - reach < 383]
    assert 0 < len(near) < n_vps
    assert table.casts == n_vps + len(near)
    fresh = Explorer(ExploreConfig(), MapConfig(size_cells=n))
    fresh.best_frontier(maps, xy, 0.0)
    assert {tuple(f.target_cell): f.info_gain for f in ex.frontiers} == {tuple(f.target_cell): f.info_gain for f in fresh.frontiers}
    assert {tuple(f.target_cell): f.info_gain for f in ex.frontiers} != first
    before = table.casts
    maps.touch()  # a hand edit of unknown extent: everything is cast again
    ex.best_frontier(maps, xy, 0.0)
    assert table.casts == before + sum(len(f.viewpoints) for f in ex.frontiers)


@pytest.mark.parametrize("anchor, kept", [("frontier", True), ("agent", False)])
def test_viewpoints_counted_from_the_frontier_stay_put_as_the_agent_walks_toward_it(anchor, kept):
    maps = _corridor()
    ex = Explorer(ExploreConfig(viewpoint_anchor=anchor), MapConfig(size_cells=maps.cfg.size_cells))

    def east_viewpoints(col):
        ex.reset()
        ex.best_frontier(maps, agent_xy(maps, (200, col)), 0.0)
        east = max(ex.frontiers, key=lambda f: f.target_cell[1])
        assert np.array_equal(east.viewpoints[-1, :2], east.path_cells[-1])  # the last one at the end
        return {tuple(v) for v in east.viewpoints if v[1] > col + 20}  # beyond the path's head

    a, b = east_viewpoints(60), east_viewpoints(65)  # a 0.25 m step east
    assert len(a) > 10
    assert (a == b) is kept


TINY = dict(slots=16, cells=4000, records=2, record_cells=3000)
"""A table so small that it compacts, forgets and starts its records afresh all the time."""


@pytest.mark.parametrize("seed", range(3))
def test_g_from_the_viewpoint_table_equals_a_fresh_cast_however_full_the_table(seed):
    from aecnav_cli.nav._gain_table import GainTable

    rng = np.random.default_rng(seed)
    explored = cv2.dilate((rng.random((200, 200)) < 0.01).astype(np.uint8), np.ones((25, 25), np.uint8)).astype(bool)
    maps = hand_maps(explored, (rng.random((200, 200)) < 0.02) & explored)
    cfg = ExploreConfig()
    stamp = np.zeros((200, 200), np.int32)
    ids = iter(range(1, 10**6, 1000))
    small, big = GainTable(200, **TINY), GainTable(200)
    agent = np.array([100, 100])
    for _ in range(4):
        rows = rng.integers(0, 200, 60)
        cols = rng.integers(0, 200, 60)
        vps = np.stack([rows, cols, rng.uniform(-np.pi, np.pi, 60)], axis=1).astype(np.float64)
        vps[30:] = vps[:30]  # repeated viewpoints: hits within one call
        v_off = np.array([0, 10, 25, 40, 60])
        half_fov, step, rng_cells = np.radians(cfg.ray_fov_deg) / 2, np.radians(cfg.ray_step_deg), cfg.ray_range / 0.05
        want = FK.path_gains_fast(maps.explored, maps.obstacles, vps, v_off, half_fov, step, rng_cells, stamp, next(ids))
        for table in (small, big):
            assert np.array_equal(table.gains(maps, vps, v_off, agent, cfg, 0.05, stamp, lambda k: next(ids)), want)
        r, c = rng.integers(0, 180, 2)  # the map changes in one box between calls
        maps.explored[r:r + 20, c:c + 20] = True
        maps.obstacles[r:r + 20, c:c + 20] |= rng.random((20, 20)) < 0.1
        maps.touch((r, r + 20, c, c + 20))
    assert small.casts > big.casts  # the small table had to cast again what it forgot


@pytest.mark.parametrize("tiny", [False, True])
def test_g_from_the_table_and_the_records_equals_a_fresh_cast_along_a_walk(tiny, monkeypatch):
    """A mapped walk through a 20 x 20 m building: the maps' own change and reblock boxes decide what
    is kept, and on every call each frontier's G equals a fresh cast of its viewpoints."""
    import aecnav_cli.nav.explore as EX
    from aecnav_cli.nav import _gain_table as GT
    from aecnav_cli.nav.maps import TopDownMaps

    from .test_scaling_bench import _load

    frames = _load("_scaling").building_walk(90, 20.0)
    maps = TopDownMaps(MapConfig(size_cells=500))
    if tiny:
        monkeypatch.setattr(EX, "GainTable", lambda n: GT.GainTable(n, **TINY))
    ex = EX.Explorer(ExploreConfig(max_candidates=24), maps.cfg)  # 24: enough long tails for records to be filed and hit
    real, calls = GT.viewpoint_gains, []

    def checked(*a):
        got = real(*a)
        explored, obstacles, vps, v_off, _, _, half_fov, step, rng_cells = a[:9]
        want = FK.path_gains_fast(explored, obstacles, vps, v_off, half_fov, step, rng_cells, np.zeros(explored.shape, np.int32), 1)
        slot, counters, live = a[15], a[-2], a[-1]
        listed = live[:counters[GT.N_LIVE]]
        # the expiries walk the live list: it must name every live slot, once
        same = np.array_equal(np.sort(listed), np.flatnonzero(slot[:, GT.STATE] == GT.LIVE))
        calls.append(np.array_equal(got[0], want) and same)
        return got

    monkeypatch.setattr(GT, "viewpoint_gains", checked)
    for depth, pose in zip(frames["depth"], frames["pose"]):
        maps.integrate(depth, frames["camera"], pose, 0.2)
        ex.best_frontier(maps, pose[:2, 3], 0.0)
    assert len(calls) == 90 and all(calls)
    table = ex._gains
    if tiny:
        assert table._counters[GT.EPOCH] > 10  # it compacted or forgot again and again
    else:
        assert table.record_hits > 0  # some frontiers' G came from their records
        assert table.casts < 0.5 * sum(len(f.viewpoints) for f in ex.frontiers) * 90  # most viewpoints were kept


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
        # the reblock log lists the cells that were explored and changed their obstacle state
        assert maps.reblock_log[-1][0] == version
        assert np.array_equal(maps.reblock_log[-1][1], np.argwhere((maps.obstacles != o0) & e0))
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
    # other maps whose touched cells cover fewer tiles: the tiles of the first maps are not read again
    from aecnav_cli.nav.maps import TopDownMaps

    small = TopDownMaps(maps.cfg)
    small.value[90:110, 90:110], small.confidence[90:110, 90:110] = 0.5, 1.0
    small.bounds, small.frames = (90, 110, 90, 110), 1
    small.touch()
    maps.value[seen] = np.linspace(0.0, 1.0, int(seen.sum()))
    maps.touch()
    assert ex._spread.spread(maps) == pytest.approx(1.0)
    assert ex._spread.spread(small) == 0.0


@pytest.mark.parametrize("cap, kernel", [(0, "shortest_paths"), (24, "shortest_paths"), (1, "shortest_paths_bounded")])
def test_a_frame_that_changed_no_cell_reuses_the_paths_and_frontiers_and_a_change_does_not(monkeypatch, cap, kernel):
    from aecnav_cli.nav import _grid_kernels as K

    boxes = box_room(3.0, 2.0)
    frames = spin_frames(boxes, 0.0, 0.0, n=3)
    maps = mapped(boxes, frames[:2])
    ex = Explorer(ExploreConfig(max_candidates=cap), maps.cfg)
    searches, detections = [], []
    real_search, real_detect, real_refresh = getattr(K, kernel), FD.frontier_candidates, FD.refresh_frontier_cells
    monkeypatch.setattr(K, kernel, lambda *a: searches.append(1) or real_search(*a))
    monkeypatch.setattr(FD, "frontier_candidates", lambda *a: detections.append("whole") or real_detect(*a))
    monkeypatch.setattr(FD, "refresh_frontier_cells", lambda *a: detections.append("refresh") or real_refresh(*a))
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
    fresh = Explorer(ExploreConfig(max_candidates=cap), maps.cfg)
    fresh.best_frontier(maps, xy, 0.0)
    assert [(tuple(f.target_cell), f.info_gain, f.cost_m) for f in fresh.frontiers] == [b[:3] for b in before]
    # a frame that changes cells: searched and detected again
    depth, T = frames[2]
    maps.integrate(depth, CAMERA, T, 0.3)
    assert maps.change_log[-1][1] != ()
    ex.best_frontier(maps, xy, 0.0)
    # the fresh explorer detected whole, but its search came from the cache; ex refreshed its frontier cells
    assert (len(searches), detections) == (2, ["whole", "whole", "refresh"])


def _viewpoints_by_target(ex):
    return {tuple(f.target_cell): f.viewpoints.tobytes() for f in ex.frontiers}


def test_an_end_heading_cut_by_the_crop_edge_is_read_again_once_the_crop_grows():
    """The last viewpoint faces the unknown cells within 1.5 m of the end, counted inside the known
    crop. An end whose square the crop's edge cuts must not be kept: once the crop grows (a frame far
    away), the same square holds more unknown cells and the heading turns."""
    n = 400
    explored, obstacles = np.zeros((n, n), bool), np.zeros((n, n), bool)
    explored[150:251, 150:201] = True  # a room whose west and north sides are open (unknown beyond)
    maps = hand_maps(explored, obstacles)
    maps.bounds = (140, 260, 145, 260)  # the crop: the west edge 5 cells past the room, the rest farther
    maps.touch()
    xy = agent_xy(maps, (200, 175))
    ex = Explorer(ExploreConfig(), MapConfig(size_cells=n))
    ex.best_frontier(maps, xy, 0.0)
    before = _viewpoints_by_target(ex)
    maps.bounds = (100, 260, 100, 260)  # a frame far away grew the crop; nothing near the room changed
    maps.explored[100:102, 300:302] = True
    maps.touch((100, 102, 300, 302), None, np.zeros((0, 2), np.int64))
    ex.best_frontier(maps, xy, 0.0)
    fresh = Explorer(ExploreConfig(), MapConfig(size_cells=n))
    fresh.best_frontier(maps, xy, 0.0)
    assert _viewpoints_by_target(ex) == _viewpoints_by_target(fresh)
    assert _viewpoints_by_target(ex) != before  # the crop's growth turned some end viewpoint


def test_segments_are_split_as_the_numpy_reference_splits_them_wherever_the_crop_starts():
    from .grids import split_segment

    rng = np.random.default_rng(0)
    segs = []
    for i in range(120):  # random walks (curved frontiers) and noisy lines, long and short
        k = int(rng.integers(3, 400))
        if i % 2:
            seg = np.cumsum(rng.integers(-1, 2, (k, 2)), axis=0)
        else:
            t = np.arange(k)
            seg = np.stack([t * int(rng.integers(0, 2)) + rng.integers(0, 3, k), t], 1)
        segs.append(np.unique(seg + 400 + 40 * (i % 7), axis=0).astype(np.int64))
    cells = np.concatenate(segs)
    offsets = np.cumsum([0] + [len(x) for x in segs]).astype(np.int64)
    whole = FD.segments_within(cells, offsets, 20.0)
    want = [p.tolist() for seg, w in zip(segs, whole) for p in ([seg] if w else split_segment(seg, 20.0))]
    assert len(want) > 2 * len(segs) and not whole.all() and whole.any()
    from aecnav_cli.nav._explore_pieces import FrontierPieces

    kept = FrontierPieces(ExploreConfig(), MapConfig(size_cells=1000))
    for origin in ((0, 0), (250, 380), (299, 7)):  # the second and third calls reuse the first's pieces
        got, off = kept._split(cells - origin, offsets, whole, origin, 20.0)
        assert [(got[off[i]:off[i + 1]] + origin).tolist() for i in range(len(off) - 1)] == want
    # the next call: some segments the same, some grown by a cell, some gone, in another order
    segs2 = [np.unique(np.vstack([seg, seg[-1:] + (0, 1)]), axis=0) if i % 3 == 0 else seg
             for i, seg in enumerate(segs) if i % 5 != 1][::-1]
    cells2 = np.concatenate(segs2)
    offsets2 = np.cumsum([0] + [len(x) for x in segs2]).astype(np.int64)
    whole2 = FD.segments_within(cells2, offsets2, 20.0)
    want2 = [p.tolist() for seg, w in zip(segs2, whole2) for p in ([seg] if w else split_segment(seg, 20.0))]
    got, off = kept._split(cells2 - (3, 4), offsets2, whole2, (3, 4), 20.0)
    assert [(got[off[i]:off[i + 1]] + (3, 4)).tolist() for i in range(len(off) - 1)] == want2


def _grow_randomly(maps, rng, steps: int, edge: bool):
    """Yield after each of ``steps`` random map changes declared through `TopDownMaps.touch`: explored
    blobs with unknown holes, rectangles that close pockets, obstacles toggled on explored cells, the
    touched bounds (the crop) growing; with ``edge`` the changes reach the map's border."""
    n = maps.cfg.size_cells
    lo, hi = (0, n) if edge else (20, n - 20)
    for _ in range(steps):
        b = maps.bounds
        cr, cc = (n // 2, n // 2) if maps.frames == 0 else (int(rng.integers(b[0], b[1])), int(rng.integers(b[2], b[3])))
        hr, hc = int(rng.integers(3, 30)), int(rng.integers(3, 30))
        box = (max(cr - hr, lo), min(cr + hr, hi), max(cc - hc, lo), min(cc + hc, hi))
        win = (slice(box[0], box[1]), slice(box[2], box[3]))
        kind = rng.random()
        if kind < 0.6:  # a blob with holes of every size
            blob = cv2.dilate((rng.random((box[1] - box[0], box[3] - box[2])) < 0.05).astype(np.uint8), np.ones((5, 5), np.uint8))
            maps.explored[win] |= blob.astype(bool)
        elif kind < 0.8:  # a solid rectangle: pockets inside it close, pockets it cuts shrink
            maps.explored[win] = True
        else:  # obstacles appear and vanish on explored cells
            flip = (rng.random((box[1] - box[0], box[3] - box[2])) < 0.2) & maps.explored[win]
            maps.obstacles[win] ^= flip
        maps.bounds = box if maps.frames == 0 else (min(b[0], box[0]), max(b[1], box[1]), min(b[2], box[2]), max(b[3], box[3]))
        maps.frames += 1
        maps.touch(box, ())
        yield


@pytest.mark.parametrize("seed, min_pocket_area, edge", [(0, 0.05, False), (1, 0.2, False), (2, 1.0, False), (3, 0.05, True), (4, 0.0, False)])
def test_refreshed_frontier_pieces_equal_a_detection_from_scratch(seed, min_pocket_area, edge):
    from aecnav_cli.nav._explore_pieces import FrontierPieces
    from aecnav_cli.nav._grid_paths import known_crop
    from aecnav_cli.nav.maps import TopDownMaps

    rng = np.random.default_rng(seed)
    maps = TopDownMaps(MapConfig(size_cells=200))
    cfg = ExploreConfig(min_pocket_area=min_pocket_area, min_frontier_cells=3)
    kept = FrontierPieces(cfg, maps.cfg)
    compared, whole, last = 0, 0, None
    for _ in _grow_randomly(maps, rng, 60, edge):
        crop = known_crop(maps)
        # detected whole: the first call, and a crop that grew from one whose edge ring is no big pocket
        small_ring = last is not None and 2 * (last[1] - last[0] + last[3] - last[2]) - 4 < min_pocket_area / 0.05**2
        whole += last is None or (crop != last and small_ring)
        last = crop
        expl = maps.explored[crop[0]:crop[1], crop[2]:crop[3]]
        got = kept.pieces(maps, expl, crop)
        want = FrontierPieces(cfg, maps.cfg).pieces(maps, expl, crop)
        assert (got is None) == (want is None)
        if got is not None:
            assert got[0].tolist() == want[0].tolist() and got[1].tolist() == want[1].tolist()
            compared += len(got[1]) - 1
    assert compared > 100
    if edge:
        assert kept.detections > whole  # a crop clipped at the map's border is detected whole
    else:
        assert kept.detections == whole < 30  # every other call refreshed the frontier cells
    maps.explored[:] = False  # a hand edit nobody declared a box for: detected whole
    maps.touch()
    crop = known_crop(maps)
    before = kept.detections
    kept.pieces(maps, maps.explored[crop[0]:crop[1], crop[2]:crop[3]], crop)
    assert kept.detections == before + 1

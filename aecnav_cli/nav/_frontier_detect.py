"""Compiled frontier detection of the explorer (numba, cached on disk): cells, pockets, segments.

Replaces the two whole-crop cv2 connected-component passes the explorer ran per call (unknown
pockets, then frontier segments) with one candidate pass, floods of unknown pockets that stop as
soon as a pocket is known to be big enough, and a union-find over the frontier cells alone. The
segments, their order and their cells' order are those of the cv2 passes
(tests/nav_maps/test_incremental.py compares them on random maps). After a change the frontier cells
are refreshed from the changed boxes alone (`refresh_frontier_cells`); `_frontier_split` splits
long segments into pieces.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True)
def _flood(explored, r, c, min_area, mark, status, next_id, queue):
    """Flood the 4-connected unknown pocket of crop cell (r, c), not yet flooded in this call, until it
    is known to hold >= min_area cells (big) or ends (small); returns the cells flooded (a small
    pocket's every cell, in queue[:n]).

    A flood stops as soon as it has min_area cells or joins a pocket already known to be big. mark:
    (h, w) int32 flood ids of visited cells (ids >= next_id[1] belong to this call); status: per
    flood id of this call, 1 big, 2 small. Bounded by min_area cells per flood.
    """
    base = next_id[1]
    h, w = explored.shape
    fid = next_id[0]
    next_id[0] += 1
    mark[r, c] = fid
    queue[0, 0], queue[0, 1] = r, c
    head, tail = 0, 1
    big = tail >= min_area
    while head < tail and not big:
        qr, qc = queue[head, 0], queue[head, 1]
        head += 1
        for k in range(4):
            nr = qr + (1 if k == 0 else -1 if k == 1 else 0)
            nc = qc + (1 if k == 2 else -1 if k == 3 else 0)
            if nr < 0 or nr >= h or nc < 0 or nc >= w or explored[nr, nc]:
                continue
            mm = mark[nr, nc]
            if mm == fid:
                continue
            if mm >= base and status[mm - base] == 1:
                big = True  # joined a pocket already known to be big
                break
            mark[nr, nc] = fid
            queue[tail, 0], queue[tail, 1] = nr, nc
            tail += 1
            if tail >= min_area:
                big = True
                break
    status[fid - base] = 1 if big else 2
    return tail


@nb.njit(cache=True, nogil=True)
def _pocket_is_big(explored, r, c, min_area, mark, status, next_id, queue):
    """Whether the 4-connected unknown pocket of crop cell (r, c) holds >= min_area cells (`_flood`,
    or the answer of the flood of this call that visited it)."""
    base = next_id[1]
    m = mark[r, c]
    if m < base:
        _flood(explored, r, c, min_area, mark, status, next_id, queue)
        m = mark[r, c]
    return status[m - base] == 1


@nb.njit(cache=True, nogil=True)
def _is_hit(explored, r, c, min_area, mark, status, next_id, queue):
    """Whether frontier candidate (r, c) is a frontier cell: on the crop's edge, or 4-adjacent to an
    unknown cell of a big pocket. ``status`` must have room for 4 more floods (the callers size it:
    growing it here would pass an array back per candidate, and numba counts references on each)."""
    h, w = explored.shape
    if r == 0 or r == h - 1 or c == 0 or c == w - 1:
        return True
    for k in range(4):
        nr = r + (1 if k == 0 else -1 if k == 1 else 0)
        nc = c + (1 if k == 2 else -1 if k == 3 else 0)
        if not explored[nr, nc]:
            if _pocket_is_big(explored, nr, nc, min_area, mark, status, next_id, queue):
                return True
    return False


@nb.njit(cache=True, nogil=True)
def _find(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@nb.njit(cache=True, nogil=True)
def frontier_candidates(explored, obstacles):
    """Crop cells that are explored, not obstacles, and on the crop's edge or 4-adjacent to an
    unknown cell: (C,) int64 rows and cols in raster order. explored, obstacles: (h, w) bool.
    One pass over the crop (the cells a frontier can start from are few: the lists grow as needed)."""
    h, w = explored.shape
    cap = 1024
    rows = np.empty(cap, np.int64)
    cols = np.empty(cap, np.int64)
    n = 0
    for r in range(h):
        edge_row = r == 0 or r == h - 1
        for c in range(w):
            if not explored[r, c] or obstacles[r, c]:
                continue
            if not (edge_row or c == 0 or c == w - 1 or not explored[r - 1, c] or not explored[r + 1, c]
                    or not explored[r, c - 1] or not explored[r, c + 1]):
                continue
            if n == cap:
                cap *= 2
                grown_r = np.empty(cap, np.int64)
                grown_c = np.empty(cap, np.int64)
                grown_r[:n] = rows[:n]
                grown_c[:n] = cols[:n]
                rows, cols = grown_r, grown_c
            rows[n] = r
            cols[n] = c
            n += 1
    return rows[:n].copy(), cols[:n].copy()


@nb.njit(cache=True, nogil=True)
def frontier_cells(explored, cand_r, cand_c, min_pocket_cells, mark, mark_base):
    """The frontier cells among the candidates of `frontier_candidates`: those on the crop's edge or
    4-adjacent to an unknown cell whose 4-connected unknown pocket (within the crop) holds at least
    ``min_pocket_cells`` cells. mark: (h, w) int32 scratch whose values below ``mark_base`` are stale
    (the caller moves the base past every id used). Returns their rows and cols (raster order) and
    the next free mark."""
    next_id = np.array([mark_base, mark_base], np.int64)
    status = np.zeros(4 * cand_r.shape[0] + 16, np.int8)  # at most 4 floods per candidate
    queue = np.empty((int(min_pocket_cells) + 2, 2), np.int64)
    keep = np.zeros(cand_r.shape[0], np.bool_)
    for q in range(cand_r.shape[0]):
        keep[q] = _is_hit(explored, cand_r[q], cand_c[q], min_pocket_cells, mark, status, next_id, queue)
    return cand_r[keep], cand_c[keep], next_id[0]


@nb.njit(cache=True, nogil=True)
def group_segments(fr, fc, w, min_cells, index):
    """Frontier cells (raster order, crop of width w) grouped 8-connected by a union-find, numbered
    as cv2's block-based labelling numbers them; segments under ``min_cells`` cells are dropped.
    index: (h, w) int32 scratch, all -1 (left so). Returns ``cells`` (K, 2) int64 grouped by segment
    (segments in cv2's order, by their first 2 x 2 block; cells in raster order within each) and
    ``offsets`` (S + 1,) int64."""
    n = len(fr)
    parent = np.arange(n)
    for i in range(n):
        index[fr[i], fc[i]] = i
    for i in range(n):
        r, c = fr[i], fc[i]
        for dr, dc in ((0, -1), (-1, -1), (-1, 0), (-1, 1)):
            nr, nc = r + dr, c + dc
            if nr < 0 or nc < 0 or nc >= w:
                continue
            j = index[nr, nc]
            if j >= 0:
                a, b = _find(parent, i), _find(parent, j)
                if a != b:
                    parent[max(a, b)] = min(a, b)
    # Number the segments as cv2's block-based labelling does: by the first 2 x 2 block (in raster
    # order of blocks) that holds one of their cells (a block's cells are always one segment).
    first_block = np.full(n, np.iinfo(np.int64).max, np.int64)
    bw = (w + 1) // 2
    for i in range(n):
        index[fr[i], fc[i]] = -1
        rt = _find(parent, i)
        key = (fr[i] // 2) * bw + fc[i] // 2
        if key < first_block[rt]:
            first_block[rt] = key
    roots = np.array([i for i in range(n) if parent[i] == i], np.int64)
    order = roots[np.argsort(first_block[roots], kind="mergesort")]
    root_label = np.full(n, -1, np.int64)
    for k in range(order.shape[0]):
        root_label[order[k]] = k
    n_lab = order.shape[0]
    label = np.full(n, -1, np.int64)
    size = np.zeros(n, np.int64)
    for i in range(n):
        label[i] = root_label[_find(parent, i)]
        size[label[i]] += 1
    new_id = np.full(n_lab, -1, np.int64)
    counts = np.zeros(n_lab + 1, np.int64)
    n_keep = 0
    for l in range(n_lab):
        if size[l] >= min_cells:
            new_id[l] = n_keep
            counts[n_keep + 1] = size[l]
            n_keep += 1
    offsets = np.cumsum(counts[: n_keep + 1])
    cells = np.empty((offsets[n_keep], 2), np.int64)
    fill = offsets[:n_keep].copy()
    for i in range(n):
        k = new_id[label[i]]
        if k >= 0:
            cells[fill[k], 0], cells[fill[k], 1] = fr[i], fc[i]
            fill[k] += 1
    return cells, offsets


@nb.njit(cache=True, nogil=True)
def segments_within(cells, offsets, max_radius_cells):
    """(S,) bool: the segment needs no split (fewer than 4 cells, or every cell within
    ``max_radius_cells`` of the segment's mean), the first test of `_frontier_split.split_pieces`."""
    n_s = offsets.shape[0] - 1
    out = np.zeros(n_s, np.bool_)
    lim = max_radius_cells * max_radius_cells
    for s in range(n_s):
        a, b = offsets[s], offsets[s + 1]
        if b - a < 4:
            out[s] = True
            continue
        sr = 0.0
        sc = 0.0
        for i in range(a, b):
            sr += cells[i, 0]
            sc += cells[i, 1]
        mr, mc = sr / (b - a), sc / (b - a)
        worst = 0.0
        for i in range(a, b):
            d = (cells[i, 0] - mr) * (cells[i, 0] - mr) + (cells[i, 1] - mc) * (cells[i, 1] - mc)
            if d > worst:
                worst = d
        out[s] = worst <= lim
    return out


@nb.njit(cache=True, nogil=True)
def label_pieces(cells, offsets, navigable, near_k, labels):
    """labels[cell] = s for every cell of piece s (the explorer's bounded path search counts pieces by
    them); a piece with no navigable cell also labels the unlabelled navigable cells of the square of
    half-side near_k around its cell nearest its mean, where `segment_targets` finds its target.

    cells: (K, 2) int64 crop cells; offsets: (S + 1,) int64; navigable: (h, w) bool; labels: (h, w)
    int32, -1 where unlabelled (written in place)."""
    h, w = labels.shape
    for s in range(offsets.shape[0] - 1):
        a, b = offsets[s], offsets[s + 1]
        any_nav = False
        sr = 0.0
        sc = 0.0
        for i in range(a, b):
            r, c = cells[i, 0], cells[i, 1]
            labels[r, c] = s
            any_nav = any_nav or navigable[r, c]
            sr += r
            sc += c
        if any_nav:
            continue
        mr = sr / (b - a)
        mc = sc / (b - a)
        best, bi = np.inf, a
        for i in range(a, b):
            d = (cells[i, 0] - mr) ** 2 + (cells[i, 1] - mc) ** 2
            if d < best:
                best, bi = d, i
        r, c = cells[bi, 0], cells[bi, 1]
        for rr in range(max(r - near_k, 0), min(r + near_k + 1, h)):
            for cc in range(max(c - near_k, 0), min(c + near_k + 1, w)):
                if labels[rr, cc] < 0 and navigable[rr, cc]:
                    labels[rr, cc] = s


@nb.njit(cache=True, nogil=True)
def _grown(a, n):
    """a copy of a's first n entries with room for as many again."""
    out = np.empty(2 * n + 64, a.dtype)
    out[:n] = a[:n]
    return out


@nb.njit(cache=True, nogil=True)
def refresh_frontier_cells(explored, obstacles, prev_r, prev_c, boxes, min_pocket_cells, mark, mark_base, index):
    """The frontier cells after a change, from those before it (what `frontier_candidates` +
    `frontier_cells` would give, at the cost of the change).

    Explored cells stay explored, so an unknown pocket only shrinks or splits where cells turned
    explored, or, where the crop grew, gains the new unknown cells through the old crop's edge ring.
    A cell's state can then change only (a) within a changed box grown by one cell, or (b) next to a
    pocket that is now small and changed, and such a pocket has an unknown cell in (a) (it lost cells
    there, or the explored cells that close it off from the rest of the ring are new). A pocket that is
    now big was big before, provided the old ring was all unknown and itself a big pocket (the caller
    checks): a pocket that reaches the new cells reached the ring before. So (b)'s pockets are
    flooded from the unknown cells of (a), the cells of (a) and (b) are tested again, and every other
    cell keeps its state (tests/nav_maps/test_incremental.py compares with a detection from scratch).

    explored, obstacles: (h, w) bool crop; prev_r, prev_c: (F,) the frontier cells before (crop cells,
    raster order; the old crop lies within this one); boxes: (B, 4) int64 crop (r0, r1, c0, c1),
    half-open, the changed boxes grown by one and clipped. mark, mark_base: as `frontier_cells`;
    index: as `group_segments` (left all -1). Returns the frontier cells (rows, cols, raster order)
    and the next mark.
    """
    h, w = explored.shape
    next_id = np.array([mark_base, mark_base], np.int64)
    queue = np.empty((int(min_pocket_cells) + 2, 2), np.int64)
    area = 0
    for b in range(boxes.shape[0]):
        area += (boxes[b, 1] - boxes[b, 0]) * (boxes[b, 3] - boxes[b, 2])
    qr = np.empty(area + 64, np.int64)  # (b) adds to it, growing it if needed
    qc = np.empty(area + 64, np.int64)
    sr = np.empty(area, np.int64)
    sc = np.empty(area, np.int64)
    n_q = 0
    n_s = 0
    # (a): the explored cells of the boxes; the unknown ones seed the floods of (b)
    for b in range(boxes.shape[0]):
        for r in range(boxes[b, 0], boxes[b, 1]):
            for c in range(boxes[b, 2], boxes[b, 3]):
                if not explored[r, c]:
                    sr[n_s] = r
                    sc[n_s] = c
                    n_s += 1
                elif index[r, c] != -2:
                    index[r, c] = -2
                    qr[n_q] = r
                    qc[n_q] = c
                    n_q += 1
    status = np.zeros(n_s + 16, np.int8)  # at most a flood per seed, then 4 per queued cell (grown below)
    for s in range(n_s):
        r, c = sr[s], sc[s]
        if explored[r, c] or mark[r, c] >= mark_base:
            continue  # flooded already in this call (a small pocket's neighbours are queued then)
        n = _flood(explored, r, c, min_pocket_cells, mark, status, next_id, queue)
        if status[mark[r, c] - mark_base] == 1:
            continue
        for i in range(n):  # (b): the explored cells next to a small pocket
            pr, pc = queue[i, 0], queue[i, 1]
            for d in range(4):
                nr = pr + (1 if d == 0 else -1 if d == 1 else 0)
                nc = pc + (1 if d == 2 else -1 if d == 3 else 0)
                if 0 <= nr < h and 0 <= nc < w and explored[nr, nc] and index[nr, nc] != -2:
                    index[nr, nc] = -2
                    if n_q == qr.shape[0]:
                        qr, qc = _grown(qr, n_q), _grown(qc, n_q)
                    qr[n_q] = nr
                    qc[n_q] = nc
                    n_q += 1
    # test the queued cells again; keep the others' state
    used = next_id[0] - mark_base
    grown = np.zeros(used + 4 * n_q + 16, np.int8)
    grown[:used] = status[:used]
    status = grown
    hr = np.empty(max(n_q, 1), np.int64)
    hc = np.empty(max(n_q, 1), np.int64)
    n_h = 0
    for i in range(n_q):
        r, c = qr[i], qc[i]
        if obstacles[r, c]:
            continue
        edge = r == 0 or r == h - 1 or c == 0 or c == w - 1
        # the candidate rule of `frontier_candidates`, written out: a shared helper made that pass slower
        if not (edge or not explored[r - 1, c] or not explored[r + 1, c] or not explored[r, c - 1] or not explored[r, c + 1]):
            continue
        if _is_hit(explored, r, c, min_pocket_cells, mark, status, next_id, queue):
            hr[n_h] = r
            hc[n_h] = c
            n_h += 1
    n_p = prev_r.shape[0]
    flat = np.empty(n_p + n_h, np.int64)
    n_f = 0
    for i in range(n_p):
        if index[prev_r[i], prev_c[i]] != -2:
            flat[n_f] = prev_r[i] * w + prev_c[i]
            n_f += 1
    for i in range(n_h):
        flat[n_f] = hr[i] * w + hc[i]
        n_f += 1
    for i in range(n_q):
        index[qr[i], qc[i]] = -1
    flat = np.sort(flat[:n_f])
    return flat // w, flat % w, next_id[0]

"""Compiled splitting of the explorer's long frontier segments into pieces (numba, cached on disk).

A segment is halved across its principal axis until every piece lies within ``segment_radius`` of
its mean (as ApexNav/FUEL split large frontiers), to the bit as the numpy reference in
tests/nav_maps/grids.py splits it (tests/nav_maps/test_incremental.py compares them); a segment whose
cells are those of a segment of the last call takes its pieces.
"""

from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True)
def split_pieces(cells, offsets, whole, origin_r, origin_c, max_r, prev_keys, prev_seg, prev_cells, prev_offsets, prev_pieces,
                 prev_piece_off, prev_seg_piece):
    """Every segment split in halves across its principal axis until each piece's cells lie within
    ``max_r`` of the piece's mean (as ApexNav/FUEL split large frontiers), so a long frontier offers
    several targets; segments with ``whole`` set stay as they are. The split is done in global cells
    (crop + origin), so it does not depend on where the crop starts.
    A segment whose cells are those of a segment of the last call takes that one's pieces.

    cells: (K, 2) int64 crop cells; offsets: (S + 1,) int64; whole: (S,) bool. The last call's
    segments, in global cells: prev_cells, prev_offsets; their pieces prev_pieces, prev_piece_off, and
    segment i's pieces ``prev_seg_piece[i]:prev_seg_piece[i + 1]``; prev_keys: the sorted `segment_keys`
    of its segments, prev_seg: the segment of each. Returns the pieces' cells (K, 2) int64 (crop
    cells), offsets, and each segment's first piece ((S + 1,) int64)."""
    n = cells.shape[0]
    out = np.empty((n, 2), np.int64)
    offs = np.zeros(n + 1, np.int64)
    seg_piece = np.zeros(offsets.shape[0], np.int64)
    n_p = 0
    fill = 0
    lim = max_r * max_r
    for s in range(offsets.shape[0] - 1):
        seg = cells[offsets[s]:offsets[s + 1]]
        seg_piece[s] = n_p
        if whole[s]:
            out[fill:fill + seg.shape[0]] = seg
            fill += seg.shape[0]
            n_p += 1
            offs[n_p] = fill
            continue
        key = segment_key(seg[0, 0] + origin_r, seg[0, 1] + origin_c)
        j = np.searchsorted(prev_keys, key)
        if j < prev_keys.shape[0] and prev_keys[j] == key:
            p = prev_seg[j]
            a, b = prev_offsets[p], prev_offsets[p + 1]
            same = b - a == seg.shape[0]
            if same:
                for i in range(seg.shape[0]):
                    if seg[i, 0] + origin_r != prev_cells[a + i, 0] or seg[i, 1] + origin_c != prev_cells[a + i, 1]:
                        same = False
                        break
            if same:  # the same cells: the same pieces
                for q in range(prev_seg_piece[p], prev_seg_piece[p + 1]):
                    for i in range(prev_piece_off[q], prev_piece_off[q + 1]):
                        out[fill, 0] = prev_pieces[i, 0] - origin_r
                        out[fill, 1] = prev_pieces[i, 1] - origin_c
                        fill += 1
                    n_p += 1
                    offs[n_p] = fill
                continue
        g = seg.copy()
        g[:, 0] += origin_r
        g[:, 1] += origin_c
        todo = [g]
        while len(todo) > 0:
            c = todo.pop()
            k = c.shape[0]
            cf = c.astype(np.float64)
            mean = np.empty(2)
            mean[0] = cf[:, 0].sum() / k  # integer-valued sums are exact in any order: numpy's mean
            mean[1] = cf[:, 1].sum() / k
            d = cf - mean
            worst = 0.0
            for i in range(k):
                v = d[i, 0] * d[i, 0] + d[i, 1] * d[i, 1]
                if v > worst:
                    worst = v
            if k < 4 or worst <= lim:
                out[fill:fill + k, 0] = c[:, 0] - origin_r
                out[fill:fill + k, 1] = c[:, 1] - origin_c
                fill += k
                n_p += 1
                offs[n_p] = fill
                continue
            axis = np.linalg.eigh(d.T @ d)[1][:, -1].copy()
            side = d @ axis > 0
            todo.append(c[side])
            todo.append(c[~side])
    seg_piece[offsets.shape[0] - 1] = n_p
    return out, offs[: n_p + 1].copy(), seg_piece


@nb.njit(cache=True, nogil=True)
def segment_key(r, c):
    """The key `split_pieces` finds a segment of the last call by: its first global cell."""
    return (np.int64(r) << 32) + np.int64(c)


@nb.njit(cache=True, nogil=True)
def segment_keys(cells, offsets, origin_r, origin_c):
    """(S,) int64 `segment_key` of each segment (crop cells + origin)."""
    n_s = offsets.shape[0] - 1
    out = np.empty(n_s, np.int64)
    for s in range(n_s):
        out[s] = segment_key(cells[offsets[s], 0] + origin_r, cells[offsets[s], 1] + origin_c)
    return out

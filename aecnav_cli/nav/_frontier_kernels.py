"""Compiled per-frontier loops of the explorer (numba, cached on disk): targets, viewpoints, G, S.

The explorer used to run these as Python per frontier (one target search, one path walk, one
viewpoint placement and one value-map readout each), which cost ~0.1 ms per frontier and made a
169-frontier map plan in ~75 ms. Here each is one call over all frontiers. They reproduce the
numpy code they replace to the bit (same argmin tie-breaks, numpy's pairwise summation where it
summed floats), so the planner takes the same decisions (tests/nav_maps/test_decision_replay.py).
Cells are crop cells (``[row, col]`` of the arrays given); segment i owns rows
``cells[offsets[i]:offsets[i + 1]]``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from aecnav_cli.nav._grid_kernels import STRAIGHT_COST



@nb.njit(cache=True, nogil=True)
def pairwise_sum(a):
    """numpy's pairwise summation of a contiguous float64 vector (the order ``a.sum()`` adds in)."""
    n = a.shape[0]
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[i]
        return res
    if n <= 128:
        r = a[:8].copy()
        i = 8
        while i < n - (n % 8):
            for j in range(8):
                r[j] += a[i + j]
            i += 8
        res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
        while i < n:
            res += a[i]
            i += 1
        return res
    n2 = n // 2
    n2 -= n2 % 8
    return pairwise_sum(a[:n2]) + pairwise_sum(a[n2:])


@nb.njit(cache=True, nogil=True)
def segment_targets(cells, offsets, dist, near_k):
    """The navigable cell each segment is driven to.

    cells: (K, 2) int64 crop cells of all segments; offsets: (S + 1,) int64; dist: (h, w) int32 path
    field (-1 = unreached); near_k: cells. A segment with a reached cell targets the reached cell
    nearest its mean (first on ties); one without targets the reached cell nearest (squared cells,
    first in row-major order on ties) to its own cell nearest its mean, within a square of
    half-side near_k and a distance of near_k, else it is unreachable. Returns (S, 2) int64 targets
    and (S,) bool ok.
    """
    h, w = dist.shape
    n_s = offsets.shape[0] - 1
    out = np.zeros((n_s, 2), np.int64)
    ok = np.zeros(n_s, np.bool_)
    for s in range(n_s):
        a, b = offsets[s], offsets[s + 1]
        sr = 0.0
        sc = 0.0
        for i in range(a, b):
            sr += cells[i, 0]
            sc += cells[i, 1]
        # integer-valued sums are exact in any order, so the mean is numpy's
        mr = sr / (b - a)
        mc = sc / (b - a)
        best, bi, any_ok = np.inf, -1, False
        for i in range(a, b):
            if dist[cells[i, 0], cells[i, 1]] >= 0:
                d = (cells[i, 0] - mr) ** 2 + (cells[i, 1] - mc) ** 2
                if not any_ok or d < best:
                    best, bi, any_ok = d, i, True
        if any_ok:
            out[s, 0], out[s, 1] = cells[bi, 0], cells[bi, 1]
            ok[s] = True
            continue
        for i in range(a, b):
            d = (cells[i, 0] - mr) ** 2 + (cells[i, 1] - mc) ** 2
            if bi < 0 or d < best:
                best, bi = d, i
        r, c = cells[bi, 0], cells[bi, 1]
        r0, r1, c0, c1 = max(r - near_k, 0), min(r + near_k + 1, h), max(c - near_k, 0), min(c + near_k + 1, w)
        bd, br, bc = -1, -1, -1
        for rr in range(r0, r1):
            for cc in range(c0, c1):
                if dist[rr, cc] >= 0:
                    d2 = (rr - r) ** 2 + (cc - c) ** 2
                    if bd < 0 or d2 < bd:
                        bd, br, bc = d2, rr, cc
        if bd >= 0 and bd <= near_k * near_k:
            out[s, 0], out[s, 1] = br, bc
            ok[s] = True
    return out, ok


@nb.njit(cache=True, nogil=True)
def _searchsorted_left(s, x):
    lo, hi = 0, s.shape[0]
    while lo < hi:
        mid = (lo + hi) // 2
        if s[mid] < x:
            lo = mid + 1
        else:
            hi = mid
    return lo


@nb.njit(cache=True, nogil=True)
def _arc(path, cell_m):
    """(P,) cumulative arc length in metres along ``path`` ((P, 2) cells, 8-connected), 0 at its first
    cell. A step is 1 or sqrt(2), the values math.hypot gives for it, to the bit."""
    p = path.shape[0]
    s = np.zeros(p)
    acc = 0.0
    diag = math.sqrt(2.0)
    for i in range(1, p):
        dr = path[i, 0] - path[i - 1, 0]
        dc = path[i, 1] - path[i - 1, 1]
        if abs(dr) <= 1 and abs(dc) <= 1:
            if dr != 0 and dc != 0:
                acc += diag
            elif dr != 0 or dc != 0:
                acc += 1.0
        else:
            acc += math.hypot(float(dr), float(dc))
        s[i] = acc
    for i in range(p):
        s[i] *= cell_m
    return s


@nb.njit(cache=True, nogil=True)
def _face(cells, s, idx, tangent_half_m, backward):
    """Viewpoints at ``cells[idx]`` ((P, 2) path cells, s their arc lengths, idx sorted), each facing
    the path tangent over tangent_half_m either side: toward the higher indices, or the lower ones
    when ``backward`` (cells end first). (V, 3) (row, col, heading), agent first."""
    p = cells.shape[0]
    v = idx.shape[0]
    vp = np.empty((v, 3))
    for j in range(v):
        lo = _searchsorted_left(s, s[idx[j]] - tangent_half_m)
        hi = min(_searchsorted_left(s, s[idx[j]] + tangent_half_m), p - 1)
        o = v - 1 - j if backward else j
        vp[o, 0] = cells[idx[j], 0]
        vp[o, 1] = cells[idx[j], 1]
        if backward:
            vp[o, 2] = math.atan2(float(cells[lo, 0] - cells[hi, 0]), float(cells[lo, 1] - cells[hi, 1]))
        else:
            vp[o, 2] = math.atan2(float(cells[hi, 0] - cells[lo, 0]), float(cells[hi, 1] - cells[lo, 1]))
    return vp


@nb.njit(cache=True, nogil=True)
def _viewpoints_from_agent(path, cell_m, stride_m, tangent_half_m):
    """Viewpoints every stride_m of arc from the agent (the path's first cell, itself not one) and at
    the end; each faces the path tangent over tangent_half_m either side. (V, 3), agent first."""
    p = path.shape[0]
    s = _arc(path, cell_m)
    total = s[p - 1]
    n_marks = int(math.ceil((total - stride_m) / stride_m))
    if n_marks < 0:
        n_marks = 0
    idx = np.empty(n_marks + 1, np.int64)
    for m in range(n_marks):
        idx[m] = _searchsorted_left(s, stride_m + m * stride_m)
    idx[n_marks] = p - 1
    return _face(path, s, np.unique(idx), tangent_half_m, False)


@nb.njit(cache=True, nogil=True)
def _viewpoints_from_end(back, cell_m, stride_m, tangent_half_m):
    """Viewpoints at the end and every stride_m of arc back toward the agent (short of the agent's
    own cell), each facing the path tangent (agent to end) over tangent_half_m either side; ``back``
    is the path end first. The arc is measured from the end, so a viewpoint depends only on the path
    from it to the end (and its tangent window): where the path's tail stays as the agent moves, so
    do its viewpoints. (V, 3), agent first."""
    p = back.shape[0]
    s = _arc(back, cell_m)
    total = s[p - 1]
    n_marks = 1
    while n_marks * stride_m < total:
        n_marks += 1
    idx = np.empty(n_marks, np.int64)
    for m in range(n_marks):
        idx[m] = _searchsorted_left(s, m * stride_m)
    return _face(back, s, np.unique(idx), tangent_half_m, True)


@nb.njit(cache=True, nogil=True)
def end_heading(explored, er, ec, end_k):
    """The mean direction (rad) of the unknown cells within end_k cells (square) of (er, ec), as
    numpy sums it; NaN when there are none or they cancel out."""
    h, w = explored.shape
    a0, a1, b0, b1 = max(er - end_k, 0), min(er + end_k + 1, h), max(ec - end_k, 0), min(ec + end_k + 1, w)
    n_u = 0
    for r in range(a0, a1):
        for c in range(b0, b1):
            if not explored[r, c]:
                n_u += 1
    if n_u == 0:
        return np.nan
    ur = np.empty(n_u)
    uc = np.empty(n_u)
    k = 0
    for r in range(a0, a1):
        for c in range(b0, b1):
            if not explored[r, c]:
                dr, dc = r - er, c - ec
                nrm = math.hypot(float(dr), float(dc))
                if nrm == 0.0:
                    nrm = 1.0
                ur[k] = dr / nrm
                uc[k] = dc / nrm
                k += 1
    mr, mc = pairwise_sum(ur), pairwise_sum(uc)
    if mr * mr + mc * mc > 1e-12:
        return math.atan2(mr, mc)
    return np.nan


@nb.njit(cache=True, nogil=True)
def paths_and_viewpoints(parent, dist, targets, explored, cell_m, stride_m, tangent_half_m, end_k, from_end, end_known, end_look):
    """Shortest paths to ``targets`` and their viewpoints, for all frontiers at once.

    parent, dist: (h, w) int32 path field; targets: (F, 2) int64 crop cells; explored: (h, w) bool.
    A viewpoint sits every ``stride_m`` of arc length along the path, counted from the agent
    (``from_end`` False) or back from the end (True), and at the end, facing the path tangent over
    ``tangent_half_m`` either side; the last one faces the mean direction of the unknown cells
    within ``end_k`` cells (square) of the end (`end_heading`; where ``end_known[f]``, the one in
    ``end_look[f]``, NaN for none; the others are written there). Returns ``paths`` (sum P, 2) int32,
    ``path_off`` (F + 1,), ``vps`` (sum V, 3) float64 (row, col, heading_rad), ``vp_off`` (F + 1,),
    ``cost_m`` (F,) float64 (path length by the field's costs).
    """
    n_f = targets.shape[0]
    h, w = parent.shape
    path_off = np.zeros(n_f + 1, np.int64)
    vp_off = np.zeros(n_f + 1, np.int64)
    cost = np.zeros(n_f)
    back = np.empty((1024, 2), np.int32)  # the path being walked, end first
    paths = np.empty((4096, 2), np.int32)
    vps = np.empty((1024, 3))
    for f in range(n_f):
        tr, tc = targets[f, 0], targets[f, 1]
        p = 0
        idx = tr * w + tc
        while idx >= 0 and p <= h * w:  # as walk_back: parent pointers from the target to the start
            if p == back.shape[0]:
                grown = np.empty((2 * p, 2), np.int32)
                grown[:p] = back
                back = grown
            r = idx // w
            c = idx - r * w
            back[p, 0] = r
            back[p, 1] = c
            p += 1
            idx = parent[r, c]
        o = path_off[f]
        if o + p > paths.shape[0]:
            grown = np.empty((2 * (o + p), 2), np.int32)
            grown[:o] = paths[:o]
            paths = grown
        for i in range(p):
            paths[o + i, 0] = back[p - 1 - i, 0]
            paths[o + i, 1] = back[p - 1 - i, 1]
        path = paths[o:o + p]
        cost[f] = float(dist[tr, tc]) / STRAIGHT_COST * cell_m
        if from_end:
            vp = _viewpoints_from_end(back[:p], cell_m, stride_m, tangent_half_m)
        else:
            vp = _viewpoints_from_agent(path, cell_m, stride_m, tangent_half_m)
        v = vp.shape[0]
        if not end_known[f]:
            end_look[f] = end_heading(explored, path[p - 1, 0], path[p - 1, 1], end_k)
        if not math.isnan(end_look[f]):
            vp[v - 1, 2] = end_look[f]
        q = vp_off[f]
        if q + v > vps.shape[0]:
            grown3 = np.empty((2 * (q + v), 3))
            grown3[:q] = vps[:q]
            vps = grown3
        vps[q:q + v] = vp
        path_off[f + 1] = o + p
        vp_off[f + 1] = q + v
    paths = paths[:path_off[n_f]].copy()
    vps = vps[:vp_off[n_f]].copy()
    return paths, path_off, vps, vp_off, cost


@nb.njit(cache=True, nogil=True)
def cast_fan(explored, obstacles, r0f, c0f, heading, n_rays, start, step_rad, n_steps, vstamp, vid, pool, top):
    """Append the unknown cells the fan of ``n_rays`` rays from one viewpoint (cell r0f, c0f; rays at
    heading + start + k * step_rad, sampled every half cell for n_steps - 1 samples, through free and
    unknown cells, stopping at a known obstacle) sees to ``pool[top:]``, as flat indices, each cell
    once: a cell whose flat ``vstamp`` entry is ``vid`` is skipped, and a listed one gets it. Each
    cell a ray passes is read once: the half-cell samples fall twice in most cells, and the second
    read could change nothing. Returns (the new top, or -1 when the pool is full; the farthest
    distance, cells, any ray sampled)."""
    h, w = explored.shape
    r0 = r0f + 0.5
    c0 = c0f + 0.5
    n = top
    far = 0.0
    for k in range(n_rays):
        a = heading + start + k * step_rad
        dr = math.sin(a)
        dc = math.cos(a)
        last_r, last_c = -1, -1
        for s in range(1, n_steps):
            t = 0.5 * s
            if t > far:
                far = t
            r = int(math.floor(r0 + t * dr))
            c = int(math.floor(c0 + t * dc))
            if r == last_r and c == last_c:
                continue
            last_r, last_c = r, c
            if r < 0 or r >= h or c < 0 or c >= w:
                break
            if obstacles[r, c]:
                break
            if not explored[r, c]:
                j = r * w + c
                if vstamp[j] != vid:
                    vstamp[j] = vid
                    if n >= pool.shape[0]:
                        return -1, far
                    pool[n] = j
                    n += 1
    return n, far


@nb.njit(cache=True, nogil=True)
def path_gains_fast(explored, obstacles, viewpoints, offsets, half_fov_rad, step_rad, range_cells, stamp, stamp_id0):
    """G(f) (paper Eq. 9) for many frontiers in one call: distinct currently-unknown cells seen by fan
    rays from every viewpoint of each frontier's path.

    explored, obstacles: (H, W) bool; viewpoints: (V, 3) float (row, col, heading_rad) in these
    cells, frontier i owning ``viewpoints[offsets[i]:offsets[i + 1]]``; rays every ``step_rad`` over
    [-half_fov, +half_fov] out to ``range_cells``, sampled every half cell, pass free and unknown
    cells and stop at a known obstacle (`cast_fan`). stamp: (H, W) int32 scratch, C-contiguous;
    frontier i counts a cell once under stamp id ``stamp_id0 + i`` (fresh ids, so no clearing).
    Returns (F,) int64. (The explorer counts the same from its table of viewpoints, `_gain_table`.)
    """
    n_rays = int(math.floor(2.0 * half_fov_rad / step_rad + 1e-6)) + 1
    start = -0.5 * (n_rays - 1) * step_rad
    n_steps = int(range_cells * 2.0) + 1
    n_f = offsets.shape[0] - 1
    out = np.zeros(n_f, np.int64)
    flat = stamp.reshape(-1)
    scratch = np.empty(n_rays * n_steps, np.int32)  # a fan never lists more cells than it has samples
    for f in range(n_f):
        for v in range(offsets[f], offsets[f + 1]):
            # the frontier's stamp id as the fan's: only cells no earlier viewpoint of it saw are listed
            top, _ = cast_fan(explored, obstacles, viewpoints[v, 0], viewpoints[v, 1], viewpoints[v, 2], n_rays, start, step_rad,
                              n_steps, flat, stamp_id0 + f, scratch, 0)
            out[f] += top
    return out


@nb.njit(cache=True, nogil=True)
def disk_readout(value, confidence, targets, disk, use_median):
    """S(f) for each target: the max (or the median of the seen cells) of ``value`` within ``disk``.

    value, confidence: (N, N) float32 value map and its confidence (a cell with confidence > 0 has
    been seen; the median reads only those, as VLFM's pixel_value_within_radius reads only the
    cells its map holds a value for); targets: (F, 2) int64 global cells; disk: (2k+1, 2k+1) bool. The max readout reads every
    cell of the disk (unseen ones hold 0), as the paper's rule did. Returns (F,) float64 (0 where
    no cell qualifies).
    """
    n0, n1 = value.shape
    k = disk.shape[0] // 2
    out = np.zeros(targets.shape[0])
    buf = np.empty(disk.shape[0] * disk.shape[1], np.float32)
    for f in range(targets.shape[0]):
        r, c = targets[f, 0], targets[f, 1]
        m = 0
        best = -np.inf
        for i in range(max(r - k, 0), min(r + k + 1, n0)):
            for j in range(max(c - k, 0), min(c + k + 1, n1)):
                if not disk[i - r + k, j - c + k]:
                    continue
                x = value[i, j]
                if use_median:
                    if confidence[i, j] > 0:
                        buf[m] = x
                        m += 1
                else:
                    m += 1
                    if x > best:
                        best = x
        if m == 0:
            out[f] = 0.0
        elif use_median:
            out[f] = float(np.median(buf[:m]))
        else:
            out[f] = float(best)
    return out


@nb.njit(cache=True, nogil=True)
def block_minmax(value, confidence, block, br0, br1, bc0, bc1, bmin, bmax):
    """Min and max of ``value`` over the cells with confidence > 0, per block x block tile, for tiles
    [br0, br1) x [bc0, bc1); written to bmin, bmax ((nb, nb) float32; +inf / -inf where none).
    Read row by row across the tiles (a tile at a time, its rows a page apart, cost TLB misses)."""
    n0, n1 = value.shape
    c_lo, c_hi = bc0 * block, min(bc1 * block, n1)
    for bi in range(br0, br1):
        for bj in range(bc0, bc1):
            bmin[bi, bj] = np.inf
            bmax[bi, bj] = -np.inf
        for r in range(bi * block, min((bi + 1) * block, n0)):
            for c0 in range(c_lo, c_hi, block):
                bj = c0 // block
                lo, hi = bmin[bi, bj], bmax[bi, bj]
                for c in range(c0, min(c0 + block, c_hi)):
                    if confidence[r, c] > 0:
                        x = value[r, c]
                        if x < lo:
                            lo = x
                        if x > hi:
                            hi = x
                bmin[bi, bj] = lo
                bmax[bi, bj] = hi


@nb.njit(cache=True, nogil=True)
def piece_min_hypot(cells, starts, r, c):
    """(S,) float64: per piece, the smallest hypot(cell - (r, c)) over its cells; cells: (K, 2) int,
    piece i = rows ``starts[i]:starts[i + 1]`` (the last runs to the end). libm's hypot, as np.hypot."""
    n_s = starts.shape[0]
    out = np.empty(n_s, np.float64)
    for s in range(n_s):
        a = starts[s]
        b = starts[s + 1] if s + 1 < n_s else cells.shape[0]
        best = np.inf
        for i in range(a, b):
            d = math.hypot(float(cells[i, 0] - r), float(cells[i, 1] - c))
            if d < best:
                best = d
        out[s] = best
    return out

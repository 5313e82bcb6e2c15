"""Compiled grid loops of the maps, the explorer and the controller (numba, cached on disk).

These are the loops that have no vectorised form: ray marching through the grid and shortest paths.
Every kernel works on cell indices of the array it is given (a crop or the whole map); the caller
translates to global cells. Grids are indexed ``[row, col]``; a flat index is ``row * width + col``.
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

STRAIGHT_COST = 5
"""Cost of a 4-neighbour step in `shortest_paths` (a cell edge is 5 units)."""
DIAGONAL_COST = 7
"""Cost of a diagonal step (7 / 5 = 1.4, close to sqrt 2; keeps Dial's buckets small)."""


@nb.njit(cache=True, nogil=True)
def cast_cone(obstacles, start_rc, angles_rad, ranges_cells, heading_rad, half_fov_rad, min_conf, visible, conf):
    """March rays from ``start_rc`` and mark what the camera saw; rays stop after a known obstacle.

    obstacles: (H, W) bool window; start_rc: (2,) float, the camera in window cells (row, col);
    angles_rad: (R,) world ray angles (counter-clockwise from +x = +col); ranges_cells: (R,) float
    ray lengths in cells; visible: (H, W) bool out, set where a ray passed (the obstacle that stops a
    ray counts as seen); conf: (H, W) float32 out, the VLFM confidence of the ray's angle off the
    optical axis, cos^2(theta / half_fov * pi / 2) remapped to [min_conf, 1], max over rays.
    """
    h, w = obstacles.shape
    r0 = start_rc[0]
    c0 = start_rc[1]
    for k in range(angles_rad.shape[0]):
        a = angles_rad[k]
        dr = math.sin(a)
        dc = math.cos(a)
        off = a - heading_rad
        off = math.atan2(math.sin(off), math.cos(off))
        x = min(abs(off) / half_fov_rad, 1.0) * (math.pi / 2.0)
        cval = min_conf + (1.0 - min_conf) * math.cos(x) ** 2
        n = int(ranges_cells[k] * 2.0) + 1  # half-cell steps
        last_r = -1
        last_c = -1
        for s in range(n):
            t = 0.5 * s
            r = int(math.floor(r0 + t * dr))
            c = int(math.floor(c0 + t * dc))
            if r < 0 or r >= h or c < 0 or c >= w:
                break
            if r == last_r and c == last_c:
                continue
            last_r = r
            last_c = c
            visible[r, c] = True
            if cval > conf[r, c]:
                conf[r, c] = cval
            if obstacles[r, c]:
                break


@nb.njit(cache=True, nogil=True)
def shortest_paths(passable, start_r, start_c):
    """Dial's algorithm (a bucketed BFS) on an 8-connected grid from one start cell.

    passable: (H, W) bool; diagonal steps need both side cells passable (no corner cutting).
    Returns ``dist`` (H, W) int32 in units of cell / STRAIGHT_COST (-1 = unreached) and ``parent``
    (H, W) int32 flat index of the previous cell (-1 at the start and where unreached).
    """
    return _dial(passable, start_r, start_c, np.empty((0, 0), np.int32), 0, -1, 0)


@nb.njit(cache=True, nogil=True)
def shortest_paths_bounded(passable, start_r, start_c, labels, need, must, margin):
    """`shortest_paths` that stops early: once ``need`` distinct labels (and label ``must``, when >= 0)
    have a settled cell, it settles ``margin`` units further and stops.

    labels: (H, W) int32, -1 = no label, else 0 <= label < H * W. Cells beyond the stop are unreached
    (-1) in both outputs, so every reached cell has its exact distance and parent. Searches the whole
    grid when fewer labels are reachable.
    """
    return _dial(passable, start_r, start_c, labels, need, must, margin)


@nb.njit(cache=True, nogil=True)
def _dial(passable, start_r, start_c, labels, need, must, margin):
    """Dial's buckets, FIFO within each: cells are settled, and their neighbours relaxed, in the order the
    buckets received them. An interior cell's eight neighbours are written out in the fixed order up,
    down, left, right, then the diagonals (-1, -1), (-1, +1), (+1, -1), (+1, +1); cells on the grid's
    edge take the same order with bounds checks. The order decides which parent a tie keeps."""
    h, w = passable.shape
    p = np.ascontiguousarray(passable).reshape(-1)
    dist = np.full(h * w, -1, np.int32)
    parent = np.full(h * w, -1, np.int32)
    if not passable[start_r, start_c]:
        return dist.reshape(h, w), parent.reshape(h, w)
    bounded = labels.shape[0] == h and labels.shape[1] == w and need > 0
    lab = labels.reshape(-1) if bounded else np.empty(0, np.int32)
    seen = np.zeros(h * w if bounded else 0, np.bool_)
    found, must_found, stop_at = 0, must < 0, np.int64(-1)
    nb_buckets = DIAGONAL_COST + 1
    buckets = np.empty((nb_buckets, h * w + 1), np.int32)
    counts = np.zeros(nb_buckets, np.int64)
    dr8 = np.array([-1, 1, 0, 0, -1, -1, 1, 1])
    dc8 = np.array([0, 0, -1, 1, -1, 1, -1, 1])
    inv_w = 1.0 / w
    s0 = start_r * w + start_c
    dist[s0] = 0
    buckets[0, 0] = s0
    counts[0] = 1
    pending = 1
    d = 0
    while pending > 0:
        if stop_at >= 0 and d > stop_at:
            break
        b = d % nb_buckets
        d_s, d_d = np.int32(d + STRAIGHT_COST), np.int32(d + DIAGONAL_COST)
        b_s, b_d = (d + STRAIGHT_COST) % nb_buckets, (d + DIAGONAL_COST) % nb_buckets
        i = 0
        while i < counts[b]:
            idx = buckets[b, i]
            i += 1
            pending -= 1
            if dist[idx] != d:
                continue  # a stale entry: the cell was reached cheaper since
            if bounded and stop_at < 0:
                lb = lab[idx]
                if lb >= 0 and not seen[lb]:
                    seen[lb] = True
                    found += 1
                    if lb == must:
                        must_found = True
                    if found >= need and must_found:
                        stop_at = d + margin
            r = int(idx * inv_w)  # idx // w without an integer division, corrected to the exact quotient
            if r * w > idx:
                r -= 1
            elif (r + 1) * w <= idx:
                r += 1
            c = idx - r * w
            if r > 0 and r < h - 1 and c > 0 and c < w - 1:
                # the eight relaxations written out: a loop over k (a switch, or tuples of flags and offsets)
                # took 9 to 12 % longer, and a helper taking the arrays costs numba a reference count per call
                # (the search ran 3x slower)
                up, down, left, right = p[idx - w], p[idx + w], p[idx - 1], p[idx + 1]
                if up:
                    n = idx - w
                    if np.uint32(dist[n]) > np.uint32(d_s):  # -1 (unreached) reads as the largest
                        dist[n], parent[n] = d_s, idx
                        buckets[b_s, counts[b_s]] = n
                        counts[b_s] += 1
                        pending += 1
                if down:
                    n = idx + w
                    if np.uint32(dist[n]) > np.uint32(d_s):
                        dist[n], parent[n] = d_s, idx
                        buckets[b_s, counts[b_s]] = n
                        counts[b_s] += 1
                        pending += 1
                if left:
                    n = idx - 1
                    if np.uint32(dist[n]) > np.uint32(d_s):
                        dist[n], parent[n] = d_s, idx
                        buckets[b_s, counts[b_s]] = n
                        counts[b_s] += 1
                        pending += 1
                if right:
                    n = idx + 1
                    if np.uint32(dist[n]) > np.uint32(d_s):
                        dist[n], parent[n] = d_s, idx
                        buckets[b_s, counts[b_s]] = n
                        counts[b_s] += 1
                        pending += 1
                if up and left and p[idx - w - 1]:
                    n = idx - w - 1
                    if np.uint32(dist[n]) > np.uint32(d_d):
                        dist[n], parent[n] = d_d, idx
                        buckets[b_d, counts[b_d]] = n
                        counts[b_d] += 1
                        pending += 1
                if up and right and p[idx - w + 1]:
                    n = idx - w + 1
                    if np.uint32(dist[n]) > np.uint32(d_d):
                        dist[n], parent[n] = d_d, idx
                        buckets[b_d, counts[b_d]] = n
                        counts[b_d] += 1
                        pending += 1
                if down and left and p[idx + w - 1]:
                    n = idx + w - 1
                    if np.uint32(dist[n]) > np.uint32(d_d):
                        dist[n], parent[n] = d_d, idx
                        buckets[b_d, counts[b_d]] = n
                        counts[b_d] += 1
                        pending += 1
                if down and right and p[idx + w + 1]:
                    n = idx + w + 1
                    if np.uint32(dist[n]) > np.uint32(d_d):
                        dist[n], parent[n] = d_d, idx
                        buckets[b_d, counts[b_d]] = n
                        counts[b_d] += 1
                        pending += 1
                continue
            for k in range(8):
                nr = r + dr8[k]
                nc = c + dc8[k]
                if nr < 0 or nr >= h or nc < 0 or nc >= w:
                    continue
                n = nr * w + nc
                if not p[n] or (k >= 4 and not (p[r * w + nc] and p[nr * w + c])):  # no corner cutting
                    continue
                nd, nbk = (d_s, b_s) if k < 4 else (d_d, b_d)
                if np.uint32(dist[n]) > np.uint32(nd):
                    dist[n] = nd
                    parent[n] = idx
                    buckets[nbk, counts[nbk]] = n
                    counts[nbk] += 1
                    pending += 1
        counts[b] = 0
        d += 1
    if stop_at >= 0 and pending > 0:  # cells left in the buckets hold tentative distances: unreach them
        for b in range(nb_buckets):
            for i in range(counts[b]):
                idx = buckets[b, i]
                if dist[idx] > stop_at:
                    dist[idx] = -1
                    parent[idx] = -1
    return dist.reshape(h, w), parent.reshape(h, w)


@nb.njit(cache=True, nogil=True)
def walk_back(parent, target_r, target_c):
    """The path from the start of `shortest_paths` to a target: (P, 2) int32 (row, col), start first."""
    h, w = parent.shape
    n = 0
    idx = target_r * w + target_c
    while idx >= 0 and n <= h * w:
        n += 1
        idx = parent[idx // w, idx - (idx // w) * w]
    out = np.empty((n, 2), np.int32)
    idx = target_r * w + target_c
    for i in range(n - 1, -1, -1):
        r = idx // w
        c = idx - r * w
        out[i, 0] = r
        out[i, 1] = c
        idx = parent[r, c]
    return out


@nb.njit(cache=True, nogil=True)
def project_depth(depth, stride, fx, fy, cx, cy, R, t, floor_z, h_min, h_max, d_max, cell, half, origin_rc, obstacles, col_range):
    """Back-project strided depth pixels; mark obstacle cells and each column's floor-plane reach.

    depth: (H, W) float32 metres, 0 = invalid; R (3, 3), t (3,): world-from-camera; points with
    height over ``floor_z`` in [h_min, h_max] mark ``obstacles`` ((h, w) bool window whose cell
    (0, 0) is global ``origin_rc``; global cell = floor(xy / cell) + half). col_range: (W // stride
    rounded up,) float64 out, the largest horizontal distance of a valid point per strided column.
    """
    H, W = depth.shape
    oh, ow = obstacles.shape
    # row by row (the image's memory order); a column's farthest point from its largest squared
    # distance (the square root is monotone: the same value as the largest root). Each strided
    # column's normalised x is divided out once, not once per row, and the column counts up rather
    # than being j // stride (an integer division per pixel): the same values, a third of the time
    n_cols = min(col_range.shape[0], (W + stride - 1) // stride)  # (the columns an image W wide has)
    best2 = np.zeros(col_range.shape[0])
    xns = np.empty(n_cols)
    for k in range(n_cols):
        xns[k] = (k * stride - cx) / fx
    for i in range(0, H, stride):
        yn = (i - cy) / fy
        for k in range(n_cols):
            d = depth[i, k * stride]
            if not (d > 0.0 and d < d_max):
                continue
            xn = xns[k]
            px = xn * d
            py = yn * d
            wx = R[0, 0] * px + R[0, 1] * py + R[0, 2] * d
            wy = R[1, 0] * px + R[1, 1] * py + R[1, 2] * d
            wz = R[2, 0] * px + R[2, 1] * py + R[2, 2] * d + t[2]
            h2 = wx * wx + wy * wy
            if h2 > best2[k]:
                best2[k] = h2
            hgt = wz - floor_z
            if hgt >= h_min and hgt <= h_max:
                r = int(math.floor((wy + t[1]) / cell)) + half - origin_rc[0]
                c = int(math.floor((wx + t[0]) / cell)) + half - origin_rc[1]
                if r >= 0 and r < oh and c >= 0 and c < ow:
                    obstacles[r, c] = True
    for k in range(col_range.shape[0]):
        col_range[k] = math.sqrt(best2[k])


@nb.njit(cache=True, nogil=True)
def fuse_value_box(value, confidence, new_conf, score, min_conf):
    """VLFM's confidence-weighted fusion of one frame's score, in place; returns the half-open window
    box (r0, r1, c0, c1) of the cells it changed, all -1 when none.

    value, confidence: (h, w) float32 map windows; new_conf: (h, w) float32, this frame's confidence
    (0 outside the visible cone); score, min_conf: np.float32 (float32 throughout, bit for bit the
    numpy reference in tests/nav_maps/grids.py). New confidences below ``min_conf`` that are also
    below the stored one are dropped; then value <- (c_old v_old + c_new s) / (c_old + c_new) and
    confidence <- (c_old^2 + c_new^2) / (c_old + c_new)."""
    h, w = new_conf.shape
    br0, br1, bc0, bc1 = h, -1, w, -1
    for r in range(h):
        for c in range(w):
            cn = new_conf[r, c]
            co = confidence[r, c]
            if cn < min_conf and cn < co:
                continue
            if not cn > 0:
                continue
            denom = co + cn
            value[r, c] = (value[r, c] * co + score * cn) / denom
            confidence[r, c] = (co * co + cn * cn) / denom
            br0 = min(br0, r)
            br1 = max(br1, r + 1)
            bc0 = min(bc0, c)
            bc1 = max(bc1, c + 1)
    if br1 < 0:
        return -1, -1, -1, -1
    return br0, br1, bc0, bc1

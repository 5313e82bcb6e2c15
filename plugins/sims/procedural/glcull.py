"""Which triangles a level camera can see past the full-height walls: a conservative cull for the rasteriser.

A level camera (its image columns vertical, as ``level_camera_pose`` makes it) sees, in image column
u, only points of the vertical plane through the camera along that column's heading. Walls run from
floor to ceiling on the 1 m cell edges of the plan, with gaps at doors, so a column sees nothing of
the plan beyond the first wall its heading meets. `visible_cells` walks each column's heading across
the cells (a 2D DDA) until it crosses an edge where a wall covers the crossing; `select_triangles`
keeps every triangle whose footprint's cell box meets a visited cell. Everything a pixel centre can
hit is kept: a crossing counts as blocked only where walls cover the whole sixteenth of the edge it
falls in, lintels over doors block nothing, and furniture never blocks.
"""

from __future__ import annotations

import numpy as np
from numba import njit

SUBDIV = 16
"""Each 1 m edge is split into this many pieces, blocked only where walls cover the whole piece."""


def wall_blocks(walls_xy: np.ndarray, rows: int, cols: int) -> tuple[np.ndarray, np.ndarray]:
    """(vertical (rows, cols + 1, SUBDIV), horizontal (rows + 1, cols, SUBDIV)) bool: which pieces of each cell
    edge a full-height wall covers.

    walls_xy (N, 4) float: (x0, y0, x1, y1) footprints of the full-height wall slabs; a slab covers the
    edge line it lies on (one of its long faces is on the line, see ``house._walls``) or touches.
    """
    vert = np.zeros((rows, cols + 1, SUBDIV), bool)
    horiz = np.zeros((rows + 1, cols, SUBDIV), bool)
    eps = 1e-6
    for x0, y0, x1, y1 in np.asarray(walls_xy, float).reshape(-1, 4):
        if x1 - x0 < y1 - y0:  # along y: on the vertical edge line x = round(x)
            line = int(round(x0)) if abs(x0 - round(x0)) < abs(x1 - round(x1)) else int(round(x1))
            if not (0 <= line <= cols) or min(abs(x0 - line), abs(x1 - line)) > eps:
                continue
            a, b, grid, n = y0, y1, vert, rows
        else:
            line = int(round(y0)) if abs(y0 - round(y0)) < abs(y1 - round(y1)) else int(round(y1))
            if not (0 <= line <= rows) or min(abs(y0 - line), abs(y1 - line)) > eps:
                continue
            a, b, grid, n = x0, x1, horiz, cols
        # pieces [k, k + 1) / SUBDIV of the whole-edge coordinate that lie entirely inside [a, b]
        k0, k1 = int(np.ceil(a * SUBDIV - eps)), int(np.floor(b * SUBDIV + eps))
        for k in range(max(k0, 0), min(k1, n * SUBDIV)):
            cell, piece = divmod(k, SUBDIV)
            if grid is vert:
                vert[cell, line, piece] = True
            else:
                horiz[line, cell, piece] = True
    return vert, horiz


@njit(cache=True)
def visible_cells(ox, oy, dirs_xy, vert, horiz, mark):
    """Mark (rows, cols) uint8 ``mark`` with every cell one of the 2D rays from (ox, oy) along dirs_xy (N, 2)
    passes before it crosses a blocked piece of an edge or leaves the plan. ``mark`` is cleared first."""
    rows, cols = mark.shape
    sub = vert.shape[2]
    mark[:, :] = 0
    c0, r0 = int(np.floor(ox)), int(np.floor(oy))
    if r0 < 0 or c0 < 0 or r0 >= rows or c0 >= cols:
        return
    for i in range(dirs_xy.shape[0]):
        dx, dy = dirs_xy[i, 0], dirs_xy[i, 1]
        c, r = c0, r0
        step_c = 1 if dx > 0 else -1
        step_r = 1 if dy > 0 else -1
        # ray parameter of the next vertical / horizontal edge, and the step between edges
        tx = ((c + (1 if dx > 0 else 0)) - ox) / dx if dx != 0 else np.inf
        ty = ((r + (1 if dy > 0 else 0)) - oy) / dy if dy != 0 else np.inf
        dtx = abs(1.0 / dx) if dx != 0 else np.inf
        dty = abs(1.0 / dy) if dy != 0 else np.inf
        while True:
            mark[r, c] = 1
            if tx < ty:  # crosses the vertical edge x = c (+1)
                line = c + (1 if dx > 0 else 0)
                s = oy + tx * dy - r
                k = min(max(int(s * sub), 0), sub - 1)
                if vert[r, line, k]:
                    break
                c += step_c
                tx += dtx
            else:  # the horizontal edge y = r (+1) (a corner crossing goes this way: both of its pieces are checked)
                line = r + (1 if dy > 0 else 0)
                s = ox + ty * dx - c
                k = min(max(int(s * sub), 0), sub - 1)
                if horiz[line, c, k]:
                    break
                r += step_r
                ty += dty
            if r < 0 or c < 0 or r >= rows or c >= cols:
                break


@njit(cache=True)
def select_triangles(boxes, tex, mark, out, counts):
    """Write to ``out`` (3 T,) int32 the corner indices of each triangle whose cell box (T, 4) int32
    (c0, r0, c1, r1, inclusive, clipped to the plan) meets a marked cell; return how many indices.
    counts (K,): how many of them belong to each texture id of ``tex`` (T,) (grouped: in triangle order)."""
    counts[:] = 0
    n = 0
    for t in range(boxes.shape[0]):
        c0, r0, c1, r1 = boxes[t, 0], boxes[t, 1], boxes[t, 2], boxes[t, 3]
        hit = False
        for r in range(r0, r1 + 1):
            for c in range(c0, c1 + 1):
                if mark[r, c]:
                    hit = True
                    break
            if hit:
                break
        if hit:
            out[n], out[n + 1], out[n + 2] = 3 * t, 3 * t + 1, 3 * t + 2
            n += 3
            counts[tex[t]] += 3
    return n


def triangle_boxes(corners: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """(T, 4) int32 cell boxes (c0, r0, c1, r1) of (T, 3, 3) triangle corners, one cell wider on each side
    (a wall slab on an edge belongs to both cells), clipped to the plan."""
    lo, hi = corners[:, :, :2].min(1), corners[:, :, :2].max(1)
    c0 = np.clip(np.floor(lo[:, 0]) - 1, 0, cols - 1)
    r0 = np.clip(np.floor(lo[:, 1]) - 1, 0, rows - 1)
    c1 = np.clip(np.floor(hi[:, 0]) + 1, 0, cols - 1)
    r1 = np.clip(np.floor(hi[:, 1]) + 1, 0, rows - 1)
    return np.stack([c0, r0, c1, r1], 1).astype(np.int32)

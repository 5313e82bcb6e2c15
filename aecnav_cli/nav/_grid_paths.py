"""Shortest paths from the agent on the navigable map, shared by the explorer and the controller.

Both plan from the same cell on the same grid in one step; `paths_from` computes the shortest-path
field once per start cell and overlay while no explored or obstacle cell changes, and hands the same
result to the second caller and to the next step (a turn in place that revealed nothing).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from aecnav_cli.nav import _grid_kernels as K

START_SEARCH_M = 0.6
"""When the agent's own cell is not navigable, plans start from the nearest navigable cell this close."""


@dataclass
class PathField:
    """Shortest paths from one start cell over a crop of the grid (crop cells, global = crop + origin)."""

    origin: np.ndarray
    """(2,) int, global (row, col) of crop cell (0, 0)."""
    passable: np.ndarray
    """(h, w) bool, the grid searched (navigable minus any overlay)."""
    dist: np.ndarray
    """(h, w) int32, path length in cell / K.STRAIGHT_COST units, -1 = unreached."""
    parent: np.ndarray
    """(h, w) int32, flat index of the previous cell (-1 = none)."""
    start: np.ndarray
    """(2,) int, the crop cell the search started from."""
    complete: bool = True
    """False when the search stopped early (`paths_from`'s bound): cells beyond it read as unreached."""

    def length_m(self, rc: np.ndarray, cell_size: float) -> float:
        """Path length to crop cell rc, metres (inf when unreached)."""
        d = self.dist[int(rc[0]), int(rc[1])]
        return float(d) / K.STRAIGHT_COST * cell_size if d >= 0 else float("inf")

    def nearest_reached(self, rc: np.ndarray, radius_cells: int) -> np.ndarray | None:
        """`nearest_true` of the reached cells (crop cells), reading only the square around ``rc``."""
        h, w = self.dist.shape
        r, c = int(rc[0]), int(rc[1])
        r0, c0 = max(r - radius_cells, 0), max(c - radius_cells, 0)
        square = self.dist[r0:min(r + radius_cells + 1, h), c0:min(c + radius_cells + 1, w)] >= 0
        found = nearest_true(square, np.array([r - r0, c - c0]), radius_cells)
        return None if found is None else found + (r0, c0)

    def path_to(self, rc: np.ndarray) -> np.ndarray:
        """(P, 2) int64 global cells from the start to crop cell rc."""
        return K.walk_back(self.parent, int(rc[0]), int(rc[1])).astype(np.int64) + self.origin


def nearest_true(mask: np.ndarray, rc: np.ndarray, radius_cells: int) -> np.ndarray | None:
    """The True cell of ``mask`` nearest to ``rc`` within a square of half-side radius_cells, or None."""
    h, w = mask.shape
    r, c = int(rc[0]), int(rc[1])
    if 0 <= r < h and 0 <= c < w and mask[r, c]:
        return np.array([r, c])
    r0, r1, c0, c1 = max(r - radius_cells, 0), min(r + radius_cells + 1, h), max(c - radius_cells, 0), min(c + radius_cells + 1, w)
    if r0 >= r1 or c0 >= c1:
        return None
    rr, cc = np.nonzero(mask[r0:r1, c0:c1])
    if rr.size == 0:
        return None
    d2 = (rr + r0 - r) ** 2 + (cc + c0 - c) ** 2
    i = int(np.argmin(d2))
    return np.array([rr[i] + r0, cc[i] + c0])


def known_crop(maps) -> tuple[int, int, int, int]:
    """The bounding box of touched cells plus a one-cell margin, clipped: (r0, r1, c0, c1)."""
    n = maps.cfg.size_cells
    b = maps.bounds
    return max(b[0] - 1, 0), min(b[1] + 1, n), max(b[2] - 1, 0), min(b[3] + 1, n)


def paths_from(maps, agent_xy: np.ndarray, blocked: np.ndarray | None = None, bound: Callable[[], tuple | None] | None = None,
               need: np.ndarray | None = None) -> PathField | None:
    """Shortest paths on ``maps.navigable & ~blocked`` over the known crop from the agent's cell.

    agent_xy: (2,) world metres; blocked: optional (N, N) bool overlay. Returns None when no
    navigable cell lies within START_SEARCH_M of the agent. Cached on ``maps`` per start cell, crop and
    overlay until a map version changes an explored or obstacle cell (`TopDownMaps.touch`).

    bound: a function giving ``(labels, count, must, margin)`` of `K.shortest_paths_bounded` (labels on
    the crop), or None for the whole search; called only when a search runs, it stops the search early
    (the explorer's ``max_candidates``) and the field is then incomplete. A cached field
    serves every later bounded call on the same map, start and overlay (the explorer's next call, whose
    pursued frontier came from it). need: a global cell the caller will plan to; a cached incomplete
    field serves it only when it reached that cell, else the whole search runs. A complete field
    serves every caller.
    """
    r0, r1, c0, c1 = known_crop(maps)
    if maps.frames == 0 or r0 >= r1 or c0 >= c1:
        return None
    nav = maps.navigable[r0:r1, c0:c1]
    crop_blocked = None if blocked is None else blocked[r0:r1, c0:c1]
    if crop_blocked is not None and crop_blocked.any():
        nav = nav & ~crop_blocked
        blocked_key = crop_blocked.tobytes()
    else:
        nav = np.ascontiguousarray(nav)
        blocked_key = b""
    agent_rc = maps.world_to_cell(np.asarray(agent_xy, dtype=np.float64)) - (r0, c0)
    start = nearest_true(nav, agent_rc, int(round(START_SEARCH_M / maps.cfg.cell_size)))
    if start is None:
        return None
    key = ((r0, r1, c0, c1), int(start[0]), int(start[1]), blocked_key)  # touch() drops the cache on a change
    cached = getattr(maps, "_paths_cache", None)
    if cached is not None and cached[0] == key:
        field = cached[1]
        if field.complete or bound is not None or (need is not None and _reached(field, need)):
            return field
    stop = None if bound is None else bound()
    if stop is None:
        dist, parent = K.shortest_paths(nav, int(start[0]), int(start[1]))
    else:
        labels, count, must, margin = stop
        dist, parent = K.shortest_paths_bounded(nav, int(start[0]), int(start[1]), labels, int(count), int(must), int(margin))
    field = PathField(np.array([r0, c0]), nav, dist, parent, start, complete=stop is None)
    maps._paths_cache = (key, field)
    return field


def _reached(field: PathField, cell: np.ndarray) -> bool:
    """Whether the search of ``field`` reached global ``cell``."""
    r, c = int(cell[0]) - int(field.origin[0]), int(cell[1]) - int(field.origin[1])
    h, w = field.dist.shape
    return 0 <= r < h and 0 <= c < w and field.dist[r, c] >= 0

"""What the explorer keeps between calls so that its cost follows what changed.

Both read the maps' change logs (`TopDownMaps.change_log`, `value_log`): per map version, the box
of the cells it changed, () for none, None for unknown (a hand edit: everything is recomputed).
"""

from __future__ import annotations

import math

import numpy as np

from aecnav_cli.nav import _frontier_kernels as FK

G_TABLE_SLOTS = 1 << 16
"""Viewpoints the G table has slots for (a power of two; kept under 5/8 full)."""
G_TABLE_CELLS = 1 << 22
"""Unknown cells (int32 indices, 16 MB) the G table can hold over all its viewpoints."""
SPREAD_TILE = 32
"""Tile side, cells, of the per-tile value-map extremes that give the floored normalisation's range."""


def _changes_since(log: list, version: int | None) -> list | None:
    """The non-empty boxes of the log entries after ``version``; None when unknown (no version yet,
    a hand edit among them, or entries older than the log remembers)."""
    if version is None or not log or log[0][0] > version + 1:
        return None
    boxes = [box for v, box in log if v > version]
    if any(box is None for box in boxes):
        return None
    return [b for b in boxes if b]


class GainCache:
    """G(f) from a table of viewpoints (`FK.viewpoint_gains`): each viewpoint's fan is cast once, and
    its list of visible unknown cells is kept while no cell within the rays' reach of it changes.

    A frontier's G is the size of the union of its viewpoints' lists, so it equals a fresh cast of
    all of them. With the viewpoints counted back from the frontier end, a path's viewpoints stay
    where they were while its tail does, so after a step only the viewpoints near the agent (whose
    surroundings the frame changed) and those on the re-routed part of a path are cast.
    """

    def __init__(self, size_cells: int, slots: int = G_TABLE_SLOTS, cells: int = G_TABLE_CELLS) -> None:
        if slots < 16 or slots & (slots - 1):
            raise ValueError(f"slots must be a power of two of at least 16, not {slots}")
        self._keys = np.zeros((slots, 3), np.float64)
        self._state = np.zeros(slots, np.int8)
        self._boxes = np.zeros((slots, 4), np.int64)
        self._first = np.zeros(slots, np.int64)
        self._length = np.zeros(slots, np.int64)
        self._pool = np.zeros(cells, np.int32)
        self._counters = np.zeros(4, np.int64)  # pool top, slots in use, casts, hits
        self._vstamp = np.zeros(size_cells * size_cells, np.int32)
        self._vstamp_id = 0
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self._state.fill(0)
        self._counters[:2] = 0
        self._maps, self._version, self._rays = None, None, None

    @property
    def casts(self) -> int:
        """Viewpoint fans cast since the explorer was made."""
        return int(self._counters[2])

    def gains(self, maps, vps: np.ndarray, v_off: np.ndarray, cfg, cell_m: float, stamp: np.ndarray, next_stamp) -> np.ndarray:
        """(F,) int64 G of the frontiers owning ``vps[v_off[i]:v_off[i + 1]]`` ((V, 3) global).

        cfg: the ExploreConfig (ray settings); stamp, next_stamp: the explorer's scratch array and
        its id allocator (one id per frontier). Rays run on the whole map: beyond the crop is unknown.
        """
        rays = (math.radians(cfg.ray_fov_deg) / 2.0, math.radians(cfg.ray_step_deg), cfg.ray_range / cell_m)
        if rays != self._rays:
            self.reset()
            self._rays = rays
        self._expire(maps)
        n_v = len(vps)
        if self._vstamp_id + 3 * n_v + 1 >= np.iinfo(np.int32).max:  # at most three casts per viewpoint
            self._vstamp.fill(0)
            self._vstamp_id = 0
        n_f = len(v_off) - 1
        reach = int(math.ceil(rays[2])) + 2  # every ray sample lies within this of its viewpoint
        gains, casts = FK.viewpoint_gains(
            maps.explored, maps.obstacles, vps, np.asarray(v_off, np.int64), *rays, reach,
            stamp.reshape(-1), next_stamp(n_f), self._vstamp, self._vstamp_id + 1,
            self._keys, self._state, self._boxes, self._first, self._length, self._pool, self._counters,
        )
        self._vstamp_id += int(casts) + 1
        return gains

    def _expire(self, maps) -> None:
        """Drop the entries whose ray box meets a cell changed since the last call."""
        boxes = _changes_since(maps.change_log, self._version) if self._maps is maps else None
        if boxes is None:
            self._state.fill(0)
            self._counters[:2] = 0
        elif boxes:
            FK.expire_viewpoints(self._state, self._boxes, np.asarray(boxes, np.int64).reshape(-1, 4))
        self._maps, self._version = maps, maps.version


class SpreadTiles:
    """max - min of the value map over its seen cells (confidence > 0), from per-tile extremes of
    which only the tiles the value map changed in since the last call are recomputed."""

    def __init__(self, size_cells: int) -> None:
        nt = -(-size_cells // SPREAD_TILE)
        self._min = np.full((nt, nt), np.inf, np.float32)
        self._max = np.full((nt, nt), -np.inf, np.float32)
        self.reset()

    def reset(self) -> None:
        """Forget the maps (the next call reads every tile)."""
        self._maps, self._version = None, None

    def spread(self, maps) -> float:
        """The value map's spread over its seen cells now; 0 when none is seen."""
        b, nt = SPREAD_TILE, self._min.shape[0]
        boxes = _changes_since(maps.value_log, self._version) if self._maps is maps else None
        if boxes is None:
            FK.block_minmax(maps.value, maps.confidence, b, 0, nt, 0, nt, self._min, self._max)
        else:
            for box in boxes:
                FK.block_minmax(maps.value, maps.confidence, b, box[0] // b, -(-box[1] // b), box[2] // b, -(-box[3] // b),
                                self._min, self._max)
        self._maps, self._version = maps, maps.version
        lo, hi = self._min.min(), self._max.max()
        return float(hi - lo) if hi >= lo else 0.0

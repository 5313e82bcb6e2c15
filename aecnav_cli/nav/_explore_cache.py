"""What the explorer keeps between calls so that its cost follows what changed.

They read the maps' change logs (`TopDownMaps.change_log`, `reblock_log`, `value_log`): per map version, the box
of the cells it changed, () for none, None for unknown (a hand edit: everything is recomputed).
"""

from __future__ import annotations

import numpy as np

from aecnav_cli.nav import _frontier_kernels as FK

END_LOOK_CACHE_SIZE = 8192
"""Target cells whose end heading `EndLooks` remembers."""
SPREAD_TILE = 32
"""Tile side, cells, of the per-tile value-map extremes that give the floored normalisation's range."""


def changes_since(log: list, version: int | None) -> list | None:
    """The non-empty boxes of the log entries after ``version``; None when unknown (no version yet,
    a hand edit among them, or entries older than the log remembers)."""
    if version is None or not log or log[0][0] > version + 1:
        return None
    boxes = [box for v, box in log if v > version]
    if any(box is None for box in boxes):
        return None
    return [b for b in boxes if b]


class EndLooks:
    """The heading of each path's last viewpoint (`FK.end_heading`: the mean direction of the unknown
    cells within ``end_k`` of the target cell) by target cell, kept while no cell of that square
    changes. Only squares wholly inside the crop are kept: one cut by the crop's edge reads fewer
    cells than it will once the crop grows."""

    def __init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        self._cache: dict[tuple[int, int], float] = {}
        self._maps, self._version = None, None

    def lookup(self, maps, targets: np.ndarray, end_k: int) -> tuple[np.ndarray, np.ndarray]:
        """(known (F,) bool, heading (F,) float64, NaN for none) of the global target cells (F, 2)."""
        boxes = changes_since(maps.change_log, self._version) if self._maps is maps else None
        if boxes is None:
            self._cache.clear()
        elif boxes and self._cache:  # drop the headings whose square meets a changed box
            rc = np.array(list(self._cache), np.int64)
            b = np.asarray(boxes, np.int64)
            r, c = rc[:, :1], rc[:, 1:]
            hit = ((b[:, 0] < r + end_k + 1) & (r - end_k < b[:, 1]) & (b[:, 2] < c + end_k + 1) & (c - end_k < b[:, 3])).any(axis=1)
            if hit.any():
                self._cache = {k: v for k, v, h in zip(self._cache, self._cache.values(), hit.tolist()) if not h}
        self._maps, self._version = maps, maps.version
        known = np.zeros(len(targets), bool)
        look = np.full(len(targets), np.nan)
        for i, rc in enumerate(map(tuple, targets.tolist())):
            v = self._cache.get(rc)
            if v is not None:
                known[i], look[i] = True, v
        return known, look

    def store(self, targets: np.ndarray, known: np.ndarray, look: np.ndarray, crop: tuple[int, int, int, int], end_k: int) -> None:
        """Keep the headings just computed whose square lies inside ``crop`` (r0, r1, c0, c1)."""
        r0, r1, c0, c1 = crop
        for (r, c), k, v in zip(targets.tolist(), known.tolist(), look.tolist()):
            if not k and r0 <= r - end_k and r + end_k < r1 and c0 <= c - end_k and c + end_k < c1:
                self._cache[(r, c)] = v
        if len(self._cache) > END_LOOK_CACHE_SIZE:  # forget the oldest (dicts keep insertion order)
            for rc in list(self._cache)[: len(self._cache) - END_LOOK_CACHE_SIZE]:
                del self._cache[rc]


class SpreadTiles:
    """max - min of the value map over its seen cells (confidence > 0), from per-tile extremes of
    which only the tiles the value map changed in since the last call are recomputed (all the tiles
    of the touched cells when the changes are not known)."""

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
        boxes = changes_since(maps.value_log, self._version) if self._maps is maps else None
        if boxes is None:  # every tile of the touched cells (`TopDownMaps.bounds`): the others have seen nothing
            self._min.fill(np.inf)
            self._max.fill(-np.inf)
            r0, r1, c0, c1 = getattr(maps, "bounds", (0, maps.value.shape[0], 0, maps.value.shape[1]))
            FK.block_minmax(maps.value, maps.confidence, b, r0 // b, -(-r1 // b), c0 // b, -(-c1 // b), self._min, self._max)
        else:
            for box in boxes:
                FK.block_minmax(maps.value, maps.confidence, b, box[0] // b, -(-box[1] // b), box[2] // b, -(-box[3] // b),
                                self._min, self._max)
        self._maps, self._version = maps, maps.version
        lo, hi = self._min.min(), self._max.max()
        return float(hi - lo) if hi >= lo else 0.0

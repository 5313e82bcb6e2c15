"""The explorer's frontier pieces, and how far its path search must go under ``max_candidates``.

Frontier segments are the explored free cells 4-adjacent to an unknown pocket of at least
``min_pocket_area``, grouped 8-connected, of at least ``min_frontier_cells``; long ones are split
into pieces within ``segment_radius`` of their mean (as ApexNav/FUEL split them). The pieces are
kept until an explored or obstacle cell changes (`TopDownMaps.geometry_version`); the frontier cells
are then tested again only where the maps' change log says cells changed, and a segment whose cells
stay the same keeps its pieces. Under ``max_candidates`` only the pieces nearest by path are scored:
`FrontierPieces.bound` says where the path search may stop, and `nearest` picks them from its
result. Crop cells unless said otherwise.
"""

from __future__ import annotations

import numpy as np

from aecnav_cli.nav import _frontier_detect as FD
from aecnav_cli.nav import _frontier_split as FS
from aecnav_cli.nav import _frontier_kernels as FK
from aecnav_cli.nav import _grid_kernels as GK
from aecnav_cli.nav._explore_cache import changes_since
from aecnav_cli.nav.params import ExploreConfig, MapConfig

MATCH_RADIUS_M = 1.0
"""The previous frontier is the one with a cell within this distance of the previous target cell."""
NEAR_TARGET_M = 0.25
"""A segment with no reachable cell is driven to the reachable cell nearest its centre within this
(a frontier hugging a wall; small enough that a frontier behind a thin wall does not qualify)."""
BOUND_MARGIN_M = 2.0
"""Under ``max_candidates`` the path search goes this far past the last piece it needs, so that
those pieces' other cells (within 2 x segment_radius of each other) are reached too."""


def piece_distances_m(cells: np.ndarray, starts: np.ndarray, cell: np.ndarray, cell_size: float) -> np.ndarray:
    """(S,) metres from ``cell`` to the nearest cell of each piece; cells: (K, 2) int in the frame of
    ``cell``, starts: (S,) index of each piece's first cell. `Explorer._hysteresis` matches the
    pursued frontier by it, and the cap keeps that same frontier."""
    return FK.piece_min_hypot(cells, np.asarray(starts, np.int64), int(cell[0]), int(cell[1])) * cell_size


def _pursued_piece(cells: np.ndarray, offsets: np.ndarray, origin: tuple[int, int], pursued_cell: np.ndarray | None,
                   cell_size: float, among: np.ndarray | None = None) -> int:
    """The piece (of ``among``, default all) with a cell nearest global ``pursued_cell`` when that
    cell lies within MATCH_RADIUS_M (the first on ties, as `Explorer._hysteresis` matches), else -1."""
    if pursued_cell is None:
        return -1
    seg_d = piece_distances_m(cells, offsets[:-1], np.asarray(pursued_cell) - origin, cell_size)
    idx = np.arange(len(seg_d)) if among is None else among
    j = int(np.argmin(seg_d[idx]))
    return int(idx[j]) if seg_d[idx[j]] <= MATCH_RADIUS_M else -1


def nearest(idx: np.ndarray, cells: np.ndarray, offsets: np.ndarray, targets: np.ndarray, dist: np.ndarray,
            origin: tuple[int, int], count: int, pursued_cell: np.ndarray | None, cell_size: float) -> np.ndarray:
    """``count`` of the pieces ``idx`` (ascending), the nearest by path length to their targets
    (ties: the first), plus the one the hysteresis would match to the pursued target (global
    ``pursued_cell``), so the cap never makes the agent drop its frontier.

    targets: (S, 2) crop cells; dist: the path field's (h, w) int32 distances. Returns indices."""
    d = dist[targets[idx, 0], targets[idx, 1]]
    keep = idx[np.argsort(d, kind="stable")[:count]]
    j = _pursued_piece(cells, offsets, origin, pursued_cell, cell_size, among=idx)
    if j >= 0 and j not in keep:
        keep = np.append(keep, j)
    return np.sort(keep)


def _within(inner: tuple[int, int, int, int], outer: tuple[int, int, int, int]) -> bool:
    """Whether crop ``inner`` lies within crop ``outer`` ((r0, r1, c0, c1) each)."""
    return outer[0] <= inner[0] and inner[1] <= outer[1] and outer[2] <= inner[2] and inner[3] <= outer[3]


class FrontierPieces:
    """Detects and splits the frontier segments of the explorer, with the scratch arrays it floods."""

    def __init__(self, cfg: ExploreConfig, map_cfg: MapConfig):
        n = map_cfg.size_cells
        self.cfg, self.map_cfg = cfg, map_cfg
        self._mark = np.zeros((n, n), np.int32)  # pocket flood ids (FD.frontier_cells, FD.refresh_frontier_cells)
        self._index = np.full((n, n), -1, np.int32)  # frontier cell -> index scratch, kept all -1
        self._mark_next = 1
        self._memo = None  # ((geometry version, crop), pieces) of the last call
        self._front = None  # (maps, version, crop, (rows, cols) global, ring_ok): the frontier cells of the last detection
        self._last_split = None  # (max_r, the arguments of FS.split_pieces that describe the last call's segments)
        self.detections = 0
        """Detections from scratch (the others were refreshed from the change log); tests count them."""

    def reset(self) -> None:
        """Forget the kept pieces and frontier cells (a new episode)."""
        self._memo = None
        self._front = None

    def pieces(self, maps, expl: np.ndarray, crop: tuple[int, int, int, int]):
        """The frontier pieces on the crop: ``(cells, offsets)`` ((K, 2) and (S + 1,) int64, every
        segment split to within ``segment_radius``), or None when there is no frontier. Kept until an
        explored or obstacle cell changes, for the calls that plan again from a map that did not change."""
        version = getattr(maps, "geometry_version", None)
        key = None if version is None else (version, crop)
        if key is not None and self._memo is not None and self._memo[0] == key:
            return self._memo[1]
        cfg, cs = self.cfg, self.map_cfg.cell_size
        r0, r1, c0, c1 = crop
        obst = maps.obstacles[r0:r1, c0:c1]
        # Frontier cells: explored, not an obstacle, 4-adjacent to an unknown cell (of a big pocket),
        # tested again only where cells changed since the last call (else in one compiled pass);
        # pockets are flooded only as far as deciding "big" takes.
        min_pocket = cfg.min_pocket_area / cs**2
        fr, fc = self._frontier_cells(maps, expl, obst, crop, min_pocket)
        seg_cells, seg_off = FD.group_segments(fr, fc, c1 - c0, cfg.min_frontier_cells, self._index[r0:r1, c0:c1])
        if len(seg_off) < 2:
            self._memo = (key, None)
            return None
        max_r = cfg.segment_radius / cs
        whole = FD.segments_within(seg_cells, seg_off, max_r)
        if whole.all():
            cells, offsets = seg_cells, seg_off
        else:
            cells, offsets = self._split(seg_cells, seg_off, whole, (r0, c0), float(max_r))
        for arr in (cells, offsets):
            arr.flags.writeable = False
        self._memo = (key, (cells, offsets))
        return cells, offsets

    def _split(self, seg_cells: np.ndarray, seg_off: np.ndarray, whole: np.ndarray, origin: tuple[int, int], max_r: float):
        """`FS.split_pieces` of the segments (crop cells), reusing the pieces of the last call's segments
        whose cells did not change (kept in global cells, for this ``max_r``)."""
        last = self._last_split
        if last is None or last[0] != max_r:
            e2, e1 = np.zeros((0, 2), np.int64), np.zeros(1, np.int64)
            last = (max_r, np.zeros(0, np.int64), np.zeros(0, np.int64), e2, e1, e2, e1, e1)
        cells, offsets, seg_piece = FS.split_pieces(seg_cells, seg_off, whole, origin[0], origin[1], max_r, *last[1:])
        g = np.asarray(origin, np.int64)
        keys = FS.segment_keys(seg_cells, seg_off, origin[0], origin[1])
        order = np.argsort(keys, kind="stable")
        self._last_split = (max_r, keys[order], order, seg_cells + g, seg_off, cells + g, offsets, seg_piece)
        return cells, offsets

    def _frontier_cells(self, maps, expl: np.ndarray, obst: np.ndarray, crop: tuple[int, int, int, int], min_pocket: float):
        """The frontier cells of the crop, (F,) rows and cols in crop cells, raster order: from those of
        the last call and the boxes the maps' change log gave since (`FD.refresh_frontier_cells`)
        when it can, else detected whole. Kept (global) for the next call."""
        r0, r1, c0, c1 = crop
        mark = self._mark[r0:r1, c0:c1]
        last = self._front
        boxes = None
        if last is not None and last[0] is maps and (last[2] == crop or (last[4] and _within(last[2], crop))):
            boxes = changes_since(getattr(maps, "change_log", None), last[1])
        if boxes is None:
            cand_r, cand_c = FD.frontier_candidates(expl, obst)
            fr, fc, self._mark_next = FD.frontier_cells(expl, cand_r, cand_c, min_pocket, mark, self._mark_base())
            self.detections += 1
        else:
            grown = np.array([(max(b[0] - 1, r0), min(b[1] + 1, r1), max(b[2] - 1, c0), min(b[3] + 1, c1)) for b in boxes],
                             np.int64).reshape(-1, 4) - (r0, r0, c0, c0)
            grown = grown[(grown[:, 0] < grown[:, 1]) & (grown[:, 2] < grown[:, 3])]
            fr, fc, self._mark_next = FD.refresh_frontier_cells(
                expl, obst, last[3][0] - r0, last[3][1] - c0, grown, min_pocket, mark, self._mark_base(), self._index[r0:r1, c0:c1])
        # the crop may grow from this one only if its edge ring is all unknown and a big pocket (the refresh's premise)
        h, w = r1 - r0, c1 - c0
        ring_ok = (h >= 3 and w >= 3 and 2 * (h + w) - 4 >= min_pocket and not expl[0].any() and not expl[-1].any()
                   and not expl[:, 0].any() and not expl[:, -1].any())
        self._front = (maps, maps.version, crop, (fr + r0, fc + c0), ring_ok)
        return fr, fc

    def bound(self, maps, expl: np.ndarray, crop: tuple[int, int, int, int], pursued_cell: np.ndarray | None,
              blacklisted: int):
        """The stop of the path search under ``max_candidates`` (`paths_from`'s bound), or None when the
        whole search is needed (no more pieces than it would count).

        Each piece's cells, and for a piece with no navigable cell the square its target may fall back
        to, carry the piece's index; the search stops BOUND_MARGIN_M past the first cell of the
        max_candidates-th piece it reaches (plus one per blacklisted target, which may be among them),
        and not before the piece of the pursued target (global ``pursued_cell``) is reached."""
        pieces = self.pieces(maps, expl, crop)
        count = self.cfg.max_candidates + blacklisted
        if pieces is None or len(pieces[1]) - 1 <= count:
            return None  # too few pieces for the cap to bind: the whole search, which is what it would run
        cells, offsets = pieces
        r0, r1, c0, c1 = crop
        cs = self.map_cfg.cell_size
        labels = np.full((r1 - r0, c1 - c0), -1, np.int32)
        FD.label_pieces(cells, offsets, maps.navigable[r0:r1, c0:c1], int(round(NEAR_TARGET_M / cs)), labels)
        must = _pursued_piece(cells, offsets, (r0, c0), pursued_cell, cs)
        margin = int(round(BOUND_MARGIN_M / cs * GK.STRAIGHT_COST))
        return labels, count, must, margin

    def _mark_base(self) -> int:
        """The first flood id of this call; the mark scratch is cleared when the ids run out."""
        if self._mark_next >= np.iinfo(np.int32).max - self._mark.size:
            self._mark.fill(0)
            self._mark_next = 1
        return self._mark_next

"""Active evidence acquisition (paper Sec. III-C, Eq. 8-9): which frontier to explore next.

For every frontier segment f (explored free cells 4-adjacent to unknown cells, grouped 8-connected,
at least ``min_frontier_cells``, long ones split into pieces within ``segment_radius``): one
shortest-path search from the agent on the navigable grid gives the path pi(f); viewpoints every
``viewpoint_stride`` along it (counted back from its end) look along the path tangent (the last one,
at the end, toward nearby unknown cells); fan rays from each viewpoint give G(f), the number of
distinct unknown cells they would reveal; C(f) is the path length in metres and S(f) the value map read within ``semantic_radius``
of the frontier's target cell (``semantic_readout``: median of the seen cells as VLFM, or max).
U(f) = S~ + lambda_info G~ - lambda_dist C~, with G~ and C~ min-max normalised over the current
frontier set and S~ ``floored`` (its range floored at the value map's spread) or ``minmax``.
Rules the paper leaves open, each with a setting that turns it off: unknown pockets under
``min_pocket_area`` make no frontier; a frontier with G(f) = 0 is not a candidate
(``drop_zero_gain``); the choice is sticky (``switch_margin``, ``switch_calls``); a target the
agent stands on is blacklisted (``blacklist_reached``); targets that never get closer are given
up (``patience_calls``); only the ``max_candidates`` frontiers nearest by path are scored, plus the
one pursued, and the path search stops past them, so that the work stops growing with the number of
frontiers (0 scores every frontier). The frontier pieces and that stop are `_explore_pieces`'s; the
per-frontier work is compiled (`_frontier_detect`, `_frontier_split`, `_frontier_kernels`); each
viewpoint's rays are cast once and kept while nothing they read changed (`_gain_table`: viewpoints
are counted back from the frontier end, ``viewpoint_anchor``, so that they stay put as the agent
moves); the value map's spread and the end viewpoints' headings are kept where their cells did not
change (`_explore_cache`); the pieces are kept until an explored or obstacle cell changes, the
frontier cells are then tested again only near the changed cells, and a long segment keeps its
split while its cells stay the same; and after a frame that changed no explored or obstacle cell
from the same start cell, the frontiers, paths and viewpoints of the last call are reused whole
(only S and the choice are recomputed).
All work is done on the bounding box of known cells."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import partial

import numpy as np

from aecnav_cli.nav import _frontier_kernels as FK
from aecnav_cli.nav._explore_cache import EndLooks, SpreadTiles
from aecnav_cli.nav._explore_pieces import MATCH_RADIUS_M, NEAR_TARGET_M, FrontierPieces, nearest, piece_distances_m
from aecnav_cli.nav._gain_table import GainTable
from aecnav_cli.nav._grid_paths import known_crop, paths_from
from aecnav_cli.nav.maps import TopDownMaps, disk_kernel
from aecnav_cli.nav.params import ExploreConfig, MapConfig

REACHED_RADIUS_M = 0.3
"""An agent this close to the chosen target while the frontier persists blacklists that target."""
BLACKLIST_RADIUS_M = 0.5
"""Frontiers whose target cell lies this close to a blacklisted point are skipped."""
END_LOOK_RADIUS_M = 1.5
"""The last viewpoint faces the mean direction of the unknown cells within this distance."""
TANGENT_HALF_M = 0.25
"""The path tangent at a viewpoint is taken over this distance either side."""
SWITCH_CALLS = ExploreConfig.model_fields["switch_calls"].default
"""Default calls in a row on which another frontier must beat the current one by switch_margin to take over."""
PATIENCE_CALLS = ExploreConfig.model_fields["patience_calls"].default
"""Default: a target chosen this many times without its path getting 0.25 m shorter than its best is given up."""


@dataclass
class Frontier:
    """One scored frontier segment; cells in global (row, col)."""

    cells: np.ndarray
    """(K, 2) int, the segment's cells."""
    target_cell: np.ndarray
    """(2,) int, the navigable cell the agent drives to."""
    path_cells: np.ndarray
    """(P, 2) int, the shortest path from the agent to ``target_cell``, agent first."""
    viewpoints: np.ndarray
    """(V, 3) float (row, col, heading_rad), the viewpoints the information gain is computed from."""
    semantic: float = 0.0
    """S(f), best value-map value within semantic_radius."""
    info_gain: float = 0.0
    """G(f), distinct unknown cells visible from the viewpoints."""
    cost_m: float = 0.0
    """C(f), path length in metres."""
    utility: float = 0.0
    """U(f) (Eq. 8); for selection="nearest" it is -C~."""
    terms: dict = field(default_factory=dict)
    """The normalised terms S~, G~, C~."""


def minmax(x: np.ndarray) -> np.ndarray:
    """Min-max normalisation to [0, 1]; a constant vector normalises to 0."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return x
    lo, hi = x.min(), x.max()
    if hi - lo <= 1e-12 * max(1.0, abs(hi)):
        return np.zeros_like(x)
    return (x - lo) / (hi - lo)


def floored(x: np.ndarray, spread: float) -> np.ndarray:
    """(x - min x) / max(max x - min x, spread): min-max with the range floored at ``spread`` (the
    value map's contrast over its seen cells), so a weak spread of S over the frontiers stays weak
    instead of being stretched to [0, 1]. Equals `minmax` when the frontiers span at
    least ``spread``; zeros when both ranges vanish."""
    x = np.asarray(x, dtype=np.float64)
    if x.size == 0:
        return x
    lo = x.min()
    rng = max(float(x.max() - lo), float(spread))
    if rng <= 1e-12 * max(1.0, abs(float(x.max()))):
        return np.zeros_like(x)
    return (x - lo) / rng


def path_length_cells(path: np.ndarray) -> np.ndarray:
    """(P, 2) cells -> (P,) cumulative arc length in cells (0 at the first cell)."""
    if len(path) < 2:
        return np.zeros(len(path))
    step = np.hypot(*np.diff(path.astype(np.float64), axis=0).T)
    return np.concatenate([[0.0], np.cumsum(step)])


class Explorer:
    """Scores the current frontiers and picks the one to explore (Eq. 8)."""

    def __init__(self, cfg: ExploreConfig | None = None, map_cfg: MapConfig | None = None):
        self.cfg = cfg or ExploreConfig()
        self.map_cfg = map_cfg or MapConfig()
        n = self.map_cfg.size_cells
        self._stamp = np.zeros((n, n), np.int32)
        self._pieces = FrontierPieces(self.cfg, self.map_cfg)
        self._gains = GainTable(n)
        self._end_looks = EndLooks()
        self._spread = SpreadTiles(n)
        self._semantic_disk = disk_kernel(self.cfg.semantic_radius / self.map_cfg.cell_size).astype(bool)
        self.reset()

    def reset(self) -> None:
        """Forget the previous target and the blacklist (a new episode)."""
        self.frontiers: list[Frontier] = []
        self.current: Frontier | None = None
        self.blacklist: list[np.ndarray] = []
        self._pursuits: list[list] = []  # [target_cell, best cost_m so far, calls without progress]
        self._challenges = 0
        self.value_spread = 0.0
        """Spread of the value map over its seen cells at the last call (the floor of S~'s range)."""
        self._gains.reset()
        self._end_looks.reset()
        self._spread.reset()
        self._geometry = None  # (path field, blacklist, frontier geometry) of the last call
        self._pieces.reset()
        self._stamp_id = 0
        self._stamp.fill(0)

    def exclude(self, cell: np.ndarray) -> None:
        """Never again choose a frontier whose target cell is within BLACKLIST_RADIUS_M of ``cell``
        (global (row, col)); for example when the controller reports it unreachable."""
        self.blacklist.append(np.asarray(cell, dtype=np.int64).copy())
        if self.current is not None and np.hypot(*(self.current.target_cell - cell)) * self.map_cfg.cell_size < BLACKLIST_RADIUS_M:
            self.current = None

    # ---------------------------------------------------------------------------------------
    def best_frontier(
        self, maps: TopDownMaps, agent_xy: np.ndarray, agent_yaw_rad: float, blocked: np.ndarray | None = None
    ) -> Frontier | None:
        """Score all frontiers and return the chosen one, or None when no frontier is reachable.

        maps: the current maps; agent_xy: (2,) world metres; agent_yaw_rad: heading (unused by the
        score; kept for the interface); blocked: optional (N, N) bool of cells planning must avoid
        (the controller's overlay). ``self.frontiers`` holds every scored frontier afterwards.
        """
        found = self._best(maps, agent_xy, blocked)
        if found is None and blocked is not None and blocked.any():
            found = self._best(maps, agent_xy, None)  # the overlay may wall the agent in: ignore it
        return found

    def _best(self, maps: TopDownMaps, agent_xy: np.ndarray, blocked: np.ndarray | None) -> Frontier | None:
        cfg, cs = self.cfg, self.map_cfg.cell_size
        self.frontiers = []
        r0, r1, c0, c1 = known_crop(maps)
        expl = maps.explored[r0:r1, c0:c1]
        bound = None
        if cfg.max_candidates and maps.frames and r0 < r1 and c0 < c1:  # built only when a search runs
            bound = partial(self._pieces.bound, maps, expl, (r0, r1, c0, c1), self._pursued(), len(self.blacklist))
        field = paths_from(maps, agent_xy, blocked, bound=bound)
        if field is None:
            self.current = None
            return None
        blacklist_key = np.asarray(self.blacklist, np.int64).tobytes()
        if cfg.max_candidates and self.current is not None:
            blacklist_key += b"pursued" + self._pursued().tobytes()  # the capped set keeps the pursued frontier
        memo = self._geometry
        if memo is not None and memo[0] is field and memo[1] == blacklist_key:
            # the same path field (no explored or obstacle cell changed, same start): the same frontiers,
            # targets, paths and viewpoints as the last call; only S and the choice are new
            cells, offsets, targets, idx, paths, p_off, vps, v_off, costs = memo[2]
        else:
            self._geometry = None
            geometry = self._frontier_geometry(maps, field, expl, (r0, r1, c0, c1))
            if geometry is None:
                self.current = None
                return None
            self._geometry = (field, blacklist_key, geometry)  # the field is of one crop: its origin need not be kept
            cells, offsets, targets, idx, paths, p_off, vps, v_off, costs = geometry

        gains = self._gains.gains(maps, vps, v_off, maps.world_to_cell(np.asarray(agent_xy, np.float64)), cfg, cs, self._stamp, self._next_stamp)
        tg_g = targets[idx] + (r0, c0)
        sem = self.semantic_values(maps, tg_g)
        cands = []
        for j, i in enumerate(idx):
            cands.append(Frontier(
                cells[offsets[i]:offsets[i + 1]] + (r0, c0), tg_g[j], paths[p_off[j]:p_off[j + 1]],
                vps[v_off[j]:v_off[j + 1]], semantic=float(sem[j]), info_gain=float(gains[j]), cost_m=float(costs[j]),
            ))
        # A frontier whose path reveals no unknown cell is not worth the trip (by G's own measure).
        if cfg.drop_zero_gain:
            cands = [f for f in cands if f.info_gain > 0]
        if not cands:
            self.current = None
            return None
        if cfg.use_semantic and cfg.semantic_norm == "floored":
            self.value_spread = self._spread.spread(maps)
        self._score(cands)
        self.frontiers = cands
        chosen = max(cands, key=lambda f: f.utility)
        chosen = self._hysteresis(cands, chosen, maps, agent_xy)
        chosen = self._patience(cands, chosen)
        self.current = chosen
        return chosen

    def _frontier_geometry(self, maps: TopDownMaps, field, expl: np.ndarray, crop: tuple[int, int, int, int]):
        """Frontier segments, their targets, paths, viewpoints and path costs on the crop (crop cells),
        or None when no frontier is reachable: ``(cells, offsets, targets, idx, paths, p_off, vps, v_off,
        costs)`` with ``idx`` the segments kept (reachable, not blacklisted); paths and vps global."""
        cfg, cs = self.cfg, self.map_cfg.cell_size
        r0, r1, c0, c1 = crop
        dist, parent = field.dist, field.parent
        pieces = self._pieces.pieces(maps, expl, crop)
        if pieces is None:
            return None
        cells, offsets = pieces
        targets, ok = FK.segment_targets(cells, offsets, dist, int(round(NEAR_TARGET_M / cs)))
        if self.blacklist:
            tg = (targets + (r0, c0))[:, None, :] - np.asarray(self.blacklist)[None, :, :]
            ok &= ~(np.hypot(tg[..., 0], tg[..., 1]) * cs < BLACKLIST_RADIUS_M).any(axis=1)
        idx = np.flatnonzero(ok)
        if idx.size == 0:
            return None
        if 0 < cfg.max_candidates < idx.size:
            idx = nearest(idx, cells, offsets, targets, dist, (r0, c0), cfg.max_candidates, self._pursued(), cs)
        end_k = int(round(END_LOOK_RADIUS_M / cs))
        tg_g = targets[idx] + (r0, c0)
        known, look = self._end_looks.lookup(maps, tg_g, end_k)
        paths, p_off, vps, v_off, costs = FK.paths_and_viewpoints(
            parent, dist, targets[idx], expl, cs, cfg.viewpoint_stride, TANGENT_HALF_M, end_k,
            cfg.viewpoint_anchor == "frontier", known, look)
        self._end_looks.store(tg_g, known, look, crop, end_k)
        vps += (r0, c0, 0.0)
        paths += np.array([r0, c0], np.int32)
        out = (cells, offsets, targets, idx, paths, p_off, vps, v_off, costs)
        for arr in out:
            arr.flags.writeable = False  # kept for the next call: the frontiers get views of them
        return out

    def _pursued(self) -> np.ndarray | None:
        """The target cell (global) of the frontier being pursued, if any."""
        return None if self.current is None else self.current.target_cell

    def semantic_values(self, maps: TopDownMaps, targets: np.ndarray) -> np.ndarray:
        """S(f) of the frontiers whose target cells are ``targets`` ((F, 2) int global (row, col)): the
        value map read within ``semantic_radius`` (``semantic_readout``). Returns (F,) float64.

        The one place S comes from: a subclass that overrides it (benchmarks/semantic_headroom.py puts a
        perfect prior here) changes S everywhere the explorer uses it."""
        return FK.disk_readout(maps.value, maps.confidence, targets, self._semantic_disk, self.cfg.semantic_readout == "median")

    # ---------------------------------------------------------------------------------------
    def _score(self, cands: list[Frontier]) -> None:
        """Eq. 8 over the current set (or -C~ for the nearest-frontier baseline)."""
        cfg = self.cfg
        S = np.asarray([f.semantic for f in cands], dtype=np.float64)
        S = minmax(S) if cfg.semantic_norm == "minmax" else floored(S, self.value_spread)
        G = minmax([f.info_gain for f in cands])
        C = minmax([f.cost_m for f in cands])
        if cfg.selection == "nearest":
            U = -C
        else:
            U = cfg.lambda_info * G - cfg.lambda_dist * C
            if cfg.use_semantic:
                U = U + S
        for f, u, s, g, c in zip(cands, U, S, G, C):
            f.utility = float(u)
            f.terms = {"S": float(s), "G": float(g), "C": float(c)}

    def _next_stamp(self, count: int = 1) -> int:
        """The first of ``count`` fresh ids for the stamp scratch array (cleared on wrap-around)."""
        if self._stamp_id + count >= np.iinfo(np.int32).max - 1:
            self._stamp.fill(0)
            self._stamp_id = 0
        first = self._stamp_id + 1
        self._stamp_id += count
        return first

    def _patience(self, cands: list[Frontier], chosen: Frontier) -> Frontier:
        """Give up a target chosen PATIENCE_CALLS times without its path ever getting 0.25 m shorter
        than its best so far. Kept per target, so two targets the agent shuttles between both run
        out of patience."""
        if self.cfg.patience_calls == 0:
            return chosen
        cs = self.map_cfg.cell_size
        i = next((k for k, p in enumerate(self._pursuits) if np.hypot(*(chosen.target_cell - p[0])) * cs < MATCH_RADIUS_M), None)
        if i is None:
            self._pursuits.append([chosen.target_cell.copy(), chosen.cost_m, 0])
            del self._pursuits[:-8]  # a short memory of recent targets
            return chosen
        rec = self._pursuits[i]
        if chosen.cost_m < rec[1] - 0.25:
            rec[1:] = [chosen.cost_m, 0]
            return chosen
        rec[2] += 1
        if rec[2] < self.cfg.patience_calls:
            return chosen
        self.blacklist.append(chosen.target_cell.copy())
        del self._pursuits[i]
        others = [f for f in cands if f is not chosen]
        return max(others, key=lambda f: f.utility) if others else chosen

    def _hysteresis(self, cands: list[Frontier], best: Frontier, maps: TopDownMaps, agent_xy) -> Frontier:
        """Keep the previous frontier unless ``best`` beats it by switch_margin (SWITCH_CALLS calls in a
        row); blacklist a target the agent stands on while its frontier persists."""
        prev = self.current
        if prev is None:
            return best
        cs = self.map_cfg.cell_size
        # the frontier with a cell nearest the previous target (the first on ties), all in one pass
        sizes = np.array([len(f.cells) for f in cands])
        d = piece_distances_m(np.concatenate([f.cells for f in cands]), np.concatenate([[0], np.cumsum(sizes)[:-1]]),
                              prev.target_cell, cs)
        i = int(np.argmin(d))
        d_best, match = float(d[i]), cands[i]
        if d_best > MATCH_RADIUS_M:
            return best
        agent_rc = maps.world_to_cell(np.asarray(agent_xy, dtype=np.float64))
        if self.cfg.blacklist_reached and np.hypot(*(agent_rc - match.target_cell)) * cs < REACHED_RADIUS_M:
            # standing on the frontier and it is still there: it cannot be resolved from here
            self.blacklist.append(match.target_cell.copy())
            others = [f for f in cands if f is not match]
            return max(others, key=lambda f: f.utility) if others else match
        if self.cfg.switch_margin == 0 and self.cfg.switch_calls <= 1:
            return best  # hysteresis off: argmax U on every call
        if best is match or best.utility < match.utility + self.cfg.switch_margin:
            self._challenges = 0
            return match
        # The value map near the agent changes with every view, so normalised utilities swing from
        # frame to frame; a challenger must win by the margin on SWITCH_CALLS calls in a row.
        self._challenges += 1
        if self._challenges < self.cfg.switch_calls:
            return match
        self._challenges = 0
        return best

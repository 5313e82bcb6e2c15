"""The navigation grid of a house: collisions for the agent and geodesic distances.

Cell (row, col) covers x in [col * cell, (col + 1) * cell], y in [row * cell, (row + 1) * cell] of
the house frame (row grows with +y, as in the loop's maps). A cell is *free* when it lies inside the
house and no wall or furniture part between 5 cm and the agent's height stands on it; it is
*navigable* when it is free, farther than the agent radius from every non-free cell, and in the
largest connected navigable region (the agent's configuration space, like Habitat's navmesh).
"""

from __future__ import annotations

import heapq
import math

import cv2
import numpy as np
from numba import njit

from aecnav_plugins.sims.procedural.house import House

CLIMB_M = 0.05
"""Parts entirely below this height (rugs, floors) do not block the agent."""


# 16-connected moves (dr, dc) and, for knight moves, the two cells they pass through; 8-connected
# grids overestimate Euclidean lengths by up to 8 %, 16-connected ones by under 3 %.
_MOVES = np.array([(-1, -1), (-1, 0), (-1, 1), (0, -1), (0, 1), (1, -1), (1, 0), (1, 1),
                   (-2, -1), (-2, 1), (2, -1), (2, 1), (-1, -2), (1, -2), (-1, 2), (1, 2)], np.int64)


@njit(cache=True)
def _dijkstra(passable, sources, cell_m, moves):
    """16-connected multi-source Dijkstra; passable (H, W) bool, sources (K, 2) int -> (H, W) float32 metres (inf unreachable)."""
    h, w = passable.shape
    dist = np.full((h, w), np.inf, np.float32)
    heap = [(np.float32(0.0), np.int64(0))]
    heap.pop()
    for k in range(sources.shape[0]):
        r, c = sources[k, 0], sources[k, 1]
        if 0 <= r < h and 0 <= c < w and passable[r, c] and dist[r, c] > 0:
            dist[r, c] = 0.0
            heap.append((np.float32(0.0), np.int64(r * w + c)))
    heapq.heapify(heap)
    cost = np.empty(moves.shape[0], np.float32)
    for m in range(moves.shape[0]):
        cost[m] = cell_m * math.sqrt(moves[m, 0] ** 2 + moves[m, 1] ** 2)
    while len(heap) > 0:
        d, idx = heapq.heappop(heap)
        r, c = idx // w, idx % w
        if d > dist[r, c]:
            continue
        for m in range(moves.shape[0]):
            dr, dc = moves[m, 0], moves[m, 1]
            rr, cc = r + dr, c + dc
            if rr < 0 or cc < 0 or rr >= h or cc >= w or not passable[rr, cc]:
                continue
            if abs(dr) == 1 and abs(dc) == 1:
                if not (passable[r, cc] and passable[rr, c]):
                    continue  # no corner cutting
            elif abs(dr) + abs(dc) == 3:
                # a knight move passes through the two cells along its longer axis
                sr, sc = (dr // 2, dc) if abs(dr) == 2 else (dr, dc // 2)
                ar, ac = (dr // 2, 0) if abs(dr) == 2 else (0, dc // 2)
                if not (passable[r + sr, c + sc] and passable[r + ar, c + ac]):
                    continue
            nd = d + cost[m]
            if nd < dist[rr, cc]:
                dist[rr, cc] = nd
                heapq.heappush(heap, (nd, np.int64(rr * w + cc)))
    return dist


class NavGrid:
    """Occupancy, configuration space and geodesics of one house."""

    def __init__(self, house: House, cell_m: float = 0.05, agent_radius: float = 0.18, agent_height: float = 0.88):
        self.cell_m, self.agent_radius = float(cell_m), float(agent_radius)
        sx, sy = house.size_m
        self.shape = (int(math.ceil(sy / cell_m)), int(math.ceil(sx / cell_m)))
        rows = (np.arange(self.shape[0]) + 0.5) * cell_m
        cols = (np.arange(self.shape[1]) + 0.5) * cell_m
        rr, cc = np.meshgrid(rows, cols, indexing="ij")
        inside = house.room_at(np.stack([cc, rr], -1)) >= 0
        blocked = np.zeros(self.shape, np.uint8)
        parts = list(house.walls) + [p for i in house.instances for p in i.parts]
        for p in parts:
            z0, z1 = p.z_range
            if z1 <= CLIMB_M or z0 >= agent_height:
                continue
            poly = np.round(p.footprint_xy() / cell_m * 16 - 8).astype(np.int32)  # 4 fractional bits, cell centres
            cv2.fillPoly(blocked, [poly], 1, lineType=cv2.LINE_8, shift=4)
        self.free = inside & (blocked == 0)
        """(H, W) bool: inside the house and not under a blocking part."""
        from scipy import ndimage  # here: its import (half a second) is not paid by a process that builds no house

        clearance = ndimage.distance_transform_edt(self.free) * cell_m
        navigable = clearance > agent_radius
        labels, n = ndimage.label(navigable, structure=np.ones((3, 3)))
        if n == 0:
            raise ValueError("the house has no navigable floor")
        sizes = np.bincount(labels.ravel())[1:]
        self.navigable = labels == (1 + int(np.argmax(sizes)))
        """(H, W) bool: where the agent's centre may be (largest connected region)."""

    def to_cell(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) house-frame metres -> (..., 2) int (row, col); may be outside the grid."""
        xy = np.asarray(xy, float)
        return np.stack([np.floor(xy[..., 1] / self.cell_m), np.floor(xy[..., 0] / self.cell_m)], -1).astype(np.int64)

    def to_xy(self, rc: np.ndarray) -> np.ndarray:
        """(..., 2) int (row, col) -> (..., 2) metres of the cell centres."""
        rc = np.asarray(rc)
        return np.stack([(rc[..., 1] + 0.5) * self.cell_m, (rc[..., 0] + 0.5) * self.cell_m], -1)

    def is_navigable(self, xy: np.ndarray) -> np.ndarray:
        """(..., 2) metres -> (...) bool."""
        rc = self.to_cell(xy)
        ok = (rc[..., 0] >= 0) & (rc[..., 1] >= 0) & (rc[..., 0] < self.shape[0]) & (rc[..., 1] < self.shape[1])
        out = np.zeros(ok.shape, bool)
        out[ok] = self.navigable[rc[..., 0][ok], rc[..., 1][ok]]
        return out

    def segment_free(self, a_xy: np.ndarray, b_xy: np.ndarray, step_m: float | None = None) -> bool:
        """True when every sample of the straight segment a -> b (every half cell) is navigable."""
        step = step_m or self.cell_m / 2
        n = max(2, int(math.ceil(np.linalg.norm(np.asarray(b_xy) - a_xy) / step)) + 1)
        pts = np.linspace(a_xy, b_xy, n)
        return bool(np.all(self.is_navigable(pts)))

    def distance_field(self, source_cells: np.ndarray) -> np.ndarray:
        """Geodesic metres (16-connected Dijkstra, < 3 % over Euclidean) from the nearest of (K, 2) int source cells over navigable cells: (H, W) float32, inf unreachable."""
        src = np.asarray(source_cells, np.int64).reshape(-1, 2)
        if len(src) == 0:
            return np.full(self.shape, np.inf, np.float32)
        return _dijkstra(self.navigable, src, self.cell_m, _MOVES)

    def lookup(self, field: np.ndarray, xy: np.ndarray) -> float:
        """The field's value at the cell of point xy (inf outside the grid)."""
        r, c = self.to_cell(xy)
        if 0 <= r < self.shape[0] and 0 <= c < self.shape[1]:
            return float(field[r, c])
        return math.inf

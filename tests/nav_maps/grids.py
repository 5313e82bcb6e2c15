"""Hand-made grids and box rooms for the map, explorer and controller tests."""

from __future__ import annotations

import math

import numpy as np

from aecnav_cli.kinds import Action, CameraIntrinsics
from aecnav_cli.nav._grid_frames import pose_from_xy_yaw, render_depth
from aecnav_cli.nav.maps import TopDownMaps
from aecnav_cli.nav.params import MapConfig

CAMERA = CameraIntrinsics.from_hfov(160, 120, 79.0)
"""A small camera keeps the tests fast; the maps do not depend on the resolution."""


def box_room(half_x: float, half_y: float, t: float = 0.1, height: float = 2.6) -> np.ndarray:
    """(4, 6) boxes: the walls of a room whose inner faces are at |x| = half_x, |y| = half_y."""
    return np.array([
        (-half_x - t, half_x + t, -half_y - t, -half_y, 0, height),
        (-half_x - t, half_x + t, half_y, half_y + t, 0, height),
        (-half_x - t, -half_x, -half_y, half_y, 0, height),
        (half_x, half_x + t, -half_y, half_y, 0, height),
    ])


def spin_frames(boxes: np.ndarray, x: float, y: float, n: int = 12, yaw0: float = 0.0, camera=CAMERA):
    """(depth, pose) pairs of a camera turning in place in n equal steps."""
    out = []
    for k in range(n):
        T = pose_from_xy_yaw(x, y, yaw0 + 2 * math.pi * k / n)
        out.append((render_depth(boxes, camera, T), T))
    return out


def mapped(boxes: np.ndarray, frames, size_cells: int = 200, full_window: bool = False, camera=CAMERA) -> TopDownMaps:
    """TopDownMaps of a small grid (size_cells x 0.05 m) after integrating ``frames``."""
    maps = TopDownMaps(MapConfig(size_cells=size_cells))
    maps._full_window = full_window
    for depth, T in frames:
        maps.integrate(depth, camera, T, 0.3)
    return maps


def hand_maps(explored: np.ndarray, obstacles: np.ndarray) -> TopDownMaps:
    """TopDownMaps with hand-set explored / obstacle grids (square, any size) and its navigable map."""
    maps = TopDownMaps(MapConfig(size_cells=explored.shape[0]))
    maps.explored[:] = explored | obstacles
    maps.obstacles[:] = obstacles
    maps.navigable[:] = maps.recompute_navigable()
    n = explored.shape[0]
    maps.bounds = (0, n, 0, n)
    maps.frames = 1
    maps.touch()
    return maps


def step(xy: np.ndarray, yaw: float, action: Action, forward_m: float = 0.25, turn_deg: float = 30.0):
    """Ideal kinematics of one discrete action: the new (xy, yaw)."""
    if action == Action.TURN_LEFT:
        return xy, yaw + math.radians(turn_deg)
    if action == Action.TURN_RIGHT:
        return xy, yaw - math.radians(turn_deg)
    if action == Action.MOVE_FORWARD:
        return xy + forward_m * np.array([math.cos(yaw), math.sin(yaw)]), yaw
    return xy, yaw


# ---------------------------------------------------------------------------------------------
# numpy references of compiled kernels (the tests compare the kernels with them)


def split_segment(cells: np.ndarray, max_radius_cells: float) -> list[np.ndarray]:
    """Split a frontier segment in halves across its principal axis until every piece's cells lie
    within ``max_radius_cells`` of the piece's mean; cells: (K, 2) int -> list of (K_i, 2). The
    numpy code `_frontier_split.split_pieces` replaced, to the bit."""
    out, todo = [], [cells]
    while todo:
        c = todo.pop()
        mean = c.mean(axis=0)
        d = c - mean
        if len(c) < 4 or np.max(np.einsum("ij,ij->i", d, d)) <= max_radius_cells**2:
            out.append(c)
            continue
        axis = np.linalg.eigh(d.T @ d)[1][:, -1]
        side = d @ axis > 0
        todo += [c[side], c[~side]]
    return out


def split_compiled(cells: np.ndarray, max_radius_cells: float) -> list[np.ndarray]:
    """The explorer's compiled split of one segment (`FrontierPieces._split`, nothing to reuse)."""
    from aecnav_cli.nav import _frontier_detect as FD
    from aecnav_cli.nav._explore_pieces import FrontierPieces
    from aecnav_cli.nav.params import ExploreConfig

    cells = np.asarray(cells, np.int64)
    off = np.array([0, len(cells)], np.int64)
    whole = FD.segments_within(cells, off, max_radius_cells)
    got, offs = FrontierPieces(ExploreConfig(), MapConfig(size_cells=16))._split(cells, off, whole, (0, 0), float(max_radius_cells))
    return [got[offs[i]:offs[i + 1]] for i in range(len(offs) - 1)]


def fuse_value(value: np.ndarray, confidence: np.ndarray, new_conf: np.ndarray, score: float, min_conf: float) -> None:
    """VLFM's confidence-weighted fusion in numpy, in place: the code `_grid_kernels.fuse_value_box`
    replaced, to the bit."""
    new = np.where((new_conf < min_conf) & (new_conf < confidence), np.float32(0), new_conf)
    touched = new > 0
    if not touched.any():
        return
    c_old = confidence[touched]
    c_new = new[touched]
    denom = c_old + c_new
    value[touched] = (value[touched] * c_old + np.float32(score) * c_new) / denom
    confidence[touched] = (c_old * c_old + c_new * c_new) / denom


def dial_reference(passable: np.ndarray, start_r: int, start_c: int) -> tuple[np.ndarray, np.ndarray]:
    """`_grid_kernels.shortest_paths` in plain Python: Dial's buckets, FIFO within each, neighbours in the
    order up, down, left, right, (-1, -1), (-1, +1), (+1, -1), (+1, +1). The order decides which parent a
    tie keeps, so the compiled search must follow it to give the same parents."""
    from aecnav_cli.nav._grid_kernels import DIAGONAL_COST, STRAIGHT_COST

    h, w = passable.shape
    dist = np.full((h, w), -1, np.int32)
    parent = np.full((h, w), -1, np.int32)
    if not passable[start_r, start_c]:
        return dist, parent
    steps = [(-1, 0), (1, 0), (0, -1), (0, 1), (-1, -1), (-1, 1), (1, -1), (1, 1)]
    buckets: dict[int, list[tuple[int, int]]] = {0: [(start_r, start_c)]}
    dist[start_r, start_c] = 0
    d = 0
    while any(buckets.values()):
        for r, c in buckets.pop(d, []):
            if dist[r, c] != d:
                continue
            for k, (dr, dc) in enumerate(steps):
                nr, nc = r + dr, c + dc
                if not (0 <= nr < h and 0 <= nc < w) or not passable[nr, nc]:
                    continue
                if k >= 4 and not (passable[r, nc] and passable[nr, c]):
                    continue
                nd = d + (STRAIGHT_COST if k < 4 else DIAGONAL_COST)
                if dist[nr, nc] == -1 or nd < dist[nr, nc]:
                    dist[nr, nc], parent[nr, nc] = nd, r * w + c
                    buckets.setdefault(nd, []).append((nr, nc))
        d += 1
    return dist, parent

"""The top-down maps of the AECNav loop: obstacles, explored area, navigable area and the value map.

One grid of ``MapConfig.size_cells`` x ``size_cells`` cells of ``cell_size`` m, world (0, 0) at its
centre, cell ``(row, col)`` with ``col = floor(x / cell_size) + N // 2`` and
``row = floor(y / cell_size) + N // 2`` (row grows with world +y).

Each frame touches only the window of cells it can reach (a square of half-side ``depth_max`` around
the camera): obstacles from the depth points in the height band, the field-of-view cone ray-cast
from the camera and clipped by obstacles (that is the explored area and the set of cells the value
map fuses into), and the navigable map re-inflated in that window only.
"""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np

from aecnav_cli.kinds import CameraIntrinsics
from aecnav_cli.nav import _grid_kernels as K
from aecnav_cli.nav.params import MapConfig

VALUE_MIN_CONFIDENCE_IN_CONE = 0.25
"""VLFM's floor of the cone confidence: cos^2 falls to 0 at the FOV edge; it is remapped to [0.25, 1]."""
CHANGE_LOG_LENGTH = 64
"""Versions `TopDownMaps.change_log` remembers; a consumer further behind treats everything as changed."""
_GEOMETRY_VERSIONS = itertools.count(1)
START_FREE_RADIUS_M = 0.5
"""At the first frame a disk of this radius around the camera is free and explored: the camera sees
no floor that close, and planning must work from step 0."""


def world_to_cell(xy: np.ndarray, cell_size: float, size_cells: int) -> np.ndarray:
    """xy: (..., 2) float world metres -> (..., 2) int64 (row, col). Not clipped to the grid."""
    xy = np.asarray(xy, dtype=np.float64)
    half = size_cells // 2
    if xy.shape == (2,):  # one point (the agent, a goal): the same numbers without the array passes
        return np.array([math.floor(xy[1] / cell_size) + half, math.floor(xy[0] / cell_size) + half], np.int64)
    col = np.floor(xy[..., 0] / cell_size).astype(np.int64) + half
    row = np.floor(xy[..., 1] / cell_size).astype(np.int64) + half
    return np.stack([row, col], axis=-1)


def cell_to_world(rc: np.ndarray, cell_size: float, size_cells: int) -> np.ndarray:
    """rc: (..., 2) int (row, col) -> (..., 2) float (x, y) world metres of the cell centres."""
    rc = np.asarray(rc, dtype=np.float64)
    half = size_cells // 2
    x = (rc[..., 1] - half + 0.5) * cell_size
    y = (rc[..., 0] - half + 0.5) * cell_size
    return np.stack([x, y], axis=-1)


def disk_kernel(radius_cells: float) -> np.ndarray:
    """(2k+1, 2k+1) uint8 disk: cells whose centre lies within ``radius_cells`` of the centre."""
    k = int(math.floor(radius_cells))
    yy, xx = np.mgrid[-k : k + 1, -k : k + 1]
    return ((yy * yy + xx * xx) <= radius_cells * radius_cells + 1e-9).astype(np.uint8)


def _box_of(mask: np.ndarray, r0: int, c0: int) -> tuple:
    """The half-open global box (r0, r1, c0, c1) of a window's True cells (window origin r0, c0), () for none."""
    rows, cols = np.flatnonzero(mask.any(axis=1)), np.flatnonzero(mask.any(axis=0))
    if not rows.size:
        return ()
    return (r0 + int(rows[0]), r0 + int(rows[-1]) + 1, c0 + int(cols[0]), c0 + int(cols[-1]) + 1)


class TopDownMaps:
    """Obstacle, explored, navigable and value maps, updated incrementally frame by frame.

    Attributes (N = ``cfg.size_cells``):
        obstacles: (N, N) bool, a depth point in the height band fell in the cell.
        explored: (N, N) bool, the cell was inside a field-of-view cone (seen free or seen at all).
        navigable: (N, N) bool, explored, not an obstacle, no obstacle cell within ``agent_radius``
            plus half a cell (`inflation_radius_cells`) of the cell.
        value: (N, N) float32, the fused scene score (VLFM value map).
        confidence: (N, N) float32, its confidence.
        bounds: (row_min, row_max, col_min, col_max) of all touched cells, half-open
            (``a[r0:r1, c0:c1]`` is the touched box); (0, 0, 0, 0) before the first frame.
    Unknown cells are neither obstacle nor explored.
    """

    _full_window = False  # tests set True to compare the incremental update with whole-map passes

    def __init__(self, cfg: MapConfig | None = None):
        self.cfg = cfg or MapConfig()
        n = self.cfg.size_cells
        self.obstacles = np.zeros((n, n), bool)
        self.explored = np.zeros((n, n), bool)
        self.navigable = np.zeros((n, n), bool)
        self.value = np.zeros((n, n), np.float32)
        self.confidence = np.zeros((n, n), np.float32)
        # An obstacle cell's centre lies up to half a cell behind the surface that made it: inflate
        # by the radius plus half a cell so that a navigable cell's centre really clears the agent.
        self._inflate = disk_kernel(self.inflation_radius_cells)
        self.change_log: list[tuple[int, tuple[int, int, int, int] | None]] = []
        """(version, box) per recent version: the half-open (r0, r1, c0, c1) box of the cells whose
        explored or obstacle state that version changed, () for none, None for unknown (anything
        may have changed). Consumers (the explorer's G table) reuse what no box touched."""
        self.value_log: list[tuple[int, tuple[int, int, int, int] | None]] = []
        """(version, box) per recent version, as ``change_log`` but for the value and confidence maps."""
        self.reblock_log: list[tuple[int, np.ndarray | None]] = []
        """(version, cells) per recent version: the (K, 2) int64 global cells that were explored before
        the version and whose obstacle state it changed (None: not known; every cell of the version's
        ``change_log`` box may have). Elsewhere a version only turned unknown cells into explored ones
        (explored cells stay explored), which the G table tells apart from its lists of unknown cells."""
        self.reset()

    @property
    def inflation_radius_cells(self) -> float:
        """The inflation radius, cells: agent_radius / cell_size + 0.5."""
        return self.cfg.agent_radius / self.cfg.cell_size + 0.5

    @property
    def inflation_cells(self) -> int:
        """Half-size of the inflation disk, cells."""
        return self._inflate.shape[0] // 2

    def reset(self) -> None:
        """Forget everything (a new episode)."""
        for a in (self.obstacles, self.explored, self.navigable):
            a.fill(False)
        self.value.fill(0.0)
        self.confidence.fill(0.0)
        self.bounds = (0, 0, 0, 0)
        self.frames = 0
        self.touch()
        self.last_window: tuple[int, int, int, int] | None = None

    def touch(self, changed: tuple | None = None, value_changed: tuple | None = None, reblocked: np.ndarray | None = None) -> None:
        """Declare the maps changed (integrate does it; call it after editing the arrays by hand):
        cached shortest paths are recomputed. changed: the box of the cells whose explored or
        obstacle state changed ((r0, r1, c0, c1), () for none); value_changed: the same for the
        value and confidence maps; None, the default, says anything may have; reblocked: the (K, 2)
        global cells among ``changed`` that were explored before and changed their obstacle state
        (None, the default: any cell of ``changed``). The shortest paths from the agent are
        recomputed after any change of explored or obstacle cells (changed not ``()``); a frame that
        changed none keeps them (navigable follows from those two)."""
        self.version = getattr(self, "version", 0) + 1
        if changed != ():
            self._paths_cache = None
            self.geometry_version = next(_GEOMETRY_VERSIONS)
            """Changes with every version that changes an explored or obstacle cell (what frontiers and
            paths follow); unique across all maps of the process, so a cache keyed by it cannot mix two maps."""
        if changed == ():
            reblocked = np.zeros((0, 2), np.int64)
        for log, item in ((self.change_log, changed), (self.value_log, value_changed), (self.reblock_log, reblocked)):
            log.append((self.version, item))
            del log[:-CHANGE_LOG_LENGTH]

    # ---------------------------------------------------------------------------------------
    def world_to_cell(self, xy) -> np.ndarray:
        """xy: (..., 2) world metres -> (..., 2) int64 (row, col)."""
        return world_to_cell(xy, self.cfg.cell_size, self.cfg.size_cells)

    def cell_to_world(self, rc) -> np.ndarray:
        """rc: (..., 2) int (row, col) -> (..., 2) float world (x, y) of the cell centres."""
        return cell_to_world(rc, self.cfg.cell_size, self.cfg.size_cells)

    # ---------------------------------------------------------------------------------------
    def integrate(
        self, depth_m: np.ndarray, camera: CameraIntrinsics, pose_world_from_cam: np.ndarray, scene_score: float
    ) -> None:
        """Fuse one frame.

        depth_m: (H, W) float32 planar depth, metres, 0 = invalid; camera: its intrinsics (depth
        range included); pose_world_from_cam: (4, 4), OpenCV camera to world z-up; scene_score:
        sigma_scene of the frame, fused into the value map over the visible cone (NaN: skipped).
        """
        cfg = self.cfg
        n = cfg.size_cells
        depth_m = np.asarray(depth_m, dtype=np.float32)
        if depth_m.ndim != 2:
            raise ValueError(f"depth_m must be (H, W), got shape {depth_m.shape}")
        T = np.asarray(pose_world_from_cam, dtype=np.float64)
        if T.shape != (4, 4):
            raise ValueError(f"pose_world_from_cam must be (4, 4), got shape {T.shape}")
        R, t = T[:3, :3], T[:3, 3]
        cam_rc = (t[:2] / cfg.cell_size)[::-1] + n // 2  # fractional (row, col)
        reach = int(math.ceil(camera.depth_max_m / cfg.cell_size)) + 2
        cr, cc = int(math.floor(cam_rc[0])), int(math.floor(cam_rc[1]))
        if self._full_window:
            win = (0, n, 0, n)
        else:
            win = (max(cr - reach, 0), min(cr + reach + 1, n), max(cc - reach, 0), min(cc + reach + 1, n))
        r0, r1, c0, c1 = win
        if r0 >= r1 or c0 >= c1:
            return  # the camera left the grid
        obst = self.obstacles[r0:r1, c0:c1]
        expl = self.explored[r0:r1, c0:c1]
        obst_before, expl_before = obst.copy(), expl.copy()  # to tell consumers which cells changed

        if self.frames == 0:
            self._mark_disk(cam_rc, START_FREE_RADIUS_M, obstacle=False)
        self._mark_disk(cam_rc, cfg.agent_radius, obstacle=None)  # the agent stands here: seen

        # Back-project the strided depth pixels: obstacle cells, and per image column the farthest
        # valid point on the floor plane, which bounds that column's ray of the cone.
        s = max(cfg.depth_stride, 1)
        cols = np.arange(0, depth_m.shape[1], s)
        col_range_m = np.zeros(cols.size)
        K.project_depth(
            depth_m, s, camera.fx, camera.fy, camera.cx, camera.cy, np.ascontiguousarray(R), t,
            t[2] - cfg.camera_height, cfg.obstacle_min_height, cfg.obstacle_max_height, camera.depth_max_m,
            cfg.cell_size, n // 2, np.array([r0, c0]), obst, col_range_m,
        )
        ray_c = np.stack([(cols - camera.cx) / camera.fx, np.zeros(cols.size), np.ones(cols.size)], axis=-1)
        ray_w = ray_c @ R.T
        col_az = np.arctan2(ray_w[:, 1], ray_w[:, 0])
        fwd = R[:, 2]
        heading = math.atan2(fwd[1], fwd[0])
        rel = np.angle(np.exp(1j * (col_az - heading)))
        order = np.argsort(rel)
        rel, col_range_m = rel[order], col_range_m[order]
        max_cells = camera.depth_max_m / cfg.cell_size
        n_rays = int(math.ceil((rel[-1] - rel[0]) / (0.5 / max(max_cells, 1.0)))) + 1
        ray_rel = np.linspace(rel[0], rel[-1], n_rays)
        ray_range = np.minimum(np.interp(ray_rel, rel, col_range_m), camera.depth_max_m) / cfg.cell_size
        visible = np.zeros((r1 - r0, c1 - c0), bool)
        conf = np.zeros((r1 - r0, c1 - c0), np.float32)
        half_fov = math.radians(camera.hfov_deg) / 2.0
        start = np.array([cam_rc[0] - r0, cam_rc[1] - c0])
        K.cast_cone(obst, start, ray_rel + heading, ray_range, heading, half_fov, VALUE_MIN_CONFIDENCE_IN_CONE, visible, conf)
        expl |= visible
        value_box = ()
        if math.isfinite(scene_score):  # NaN: no score this frame (the encoder did not run)
            vb = K.fuse_value_box(self.value[r0:r1, c0:c1], self.confidence[r0:r1, c0:c1], conf, np.float32(scene_score),
                                  np.float32(cfg.value_min_confidence))
            value_box = () if vb[0] < 0 else (r0 + vb[0], r0 + vb[1], c0 + vb[2], c0 + vb[3])

        self._update_navigable(win)
        b = self.bounds
        self.bounds = win if self.frames == 0 else (min(b[0], r0), max(b[1], r1), min(b[2], c0), max(b[3], c1))
        self.last_window = win
        self.frames += 1
        flipped = obst != obst_before
        self.touch(_box_of(flipped | (expl != expl_before), r0, c0), value_box, np.argwhere(flipped & expl_before) + (r0, c0))

    # ---------------------------------------------------------------------------------------
    def _mark_disk(self, center_rc: np.ndarray, radius_m: float, obstacle: bool | None) -> None:
        """Mark a disk explored; ``obstacle=False`` also clears obstacles in it."""
        n = self.cfg.size_cells
        k = disk_kernel(radius_m / self.cfg.cell_size).astype(bool)
        h = k.shape[0] // 2
        cr, cc = int(math.floor(center_rc[0])), int(math.floor(center_rc[1]))
        r0, r1, c0, c1 = cr - h, cr + h + 1, cc - h, cc + h + 1
        kr0, kc0 = max(0, -r0), max(0, -c0)
        r0c, r1c, c0c, c1c = max(r0, 0), min(r1, n), max(c0, 0), min(c1, n)
        if r0c >= r1c or c0c >= c1c:
            return
        kk = k[kr0 : kr0 + r1c - r0c, kc0 : kc0 + c1c - c0c]
        self.explored[r0c:r1c, c0c:c1c] |= kk
        if obstacle is False:
            self.obstacles[r0c:r1c, c0c:c1c] &= ~kk

    def _update_navigable(self, win: tuple[int, int, int, int]) -> None:
        """Re-inflate obstacles around a changed window: navigable = explored & not near an obstacle."""
        n = self.cfg.size_cells
        k = self.inflation_cells
        r0, r1, c0, c1 = win
        # Cells within k of the window may change; their inflation needs obstacles within 2k.
        o0, o1, p0, p1 = max(r0 - k, 0), min(r1 + k, n), max(c0 - k, 0), min(c1 + k, n)
        e0, e1, f0, f1 = max(o0 - k, 0), min(o1 + k, n), max(p0 - k, 0), min(p1 + k, n)
        obst = self.obstacles[e0:e1, f0:f1].astype(np.uint8)
        near = cv2.dilate(obst, self._inflate, borderType=cv2.BORDER_CONSTANT, borderValue=0)
        near = near[o0 - e0 : o1 - e0, p0 - f0 : p1 - f0].astype(bool)
        self.navigable[o0:o1, p0:p1] = self.explored[o0:o1, p0:p1] & ~near

    def recompute_navigable(self) -> np.ndarray:
        """The navigable map from whole-map passes (a reference for tests; not used per step)."""
        near = cv2.dilate(self.obstacles.astype(np.uint8), self._inflate, borderType=cv2.BORDER_CONSTANT, borderValue=0)
        return self.explored & ~near.astype(bool)

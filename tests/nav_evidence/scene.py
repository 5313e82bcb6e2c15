"""Synthetic RGB-D frames for the evidence tests: axis-aligned boxes seen by a pinhole camera."""

from __future__ import annotations

import math

import numpy as np

from aecnav_cli.kinds import CameraIntrinsics, Detection, Observation

CAMERA = CameraIntrinsics.from_hfov(640, 480, 79.0)

# camera (OpenCV: x right, y down, z forward) -> world (z up) for a camera looking along world +x
_R_LOOK_X = np.array([[0.0, 0.0, 1.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])


def pose(x: float, y: float, yaw_rad: float = 0.0, height_m: float = 0.88) -> np.ndarray:
    """(4, 4) pose_world_from_cam of a level camera at (x, y, height) facing yaw (CCW from +x)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    T = np.eye(4)
    T[:3, :3] = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ _R_LOOK_X
    T[:3, 3] = (x, y, height_m)
    return T


def render(boxes: list[tuple[tuple, tuple]], T: np.ndarray, cam: CameraIntrinsics = CAMERA):
    """Ray-cast axis-aligned boxes ((xmin, ymin, zmin), (xmax, ymax, zmax)) in world metres.

    Returns depth_m (H, W) float32 (0 outside the depth range or where nothing is hit) and
    ids (H, W) int32 (1 + box index, 0 = nothing).
    """
    v, u = np.mgrid[0 : cam.height, 0 : cam.width].astype(np.float64)
    d_c = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones_like(u)], axis=-1)
    d_w = d_c @ T[:3, :3].T  # planar depth z_c = t because d_c.z = 1
    o = T[:3, 3]
    best = np.full(u.shape, np.inf)
    ids = np.zeros(u.shape, np.int32)
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / d_w
        for i, (lo, hi) in enumerate(boxes):
            t1 = (np.asarray(lo) - o) * inv
            t2 = (np.asarray(hi) - o) * inv
            t_near = np.nanmax(np.minimum(t1, t2), axis=-1)
            t_far = np.nanmin(np.maximum(t1, t2), axis=-1)
            hit = (t_far >= t_near) & (t_near > 0) & (t_near < best)
            best[hit] = t_near[hit]
            ids[hit] = i + 1
    depth = np.where(np.isfinite(best), best, 0.0)
    depth[(depth < cam.depth_min_m) | (depth > cam.depth_max_m)] = 0.0
    return depth.astype(np.float32), ids


def frame(boxes, T, cam: CameraIntrinsics = CAMERA):
    """An Observation of ``boxes`` from pose ``T`` and its instance-id image."""
    depth, ids = render(boxes, T, cam)
    rgb = np.zeros((cam.height, cam.width, 3), np.uint8)
    return Observation(rgb=rgb, depth_m=depth, camera=cam, pose_world_from_cam=T), ids


def det(ids: np.ndarray, box_id: int, s_g: float, s_conf: float = 0.0, label: str | None = None) -> Detection:
    """A detection whose mask is exactly box ``box_id`` (1-based) of the id image."""
    return Detection(mask=ids == box_id, goal_score=s_g, confuser_score=s_conf, confuser_label=label)


# a chair-sized box 3 m in front of a camera at the origin
CHAIR = ((2.8, -0.25, 0.0), (3.3, 0.25, 0.9))

"""Frames files (recorded depth + pose sequences) and a synthetic box-house camera walk.

A frames file is an ``.npz`` with:
    depth        (N, H, W) float32, planar depth in metres, 0 = invalid
    pose         (N, 4, 4) float, world-from-camera; camera OpenCV axes (x right, y down, z
                 forward), world z up, the floor at camera z minus the camera height
    fx, fy, cx, cy  scalars, pinhole intrinsics in pixels
    rgb          optional (N, H, W, 3) uint8
    scene_score  optional (N,) float, the encoder's scene score per frame (0 when absent; NaN = the
                 encoder did not run: the value map is left as it is)
    depth_min, depth_max  optional scalars, the sensor range in metres (0.5 and 5.0 when absent;
                 also read as depth_min_m, depth_max_m, the names `aecnav run --record-frames` writes)
    camera_height optional scalar, the camera's height over the floor in metres (0.88 when absent)
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import numba as nb
import numpy as np

from aecnav_cli.datasets.frames import level_camera_pose
from aecnav_cli.kinds import CameraIntrinsics


def load_frames(path: str | os.PathLike) -> dict:
    """Read and validate a frames file; a bad file raises ValueError with a one-line reason.

    Returns a dict with ``depth`` (N, H, W) float32, ``pose`` (N, 4, 4) float64, ``camera``
    (CameraIntrinsics), ``scene_score`` (N,) float64, and ``rgb`` (N, H, W, 3) uint8 or None.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"frames file {path} does not exist")
    try:
        z = np.load(path, allow_pickle=False)
    except Exception as e:  # noqa: BLE001 - any unreadable file is the same user error
        raise ValueError(f"frames file {path} is not a readable .npz ({type(e).__name__}: {e})") from None
    missing = [k for k in ("depth", "pose", "fx", "fy", "cx", "cy") if k not in z.files]
    if missing:
        raise ValueError(f"frames file {path} lacks {', '.join(missing)} (see the format in aecnav_cli/nav/_grid_frames.py)")
    depth = np.asarray(z["depth"], dtype=np.float32)
    pose = np.asarray(z["pose"], dtype=np.float64)
    if depth.ndim != 3 or depth.shape[0] == 0:
        raise ValueError(f"frames file {path}: depth must be (N, H, W) with N >= 1, got {depth.shape}")
    n, h, w = depth.shape
    if pose.shape != (n, 4, 4):
        raise ValueError(f"frames file {path}: pose must be ({n}, 4, 4) to match depth, got {pose.shape}")
    intr = {}
    for k in ("fx", "fy", "cx", "cy"):
        v = np.asarray(z[k])
        if v.size != 1 or not np.isfinite(v).all():
            raise ValueError(f"frames file {path}: {k} must be one finite number, got shape {v.shape}")
        intr[k] = float(v.reshape(-1)[0])
    if intr["fx"] <= 0 or intr["fy"] <= 0:
        raise ValueError(f"frames file {path}: fx and fy must be positive")
    rgb = None
    if "rgb" in z.files:
        rgb = np.asarray(z["rgb"])
        if rgb.shape != (n, h, w, 3) or rgb.dtype != np.uint8:
            raise ValueError(f"frames file {path}: rgb must be ({n}, {h}, {w}, 3) uint8, got {rgb.shape} {rgb.dtype}")
    score = np.zeros(n)
    if "scene_score" in z.files:
        score = np.asarray(z["scene_score"], dtype=np.float64).reshape(-1)
        if score.shape != (n,):
            raise ValueError(f"frames file {path}: scene_score must be ({n},), got {score.shape}")
    # depth_min / depth_max, or depth_min_m / depth_max_m as the episode runner's --record-frames writes
    dmin = next((float(z[k]) for k in ("depth_min", "depth_min_m") if k in z.files), 0.5)
    dmax = next((float(z[k]) for k in ("depth_max", "depth_max_m") if k in z.files), 5.0)
    if not (0 <= dmin < dmax):
        raise ValueError(f"frames file {path}: need 0 <= depth_min < depth_max, got {dmin}, {dmax}")
    cam_h = float(z["camera_height"]) if "camera_height" in z.files else 0.88
    camera = CameraIntrinsics(w, h, intr["fx"], intr["fy"], intr["cx"], intr["cy"], dmin, dmax)
    return {"depth": depth, "pose": pose, "camera": camera, "scene_score": score, "rgb": rgb, "camera_height": cam_h}


def save_frames(
    path: str | os.PathLike, depth, pose, camera: CameraIntrinsics, scene_score=None, rgb=None, camera_height: float = 0.88
) -> None:
    """Write a frames file atomically (a temporary file, then os.replace)."""
    path = Path(path)
    arrays = dict(
        depth=np.asarray(depth, np.float32), pose=np.asarray(pose, np.float64),
        fx=camera.fx, fy=camera.fy, cx=camera.cx, cy=camera.cy,
        depth_min=camera.depth_min_m, depth_max=camera.depth_max_m, camera_height=camera_height,
    )
    if scene_score is not None:
        arrays["scene_score"] = np.asarray(scene_score, np.float64)
    if rgb is not None:
        arrays["rgb"] = np.asarray(rgb, np.uint8)
    fd, tmp = tempfile.mkstemp(suffix=".npz", dir=path.parent or ".")
    os.close(fd)
    try:
        np.savez_compressed(tmp, **arrays)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)


# --------------------------------------------------------------------------------------------
# A synthetic box world
# --------------------------------------------------------------------------------------------


def pose_from_xy_yaw(x: float, y: float, yaw_rad: float, camera_height: float = 0.88) -> np.ndarray:
    """(4, 4) world-from-camera of a level camera at (x, y, camera_height) looking along yaw_rad."""
    return level_camera_pose(x, y, camera_height, yaw_rad)


def render_depth(boxes: np.ndarray, camera: CameraIntrinsics, pose: np.ndarray, ceiling_m: float = 2.6) -> np.ndarray:
    """Planar depth of a world of axis-aligned boxes over a floor at z = 0 and a ceiling.

    boxes: (B, 6) float (xmin, xmax, ymin, ymax, zmin, zmax) metres; pose: (4, 4) world-from-camera.
    Returns (H, W) float32 metres, 0 outside [depth_min, depth_max].
    """
    depth = _render(
        np.asarray(boxes, np.float64).reshape(-1, 6), np.asarray(pose, np.float64), camera.width, camera.height,
        camera.fx, camera.fy, camera.cx, camera.cy, float(ceiling_m),
    )
    depth[(depth < camera.depth_min_m) | (depth > camera.depth_max_m)] = 0.0
    return depth


@nb.njit(cache=True, nogil=True)
def _render(boxes, pose, width, height, fx, fy, cx, cy, ceiling_m):
    """Ray-box slab tests per pixel; with the camera ray's z = 1 the ray parameter is planar depth."""
    out = np.zeros((height, width), np.float32)
    o = pose[:3, 3]
    for v in range(height):
        for u in range(width):
            dc0, dc1 = (u - cx) / fx, (v - cy) / fy
            d = np.empty(3)
            for i in range(3):
                d[i] = pose[i, 0] * dc0 + pose[i, 1] * dc1 + pose[i, 2]
            best = np.inf
            if d[2] != 0.0:
                for pz in (0.0, ceiling_m):
                    t = (pz - o[2]) / d[2]
                    if 0.0 < t < best:
                        best = t
            for b in range(boxes.shape[0]):
                tmin, tmax = -np.inf, np.inf
                for i in range(3):
                    lo, hi = boxes[b, 2 * i], boxes[b, 2 * i + 1]
                    if d[i] == 0.0:
                        if o[i] < lo or o[i] > hi:
                            tmin = np.inf
                        continue
                    t1, t2 = (lo - o[i]) / d[i], (hi - o[i]) / d[i]
                    tmin = max(tmin, min(t1, t2))
                    tmax = min(tmax, max(t1, t2))
                if tmax >= tmin and 0.0 < tmin < best:
                    best = tmin
            out[v, u] = best if np.isfinite(best) else 0.0
    return out


def box_house() -> np.ndarray:
    """(B, 6) boxes of a made-up 10 m x 8 m house: outer walls, two inner walls with doors, furniture."""
    t, hgt = 0.1, 2.6
    walls = [
        (-5.0, 5.0, -4.0 - t, -4.0, 0, hgt), (-5.0, 5.0, 4.0, 4.0 + t, 0, hgt),  # south, north
        (-5.0 - t, -5.0, -4.0, 4.0, 0, hgt), (5.0, 5.0 + t, -4.0, 4.0, 0, hgt),  # west, east
        (0.0, t, -4.0, -0.5, 0, hgt), (0.0, t, 0.5, 4.0, 0, hgt),  # inner wall x = 0, door at |y| < 0.5
        (1.0, 5.0, 1.0, 1.0 + t, 0, hgt),  # splits the east half, door at x in (0.1, 1.0)
    ]
    furniture = [(-3.5, -2.5, 2.0, 3.0, 0, 0.75), (2.5, 3.3, -3.0, -2.2, 0, 0.45), (-1.5, -1.1, -1.5, -1.1, 0, 1.0)]
    return np.array(walls + furniture, dtype=np.float64)


def walk_poses(x: float, y: float, waypoints: list[tuple[float, float]], n_frames: int, *, reach_m: float = 0.3,
               cyclic: bool = True, clamp_step: bool = False) -> np.ndarray:
    """(N <= n_frames, 4, 4) poses of a camera that spins 12 x 30 deg at (x, y), then walks to each
    waypoint in turn with 0.25 m / 30 deg steps, turning while its heading is off by over 15 deg.

    A waypoint within ``reach_m`` is reached. cyclic: start the waypoints over after the last (else
    stop there). clamp_step: shorten a step that would pass the waypoint.
    """
    yaw, poses, wi = 0.0, [], 0
    for _ in range(12):
        poses.append(pose_from_xy_yaw(x, y, yaw))
        yaw += math.radians(30)
    while len(poses) < n_frames and (cyclic or wi < len(waypoints)):
        gx, gy = waypoints[wi % len(waypoints)]
        if math.hypot(gx - x, gy - y) < reach_m:
            wi += 1
            continue
        err = math.atan2(gy - y, gx - x) - yaw
        err = math.atan2(math.sin(err), math.cos(err))
        if abs(err) > math.radians(15):
            yaw += math.copysign(math.radians(30), err)
        else:
            step = min(0.25, math.hypot(gx - x, gy - y)) if clamp_step else 0.25
            x, y = x + step * math.cos(yaw), y + step * math.sin(yaw)
        poses.append(pose_from_xy_yaw(x, y, yaw))
    return np.array(poses[:n_frames])


def synthetic_walk(n_frames: int, width: int = 640, height: int = 480, hfov_deg: float = 79.0, seed: int = 0) -> dict:
    """A camera that spins 12 x 30 deg, then walks through `box_house` with 0.25 m / 30 deg steps.

    Returns the dict of `load_frames` (the scene score rises as the camera faces the far room).
    """
    rng = np.random.default_rng(seed)
    camera = CameraIntrinsics.from_hfov(width, height, hfov_deg)
    boxes = box_house()
    waypoints = [(-3.0, -2.5), (-1.0, 0.0), (0.5, 0.0), (0.5, 2.5), (3.5, 2.5), (0.6, 0.5), (3.5, -1.0), (-3.5, 0.5)]
    poses = walk_poses(-3.5, -3.0, waypoints, n_frames)
    depth = np.stack([render_depth(boxes, camera, p) for p in poses])
    fwd_x = poses[:, 0, 2]
    score = 0.15 + 0.1 * np.clip(fwd_x, 0, 1) + 0.01 * rng.standard_normal(len(poses))
    return {"depth": depth, "pose": poses, "camera": camera, "scene_score": score, "rgb": None, "camera_height": 0.88}

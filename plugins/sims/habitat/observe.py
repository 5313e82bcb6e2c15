"""habitat-sim sensor output -> AECNav ``Observation`` (and the semantic sensor -> ``Truth``).

- ``rgb``: habitat-sim gives (H, W, 4) uint8 RGBA; the alpha is dropped.
- ``depth``: habitat-sim gives raw planar z in metres (H, W) or (H, W, 1), 0 where nothing was hit.
  Clipped to [``depth_min``, ``depth_max``] as habitat-lab's depth sensor does before normalising
  (``np.clip(obs, min_depth, max_depth)``; we keep metres): a wall nearer than ``depth_min`` reads
  ``depth_min``, it does not vanish, and a pixel that hit nothing reads ``depth_min`` too, as there.
  Only non-finite readings become 0 (invalid).
- pose: the agent state (Habitat frame) goes through ``aecnav_cli.datasets.frames``: a level camera
  ``camera_height`` above the agent, in the *episode frame* of ``kinds.py`` (origin on the floor under
  the start, x along the start heading, z up): ``episode_from_world @ world_from_cam``.
- truth: the semantic sensor's per-pixel ids as ``instance_ids`` (int32; 0 = no instance), and for
  ``categories`` the scene's semantic object names, with the dataset's goal instances named by their
  goal category, so that the oracle backends and the runner's "saw the target" check speak the
  episode's vocabulary.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from aecnav_cli.datasets.frames import habitat_to_world, level_camera_pose, planar_pose, yaw_from_habitat_quat
from aecnav_cli.kinds import CameraIntrinsics, Observation, Truth

_INT32_MAX = np.iinfo(np.int32).max


def episode_from_world(start_position_h: Any, start_rotation_xyzw: Any) -> np.ndarray:
    """(4, 4) AECNav world (z up) -> episode frame, for an episode starting at this Habitat pose."""
    p = habitat_to_world(start_position_h)
    return np.linalg.inv(planar_pose(p[0], p[1], p[2], yaw_from_habitat_quat(start_rotation_xyzw)))


def camera_pose(position_h: Any, rotation_xyzw: Any, camera_height: float, ep_from_world: np.ndarray) -> np.ndarray:
    """(4, 4) pose_world_from_cam in the episode frame of a camera ``camera_height`` m above the agent."""
    p = habitat_to_world(position_h)
    return ep_from_world @ level_camera_pose(p[0], p[1], p[2] + camera_height, yaw_from_habitat_quat(rotation_xyzw))


def depth_metres(raw: Any, depth_min: float, depth_max: float) -> np.ndarray:
    """(H, W) float32 metres clipped to [depth_min, depth_max] as habitat-lab does; 0 = invalid (non-finite only)."""
    d = np.asarray(raw, dtype=np.float32)
    if d.ndim == 3:
        d = d[..., 0]
    return np.where(np.isfinite(d), np.clip(d, depth_min, depth_max), 0.0).astype(np.float32)


def semantic_categories(semantic_scene: Any) -> tuple[dict[int, str], dict[int, int]]:
    """``({semantic_id: category name}, {object id suffix: semantic_id})`` of a habitat-sim SemanticScene.

    Object ids look like ``"<prefix>_<n>"`` (HM3D) or ``"<n>"``; the dataset's goal ``object_id`` is
    that ``n``, while the sensor's pixels carry ``semantic_id``: the second map joins the two.
    """
    names: dict[int, str] = {}
    by_suffix: dict[int, int] = {}
    for obj in getattr(semantic_scene, "objects", None) or []:
        if obj is None:
            continue
        sem = int(getattr(obj, "semantic_id", -1))
        cat = getattr(obj, "category", None)
        name = cat.name() if cat is not None and hasattr(cat, "name") else ""
        if sem > 0 and name:
            names[sem] = str(name)
        tail = str(getattr(obj, "id", "")).rsplit("_", 1)[-1]
        if tail.isdigit() and sem >= 0:
            by_suffix[int(tail)] = sem
    return names, by_suffix


def to_observation(raw: dict, position_h: Any, rotation_xyzw: Any, camera: CameraIntrinsics, camera_height: float,
                   ep_from_world: np.ndarray, stamp_s: float, categories: dict[int, str] | None,
                   extra: dict[str, Any]) -> Observation:
    """One habitat-sim observation dict (``rgb``, ``depth``, optional ``semantic``) as an Observation."""
    rgb = np.ascontiguousarray(np.asarray(raw["rgb"])[..., :3], dtype=np.uint8)
    depth = depth_metres(raw["depth"], camera.depth_min_m, camera.depth_max_m)
    truth = None
    if "semantic" in raw and categories is not None:
        sem = np.asarray(raw["semantic"])
        if sem.ndim == 3:
            sem = sem[..., 0]
        ids = np.minimum(sem.astype(np.int64), _INT32_MAX).astype(np.int32)
        truth = Truth(ids, dict(categories), {**extra, "episode_from_world": ep_from_world.copy()})
    pose = camera_pose(position_h, rotation_xyzw, camera_height, ep_from_world)
    return Observation(rgb, depth, camera, pose, stamp_s, truth)

"""Synthetic observations with known ground truth for the oracle backends."""

from __future__ import annotations

import numpy as np

from aecnav_cli.kinds import CameraIntrinsics, Observation, Truth

CAM = CameraIntrinsics.from_hfov(160, 120, 79.0)


def frame(objects: list[tuple[str, tuple[int, int, int, int], float]], room_type: str = "living_room",
          background_depth: float = 4.0) -> Observation:
    """objects: (category, (row0, row1, col0, col1), depth m); instance ids 1.. in order; one room in view."""
    ids = np.zeros((CAM.height, CAM.width), np.int32)
    depth = np.full((CAM.height, CAM.width), background_depth, np.float32)
    cats = {}
    for k, (cat, (r0, r1, c0, c1), d) in enumerate(objects, start=1):
        ids[r0:r1, c0:c1] = k
        depth[r0:r1, c0:c1] = d
        cats[k] = cat
    rooms = np.zeros((CAM.height, CAM.width), np.int16)
    truth = Truth(ids, cats, {"room_ids": rooms, "room_types": {0: room_type}})
    return Observation(np.zeros((CAM.height, CAM.width, 3), np.uint8), depth, CAM, np.eye(4), 0.0, truth)


CENTRE = (40, 80, 60, 100)
"""A 40 x 40 px box in the middle of a 160 x 120 frame."""

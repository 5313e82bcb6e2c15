"""Stand-ins for the agent test: a box room rendered by ray casting, and oracle-like encoder/detector
fakes that read the world's instance image (as the oracle backends read truth; the agent never does)."""

from __future__ import annotations

import math

import numpy as np

from aecnav_cli.kinds import Action, CameraIntrinsics, Detection, Detector, Encoder, Features, Observation

from .scene import pose, render

SMALL_CAMERA = CameraIntrinsics.from_hfov(160, 120, 79.0)
AGENT_RADIUS_M = 0.18


def room(size_m: float = 6.0, wall_h: float = 2.5) -> list[tuple[tuple, tuple]]:
    """Floor and four walls of a square room centred on the origin."""
    h = size_m / 2
    return [
        ((-h, -h, -0.5), (h, h, 0.0)),  # floor
        ((-h - 0.1, -h, 0.0), (-h, h, wall_h)),
        ((h, -h, 0.0), (h + 0.1, h, wall_h)),
        ((-h, -h - 0.1, 0.0), (h, -h, wall_h)),
        ((-h, h, 0.0), (h, h + 0.1, wall_h)),
    ]


class BoxWorld:
    """A level camera 0.88 m over the floor that turns 30 deg and moves 0.25 m, with box collisions."""

    def __init__(self, objects: dict[str, tuple[tuple, tuple]], start_xy=(0.0, 0.0), start_yaw=0.0):
        self.objects = objects
        self.boxes = room() + list(objects.values())
        self.first_object_id = len(room()) + 1  # 1-based ids of render()
        self.xy = np.array(start_xy, float)
        self.yaw = float(start_yaw)
        self.ids = None
        self.stopped = False

    def object_id(self, name: str) -> int:
        return self.first_object_id + list(self.objects).index(name)

    def observe(self) -> Observation:
        T = pose(self.xy[0], self.xy[1], self.yaw)
        depth, self.ids = render(self.boxes, T, SMALL_CAMERA)
        rgb = np.zeros((SMALL_CAMERA.height, SMALL_CAMERA.width, 3), np.uint8)
        return Observation(rgb=rgb, depth_m=depth, camera=SMALL_CAMERA, pose_world_from_cam=T)

    def _free(self, xy: np.ndarray) -> bool:
        for lo, hi in self.boxes[1:]:
            d = np.maximum(0.0, np.maximum(np.array(lo[:2]) - xy, xy - np.array(hi[:2])))
            if np.hypot(*d) < AGENT_RADIUS_M:
                return False
        return True

    def act(self, action: Action) -> Observation:
        if action == Action.STOP:
            self.stopped = True
        elif action == Action.TURN_LEFT:
            self.yaw += math.radians(30)
        elif action == Action.TURN_RIGHT:
            self.yaw -= math.radians(30)
        else:
            new = self.xy + 0.25 * np.array([math.cos(self.yaw), math.sin(self.yaw)])
            if self._free(new):
                self.xy = new
        return self.observe()

    def distance_to(self, name: str) -> float:
        lo, hi = self.objects[name]
        d = np.maximum(0.0, np.maximum(np.array(lo[:2]) - self.xy, self.xy - np.array(hi[:2])))
        return float(np.hypot(*d))


class FakeEncoder(Encoder):
    """Patch score 0.3 when the goal object fills some pixels, else 0.01 (the gate stays shut)."""

    def __init__(self, world: BoxWorld, scores: dict[str, float]):
        self.world, self.scores = world, scores
        self.reset_args = None

    def reset(self, goal, confusers, seed):
        self.reset_args = (goal, list(confusers), seed)

    def encode(self, obs):
        visible = [n for n in self.world.objects if (self.world.ids == self.world.object_id(n)).sum() > 20]
        patch = 0.3 if visible else 0.01
        return Features(scene_score=0.2 if visible else 0.1, patch_scores=np.full((4, 4), patch, np.float32))


class FakeDetector(Detector):
    """One detection per visible object, with the (s_g, s_conf) given per object name."""

    def __init__(self, world: BoxWorld, scores: dict[str, tuple[float, float]]):
        self.world, self.scores = world, scores
        self.calls = 0
        self.reset_args = None

    def reset(self, goal, confusers, seed):
        self.reset_args = (goal, list(confusers), seed)

    def detect(self, obs, features):
        self.calls += 1
        out = []
        for name, (s_g, s_conf) in self.scores.items():
            mask = self.world.ids == self.world.object_id(name)
            if mask.sum() > 20:
                out.append(Detection(mask=mask, goal_score=s_g, confuser_score=s_conf, confuser_label="sofa"))
        return out

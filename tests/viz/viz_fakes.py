"""A hand-built agent state for the recording tests: known cells, clusters and a known trajectory.

Grid: 100 x 100 cells of 0.1 m (world (0, 0) = cell (50, 50)). Explored: rows/cols 30..69; one
obstacle wall on row 40, cols 45..54; a goal cluster (belief +2) at cell (60, 60); a rejected
cluster (belief -2) at cell (35, 62); one frontier along col 69; the agent walks from (0, 0) along +x.
"""

from __future__ import annotations

import math
from collections import deque
from types import SimpleNamespace

import numpy as np

from aecnav_cli.kinds import Action, CameraIntrinsics, Detection, Features, Observation
from aecnav_cli.nav.evidence import Cluster
from aecnav_cli.nav.explore import Frontier
from aecnav_cli.nav.maps import TopDownMaps
from aecnav_cli.nav.params import EvidenceConfig, ExploreConfig, GateConfig, MapConfig

MAP_CFG = MapConfig(size_cells=100, cell_size=0.1)
GOAL_CELL = (60, 60)
REJECTED_CELL = (35, 62)
OBSTACLE_CELL = (40, 50)
START_XY = (0.0, 0.0)
BOUNDS = (30, 70, 30, 70)
CAMERA = CameraIntrinsics.from_hfov(160, 120, 79.0)


def pose_from_xy_yaw(xy, yaw: float, z: float = 0.88) -> np.ndarray:
    """(4, 4) pose_world_from_cam of a level camera at ``xy`` looking along ``yaw``."""
    fwd = np.array([math.cos(yaw), math.sin(yaw), 0.0])
    right = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    down = np.array([0.0, 0.0, -1.0])
    T = np.eye(4)
    T[:3, :3] = np.column_stack([right, down, fwd])
    T[:3, 3] = [xy[0], xy[1], z]
    return T


def cell_centre_xy(rc) -> np.ndarray:
    return np.array([(rc[1] - 50 + 0.5) * 0.1, (rc[0] - 50 + 0.5) * 0.1])


def make_obs(step: int) -> Observation:
    """A frame at step ``step``: the agent at (0.1 * step, 0), facing +x."""
    rng = np.random.default_rng(step)
    rgb = np.zeros((CAMERA.height, CAMERA.width, 3), np.uint8)
    rgb[..., 0] = np.linspace(40, 200, CAMERA.width, dtype=np.uint8)[None, :]
    rgb[..., 1] = np.linspace(30, 160, CAMERA.height, dtype=np.uint8)[:, None]
    rgb[..., 2] = rng.integers(0, 60, (CAMERA.height, CAMERA.width), dtype=np.uint8)
    depth = np.full((CAMERA.height, CAMERA.width), 2.0, np.float32)
    xy = (START_XY[0] + 0.1 * step, START_XY[1])
    return Observation(rgb, depth, CAMERA, pose_from_xy_yaw(xy, 0.0), stamp_s=0.25 * step)


class FakeEvidence:
    """The evidence interface the recorder reads: clusters, committed(), score(), cfg, last_assignments."""

    def __init__(self):
        self.cfg = EvidenceConfig()
        self.goal = "chair"
        self.clusters = [
            self._cluster(0, GOAL_CELL, 2.0, "chair"),
            self._cluster(1, REJECTED_CELL, -2.0, "sofa"),
        ]
        self.last_assignments = [0, 1]

    @staticmethod
    def _cluster(cid: int, rc, belief: float, label: str) -> Cluster:
        xy = cell_centre_xy(rc)
        offs = np.array([[-0.02, -0.02], [0.02, 0.02], [0.0, 0.0]])
        pts = np.column_stack([xy + offs, np.full(3, 0.5)])
        return Cluster(id=cid, points_w=pts, belief=belief, history=deque(maxlen=5), n_obs=3, label_scores={label: 1.0})

    def committed(self):
        return self.clusters[0]

    def instance_points(self, det, obs):
        """Every detection lands on the goal cluster (enough for the re-association fallback)."""
        return self.clusters[0].points_w.copy()

    def score(self, c):
        return c.belief


class FakeAgent:
    """Public state of a navigating agent, hand-set; ``step`` only moves the step counter."""

    def __init__(self):
        self.goal = "chair"
        self.confusers = ["sofa"]
        maps = TopDownMaps(MAP_CFG)
        maps.explored[30:70, 30:70] = True
        maps.obstacles[40, 45:55] = True
        maps.value[30:70, 30:70] = np.linspace(0.0, 0.3, 40, dtype=np.float32)[None, :]
        maps.confidence[30:70, 30:70] = 1.0
        maps.bounds = BOUNDS
        maps.frames = 1
        self.maps = maps
        path = np.stack([np.full(19, 50), np.arange(50, 69)], axis=1)
        front = Frontier(
            cells=np.stack([np.arange(40, 61), np.full(21, 69)], axis=1), target_cell=np.array([50, 68]),
            path_cells=path, viewpoints=np.array([[50.0, 60.0, 0.0], [50.0, 68.0, 0.0]]),
            semantic=0.3, info_gain=120.0, cost_m=1.8, utility=0.7,
        )
        self.explorer = SimpleNamespace(cfg=ExploreConfig(), frontiers=[front], current=front)
        self.controller = SimpleNamespace(path_cells=path)
        self.evidence = FakeEvidence()
        self.gate = SimpleNamespace(cfg=GateConfig(), calls=0, skips=0)
        self.last_features = Features(scene_score=0.21, patch_scores=np.linspace(0, 0.2, 48, dtype=np.float32).reshape(6, 8))
        m0 = np.zeros((CAMERA.height, CAMERA.width), bool)
        m0[40:80, 20:60] = True
        m1 = np.zeros_like(m0)
        m1[30:70, 100:140] = True
        self.last_detections = [Detection(m0, 0.9, 0.1), Detection(m1, 0.2, 0.85, "sofa")]
        self.last_reason = "explore"
        self.timings_ms = {"perception": [12.5], "mapping": [3.0]}

    def snapshot(self):
        return {"reason": "explore", "gate_open": True, "patch_score": 0.2, "scene_score": 0.21,
                "frontier_target_xy": [1.85, 0.05]}


def record_episode(recorder, n_steps: int = 4, agent: FakeAgent | None = None) -> FakeAgent:
    """Feed ``n_steps`` steps of the fake episode to ``recorder`` (without closing it)."""
    agent = agent or FakeAgent()
    goals = np.array([cell_centre_xy(GOAL_CELL)])
    for k in range(n_steps):
        recorder.add_step(k, make_obs(k), agent, Action.MOVE_FORWARD, {"sensing": 1.0, "perception": 12.5 + k}, goals)
    return agent

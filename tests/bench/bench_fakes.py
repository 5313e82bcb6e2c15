"""Small, fast fake backends and a fake agent for the bench tests, registered through the plugin API.

The fake world is a point on a plane: MOVE_FORWARD advances 0.25 m along the heading, turns rotate.
Everything random is drawn from the episode seed, so a result depends only on (run.seed, episode id).
"""

from __future__ import annotations

import math
import time

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from aecnav_cli.hookspecs import hookimpl
from aecnav_cli.nav.timing import StageTimer
from aecnav_cli.kinds import Action, CameraIntrinsics, Detector, Encoder, EpisodeSpec, Features, Observation, Truth, World

CATEGORIES = ("chair", "bed", "plant")
_LISTING_ONLY = False  # a broken world still lists its episodes in the parent process (set by tests)
H, W = 12, 16


class FakeSimSettings(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    n_episodes: int = Field(6, description="size of the episode set")
    fail_ids: list[str] = Field(default_factory=list, description="episodes whose reset raises")
    step_sleep_s: float = Field(0.0, description="sleep per act, to make episodes slow")
    broken: bool = Field(False, description="the world cannot be built (a missing weight, say)")


class FakeSettings(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)
    bias: float = Field(0.0, description="added to the scene score")


class FakeWorld(World):
    def __init__(self, settings: FakeSimSettings) -> None:
        if settings.broken and not _LISTING_ONLY:
            from aecnav_cli.errors import BackendUnavailable

            raise BackendUnavailable("fake world: weights missing; download them first")
        self.s = settings
        self.closed = False

    def episodes(self) -> list[EpisodeSpec]:
        return [
            EpisodeSpec(f"ep{i:03d}", f"scene{i % 2}", CATEGORIES[i % 3], (0.0, 0.0, 0.0), 0.0)
            for i in range(self.s.n_episodes)
        ]

    def reset(self, episode: EpisodeSpec, seed: int) -> Observation:
        if episode.episode_id in self.s.fail_ids:
            raise RuntimeError(f"boom in {episode.episode_id}")
        rng = np.random.default_rng(seed)
        self.goal = episode.object_category
        self.goal_xy = rng.uniform(-3, 3, size=2)
        self.xy = np.zeros(2)
        self.yaw = 0.0
        self.path = 0.0
        self.steps = 0
        self.stopped = False
        self.visible_from = int(rng.integers(0, 15))
        self.lucky = bool(rng.uniform() < 0.6)
        return self._obs()

    def _obs(self) -> Observation:
        pose = np.eye(4)
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        # camera z (forward) along the heading on the floor, camera y down = -world z
        pose[:3, :3] = np.array([[s, 0, c], [-c, 0, s], [0, -1, 0]])
        pose[:2, 3] = self.xy
        ids = np.zeros((H, W), np.int32)
        if self.steps >= self.visible_from:
            ids[2:8, 3:9] = 1
        truth = Truth(ids, {1: self.goal, 2: "sofa"})
        rgb = np.full((H, W, 3), self.steps % 255, np.uint8)
        depth = np.full((H, W), 2.0, np.float32)
        return Observation(rgb, depth, CameraIntrinsics.from_hfov(W, H, 79.0), pose, self.steps * 0.1, truth)

    def act(self, command) -> Observation:
        if self.s.step_sleep_s:
            time.sleep(self.s.step_sleep_s)
        self.steps += 1
        if command == Action.MOVE_FORWARD:
            self.xy = self.xy + 0.25 * np.array([math.cos(self.yaw), math.sin(self.yaw)])
            self.path += 0.25
        elif command == Action.TURN_LEFT:
            self.yaw += math.radians(30)
        elif command == Action.TURN_RIGHT:
            self.yaw -= math.radians(30)
        elif command == Action.STOP:
            self.stopped = True
        return self._obs()

    def metrics(self) -> dict:
        dtg = float(np.linalg.norm(self.goal_xy - self.xy))
        success = self.stopped and self.lucky
        return {"success": success, "spl": 0.5 * success, "soft_spl": 0.3, "distance_to_goal": dtg,
                "path_length": self.path, "steps": self.steps, "collisions": 0,
                "first_sighting_step": self.visible_from if self.steps >= self.visible_from else None}

    def close(self) -> None:
        self.closed = True


class FakeEncoder(Encoder):
    def __init__(self, settings: FakeSettings) -> None:
        self.bias = settings.bias

    def reset(self, goal, confusers, seed) -> None:
        self.rng = np.random.default_rng(seed + 1)

    def encode(self, obs) -> Features:
        return Features(scene_score=float(self.rng.uniform()) + self.bias, patch_scores=self.rng.uniform(size=(2, 2)).astype(np.float32))


class FakeDetector(Detector):
    def __init__(self, settings: FakeSettings) -> None:
        pass

    def reset(self, goal, confusers, seed) -> None:
        pass

    def detect(self, obs, features):
        return []


class _Gate:
    def __init__(self) -> None:
        self.calls = self.skips = 0


class _Evidence:
    def __init__(self) -> None:
        self.commit_at = None
        self.step = 0

    def committed(self):
        return "cluster" if self.commit_at is not None and self.step >= self.commit_at else None


class FakeAgent:
    """Walks a seeded random action sequence and stops after a seeded number of steps (maybe never)."""

    def __init__(self, nav, encoder, detector) -> None:
        self.encoder, self.detector = encoder, detector
        self.gate, self.evidence = _Gate(), _Evidence()
        self.timer = StageTimer()  # the agent's own timer: empty (falsy) right after reset
        self.last_reason = ""

    @property
    def timings_ms(self) -> dict[str, list[float]]:
        return self.timer.ms

    def reset(self, goal: str, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.stop_at = int(self.rng.integers(3, 45))
        self.evidence = _Evidence()
        self.evidence.commit_at = int(self.rng.integers(0, 40)) if self.rng.uniform() < 0.6 else None
        self.encoder.reset(goal, [], seed)
        self.detector.reset(goal, [], seed)
        self.timer.reset()
        self.n = 0

    def _perceive(self, obs) -> None:
        feats = self.encoder.encode(obs)
        self.gate.calls += 1
        if feats.patch_score < 0.5:
            self.gate.skips += 1

    def step(self, obs) -> Action:
        with self.timer.stage("perception"):
            self._perceive(obs)
        for k in ("evidence", "mapping", "planning", "scheduling"):
            with self.timer.stage(k):
                pass
        self.timer.end_step()
        self.evidence.step = self.n
        self.n += 1
        if self.n >= self.stop_at:
            return Action.STOP
        return Action(int(self.rng.integers(1, 4)))


@hookimpl
def register_backends(register):
    register("sim", "fake", settings=FakeSimSettings, factory="tests.bench.bench_fakes:FakeWorld", description="fake world")
    register("encoder", "fake", settings=FakeSettings, factory="tests.bench.bench_fakes:FakeEncoder", description="fake")
    register("detector", "fake", settings=FakeSettings, factory="tests.bench.bench_fakes:FakeDetector", description="fake")


def fake_registry():
    """A registry holding only the fake backends."""
    import sys

    from aecnav_cli.registry import Registry

    reg = Registry()
    reg.add_module(sys.modules[__name__], "bench-fakes")
    return reg


def fake_config(**run):
    """A RunConfig for the fake backends; ``run`` and ``sim`` keyword overrides (sim_* for the sim)."""
    from aecnav_cli.config import build_config

    sim = {"type": "fake"}
    for key in list(run):
        if key.startswith("sim_"):
            sim[key[4:]] = run.pop(key)
    nav = {"control": {"max_steps": run.pop("max_steps", 30)}}
    data = {"sim": sim, "encoder": {"type": "fake"}, "detector": {"type": "fake"}, "nav": nav,
            "run": {"workers": 1, "seed": 0, **run}}
    return build_config(data, fake_registry())


def make_runner(cfg):
    """The runner factory the tests give the executors (picklable: a module-level function)."""
    from aecnav_cli.episode.runner import EpisodeRunner

    return EpisodeRunner(cfg, registry=fake_registry(), agent_factory=FakeAgent)

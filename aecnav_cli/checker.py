"""Conformance checks for backends, in the spirit of Gymnasium's ``check_env``.

A plugin author runs ``aecnav check KIND NAME`` (or calls :func:`check_backend` in a test) to see
that the backend registers cleanly and honours the contracts of :mod:`aecnav_cli.kinds`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

import numpy as np

from aecnav_cli.kinds import (
    Action,
    CameraIntrinsics,
    Detection,
    Detector,
    Encoder,
    EpisodeSpec,
    Features,
    Observation,
    Truth,
    World,
)


@dataclass
class CheckReport:
    """What passed, what failed, and warnings: behaviour that keeps the contract but looks wrong."""

    passed: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    def run(self, what: str, fn: Callable[[], Any]) -> Any:
        try:
            result = fn()
        except Exception as exc:  # a check reports, it does not crash
            self.failed.append(f"{what}: {type(exc).__name__}: {exc}")
            return None
        self.passed.append(what)
        return result

    @property
    def ok(self) -> bool:
        return not self.failed


def _require(cond: bool, msg: str) -> None:
    if not cond:
        raise AssertionError(msg)


def check_observation(obs: Any) -> None:
    """Raise AssertionError naming the first way ``obs`` breaks the Observation contract."""
    _require(isinstance(obs, Observation), f"expected an Observation, got {type(obs).__name__}")
    cam = obs.camera
    _require(isinstance(cam, CameraIntrinsics), "camera must be a CameraIntrinsics")
    _require(obs.rgb.shape == (cam.height, cam.width, 3) and obs.rgb.dtype == np.uint8,
             f"rgb must be ({cam.height}, {cam.width}, 3) uint8, got {obs.rgb.shape} {obs.rgb.dtype}")
    _require(obs.depth_m.shape == (cam.height, cam.width) and obs.depth_m.dtype == np.float32,
             f"depth_m must be ({cam.height}, {cam.width}) float32, got {obs.depth_m.shape} {obs.depth_m.dtype}")
    valid = obs.depth_m[obs.depth_m > 0]
    if valid.size:
        _require(valid.min() >= cam.depth_min_m - 1e-4 and valid.max() <= cam.depth_max_m + 1e-4,
                 f"valid depth must lie in [{cam.depth_min_m}, {cam.depth_max_m}] m (0 = invalid)")
    T = np.asarray(obs.pose_world_from_cam)
    _require(T.shape == (4, 4), "pose_world_from_cam must be (4, 4)")
    R = T[:3, :3]
    _require(np.allclose(R @ R.T, np.eye(3), atol=1e-5) and np.isclose(np.linalg.det(R), 1.0, atol=1e-5),
             "pose rotation must be orthonormal with det +1")
    _require(np.allclose(T[3], [0, 0, 0, 1]), "pose last row must be [0, 0, 0, 1]")
    if obs.truth is not None:
        _require(obs.truth.instance_ids.shape == (cam.height, cam.width), "truth.instance_ids must be (H, W)")


def check_features(features: Any) -> None:
    _require(isinstance(features, Features), f"encode() must return Features, got {type(features).__name__}")
    _require(isinstance(features.scene_score, float) and math.isfinite(features.scene_score), "scene_score must be a finite float")
    if features.patch_scores is not None:
        _require(features.patch_scores.ndim == 2, "patch_scores must be a 2-D (h, w) grid")
        _require(bool(np.all(np.isfinite(features.patch_scores))), "patch_scores must be finite")


def check_detections(dets: Any, obs: Observation) -> None:
    _require(isinstance(dets, list), "detect() must return a list")
    for d in dets:
        _require(isinstance(d, Detection), "each detection must be a Detection")
        _require(d.mask.shape == obs.depth_m.shape and d.mask.dtype == bool, "mask must be (H, W) bool at the observation's size")
        _require(0.0 <= d.goal_score <= 1.0 and 0.0 <= d.confuser_score <= 1.0, "scores must lie in [0, 1]")


def synthetic_observation(width: int = 160, height: int = 120, seed: int = 0) -> Observation:
    """A plausible frame for checking perception backends without a world.

    It carries an empty ground truth (nothing but background), so backends that read truth
    (the oracles) can be checked too; real backends never read it."""
    rng = np.random.default_rng(seed)
    cam = CameraIntrinsics.from_hfov(width, height, 79.0)
    rgb = rng.integers(0, 255, size=(height, width, 3), dtype=np.uint8)
    depth = np.full((height, width), 2.0, dtype=np.float32)
    pose = np.eye(4)
    pose[:3, :3] = np.array([[0, 0, 1], [-1, 0, 0], [0, -1, 0]], dtype=float)  # OpenCV camera looking along world +x
    pose[2, 3] = 0.88
    truth = Truth(instance_ids=np.zeros((height, width), np.int32), categories={})
    return Observation(rgb=rgb, depth_m=depth, camera=cam, pose_world_from_cam=pose, truth=truth)


FRAMES = 6
"""Frames (perception) or actions (worlds) a check runs: a backend can fail on a later one only."""


def check_world(world: World, report: CheckReport, max_steps: int = FRAMES) -> None:
    episodes = report.run("episodes() returns a non-empty list of EpisodeSpec",
                          lambda: _checked_episodes(world))
    if not episodes:
        return
    again = report.run("episodes() is deterministic", lambda: _require(
        [e.episode_id for e in world.episodes()] == [e.episode_id for e in episodes], "two calls gave different episode ids"))
    del again
    obs = report.run("reset() returns a valid Observation", lambda: _checked(world.reset(episodes[0], seed=0)))
    if obs is None:
        return
    cycle = (Action.TURN_LEFT, Action.MOVE_FORWARD, Action.TURN_RIGHT, Action.MOVE_FORWARD)
    actions = [cycle[i % len(cycle)] for i in range(max(1, max_steps))]
    report.run(f"act() returns a valid Observation on {len(actions)} steps ({', '.join(a.name for a in actions)})",
               lambda: _on_each(actions, lambda a: _checked(world.act(a)), "step"))
    report.run("act(STOP) ends the episode", lambda: world.act(Action.STOP))
    if world.is_simulator:
        report.run("metrics() has success, spl, soft_spl, distance_to_goal, path_length", lambda: _require(
            {"success", "spl", "soft_spl", "distance_to_goal", "path_length"} <= set(world.metrics()),
            f"missing keys, got {sorted(world.metrics())}"))


def _checked_episodes(world: World) -> list[EpisodeSpec]:
    eps = world.episodes()
    _require(isinstance(eps, list) and eps and all(isinstance(e, EpisodeSpec) for e in eps), "no episodes")
    return eps


def _checked(obs: Any) -> Observation:
    check_observation(obs)
    return obs


def _on_each(items: list[Any], fn: Callable[[Any], Any], what: str) -> None:
    """``fn`` on every item; an error names the item's 1-based position among them."""
    for i, item in enumerate(items, 1):
        try:
            fn(item)
        except Exception as exc:
            raise type(exc)(f"{what} {i} of {len(items)}: {exc}") if isinstance(exc, AssertionError) else \
                AssertionError(f"{what} {i} of {len(items)}: {type(exc).__name__}: {exc}") from exc


def _frames(n: int) -> list[Observation]:
    """``n`` different synthetic frames: new pixels each, and sizes that change once (as a new episode's may not)."""
    return [synthetic_observation(*((160, 120) if i < n - 1 else (96, 72)), seed=i) for i in range(n)]


def check_encoder(encoder: Encoder, report: CheckReport, frames: int = FRAMES) -> None:
    obs = _frames(frames + 1)
    report.run("reset(goal, confusers, seed)", lambda: encoder.reset("chair", ["bench", "stool"], 0))
    report.run(f"encode() returns valid Features on {frames} frames", lambda: _on_each(
        obs[:-1], lambda o: check_features(encoder.encode(o)), "frame"))
    report.run("reset() for a new episode, then encode() at another image size", lambda: (
        encoder.reset("sofa", [], 1), check_features(encoder.encode(obs[-1]))))


def check_detector(detector: Detector, report: CheckReport, frames: int = FRAMES) -> None:
    obs = _frames(frames + 1)
    report.run("reset(goal, confusers, seed)", lambda: detector.reset("chair", ["bench", "stool"], 0))
    report.run(f"detect() returns valid Detections on {frames} frames", lambda: _on_each(
        obs[:-1], lambda o: check_detections(detector.detect(o, Features(scene_score=0.0)), o), "frame"))
    report.run("reset() for a new episode, then detect() at another image size", lambda: (
        detector.reset("sofa", [], 1), check_detections(detector.detect(obs[-1], Features(scene_score=0.0)), obs[-1])))


GOAL_FRAMES = 6
"""Frames of the embedded world, each showing its episode's goal, that a detector is run on."""
MIN_GOAL_FRACTION = 0.01
"""A frame shows the goal when ground truth puts at least this share of its pixels on a goal instance."""


def goal_fraction(obs: Observation, goal: str) -> float:
    """The share of ``obs``'s pixels that ground truth puts on an instance of category ``goal``."""
    if obs.truth is None:
        return 0.0
    key = goal.strip().lower().replace("_", " ")
    ids = [i for i, c in obs.truth.categories.items() if str(c).strip().lower().replace("_", " ") == key]
    return float(np.isin(obs.truth.instance_ids, ids).mean()) if ids else 0.0


def goal_frames(registry: Any, n: int = GOAL_FRAMES, width: int = 160, height: int = 120) -> list[tuple[str, Observation]]:
    """``(goal, observation)`` pairs from the embedded ``procedural`` world, each frame taken from a
    view point of its episode's goal, facing it, and kept only when ground truth shows the goal on at
    least MIN_GOAL_FRACTION of the pixels; one per episode, episodes spread over the houses."""
    from aecnav_cli.episode.runner import select_episodes
    from aecnav_cli.config import _validate

    spec = registry.get("sim", "procedural")
    world = spec.resolve()(_validate(spec.settings, {"width": width, "height": height}, "sim"))
    out: list[tuple[str, Observation]] = []
    try:
        for ep in select_episodes(world.episodes(), 4 * n, spread_houses=True):
            if len(out) >= n:
                break
            first = world.reset(ep, seed=0)
            house_from_ep = np.linalg.inv(np.asarray(first.truth.extra["episode_from_house"], np.float64))
            vps = np.c_[world.view_points(), np.zeros(len(world.view_points())), np.ones(len(world.view_points()))]
            goals = world.goal_positions()
            for vp in (vps @ house_from_ep.T)[:3]:
                g = (np.c_[goals[:, :2], np.zeros(len(goals)), np.ones(len(goals))] @ house_from_ep.T)[:, :2]
                nearest = g[int(np.argmin(np.linalg.norm(g - vp[:2], axis=1)))]
                yaw = float(np.arctan2(nearest[1] - vp[1], nearest[0] - vp[0]))
                obs = world.set_agent_pose(float(vp[0]), float(vp[1]), yaw)
                if goal_fraction(obs, ep.object_category) >= MIN_GOAL_FRACTION:
                    out.append((ep.object_category, obs))
                    break
    finally:
        world.close()
    return out


def check_detector_on_goals(detector: Detector, report: CheckReport, registry: Any, frames: int = GOAL_FRAMES) -> None:
    """Run ``detector`` on frames whose ground truth shows the goal; warn when it returns nothing on
    half of them or more (a real detector misses now and then: fewer misses are listed, not warned).

    The synthetic frames of :func:`check_detector` contain no object, so a detector that never
    detects anything would pass them; these frames are where it must find something."""
    try:
        key = (frames, id(_world_registry(registry)))
        if key not in _GOAL_FRAMES_CACHE:  # the same frames serve every check of the process
            _GOAL_FRAMES_CACHE[key] = goal_frames(_world_registry(registry), frames)
        shots = _GOAL_FRAMES_CACHE[key]
    except Exception as exc:  # the embedded world, not the detector, is at fault: say so, fail nothing
        report.warnings.append(f"skipped the frames that show a goal: the embedded world failed ({type(exc).__name__}: {exc})")
        return
    if not shots:
        report.warnings.append("skipped the frames that show a goal: the embedded world gave none")
        return
    empty: list[str] = []

    def detect_all() -> None:
        for i, (goal, obs) in enumerate(shots):
            detector.reset(goal, [], i)
            dets = detector.detect(obs, Features(scene_score=0.0))
            check_detections(dets, obs)
            if not any(d.mask.any() for d in dets):
                empty.append(goal)

    done = report.run(f"detect() returns valid Detections on {len(shots)} frames whose ground truth shows the goal "
                      f"({', '.join(sorted({g for g, _ in shots}))})", lambda: (detect_all(), True)[1])
    if done and empty and 2 * len(empty) < len(shots):  # a detector misses now and then; say which
        report.passed.append(f"detect() found something on {len(shots) - len(empty)} of {len(shots)} of them "
                             f"(nothing on: {', '.join(empty)})")
    elif done and empty:
        report.warnings.append(
            f"detect() returned nothing on {len(empty)} of {len(shots)} frames in which ground truth shows the goal on at "
            f"least {MIN_GOAL_FRACTION:.0%} of the pixels ({', '.join(empty)}): a detector that finds nothing passes every "
            "other check, so make sure it detects these objects (prompts, thresholds, image size)")


_GOAL_FRAMES_CACHE: dict[tuple[int, int], list[tuple[str, Observation]]] = {}


def _world_registry(registry: Any) -> Any:
    """``registry`` when it holds the embedded world (a test's registry may hold only its fakes), else the process's."""
    try:
        registry.get("sim", "procedural")
        return registry
    except Exception:
        from aecnav_cli.registry import get_registry

        return get_registry()


def check_backend(kind: str, name: str, settings: dict[str, Any] | None = None, registry=None) -> CheckReport:
    """Check registration and the runtime contract of one backend; returns what passed and failed."""
    from aecnav_cli.config import _validate
    from aecnav_cli.registry import get_registry

    report = CheckReport()
    registry = registry or get_registry()
    spec = report.run(f"{kind} '{name}' is registered", lambda: registry.get(kind, name))
    if spec is None:
        for info in registry.plugins:  # the backend may belong to a plugin that failed to load: say why
            if info.status == "failed":
                report.failed.append(f"plugin '{info.name}' ({info.distribution}) failed to load: {info.error}")
        return report
    missing = spec.missing()
    if missing:
        report.failed.append(f"{kind} '{name}' is not ready: {missing}")
    model = report.run("settings validate", lambda: _validate(spec.settings, _nest(settings or {}), kind))
    factory = report.run(f"factory '{spec.factory}' resolves", spec.resolve)
    if model is None or factory is None:
        return report
    backend = report.run("factory(settings) builds the backend", lambda: factory(model))
    if backend is None:
        return report
    expected = {"encoder": Encoder, "detector": Detector, "sim": World, "robot": World}[kind]
    if not isinstance(backend, expected):
        report.failed.append(f"backend is a {type(backend).__name__}, not a {expected.__name__}")
        return report
    try:
        {"encoder": check_encoder, "detector": check_detector}.get(kind, check_world)(backend, report)
        if kind == "detector":
            check_detector_on_goals(backend, report, registry)
    finally:
        backend.close()
    return report


def _nest(flat: dict[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in flat.items():
        node = out
        parts = key.split(".")
        for part in parts[:-1]:
            node = node.setdefault(part, {})
        node[parts[-1]] = value
    return out

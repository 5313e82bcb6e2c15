"""The contracts between the AECNav loop and its backends, and the data that crosses them.

Frames and units, everywhere:
- World frame: right-handed, z up; at an episode's start x points forward and y left.
- Camera frame: OpenCV axes (x right, y down, z forward).
- ``pose_world_from_cam`` maps camera-frame points to the world: ``p_w = T[:3, :3] @ p_c + T[:3, 3]``.
- Depth is planar z in metres; 0 marks an invalid pixel (out of range or no return).

This module imports numpy only, so the plugin registry and the CLI can import it cheaply.
"""

from __future__ import annotations

import abc
import enum
import math
from dataclasses import dataclass, field
from typing import Any, Callable, Union

import numpy as np

KINDS = ("encoder", "detector", "sim", "robot")
"""The four kinds of backend a plugin can register."""


# --------------------------------------------------------------------------------------------
# Data
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CameraIntrinsics:
    """A pinhole camera: image size in pixels and the intrinsics in pixels."""

    width: int
    height: int
    fx: float
    fy: float
    cx: float
    cy: float
    depth_min_m: float = 0.5
    depth_max_m: float = 5.0

    @classmethod
    def from_hfov(
        cls, width: int, height: int, hfov_deg: float, depth_min_m: float = 0.5, depth_max_m: float = 5.0
    ) -> "CameraIntrinsics":
        """Square pixels, principal point at the image centre (Habitat's pinhole model)."""
        fx = (width / 2.0) / math.tan(math.radians(hfov_deg) / 2.0)
        return cls(width, height, fx, fx, (width - 1) / 2.0, (height - 1) / 2.0, depth_min_m, depth_max_m)

    @property
    def hfov_deg(self) -> float:
        """Horizontal field of view in degrees."""
        return math.degrees(2.0 * math.atan((self.width / 2.0) / self.fx))

    def matrix(self) -> np.ndarray:
        """The 3x3 intrinsic matrix K."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])


@dataclass
class Truth:
    """Ground truth that comes with a simulated frame.

    For metrics and for the ``oracle`` perception backends only: the method never reads it.
    """

    instance_ids: np.ndarray
    """(H, W) int32, the instance seen at each pixel; 0 = background (walls, floor, ceiling)."""
    categories: dict[int, str]
    """Instance id -> category name, for every instance of the scene."""
    extra: dict[str, Any] = field(default_factory=dict)
    """Backend-specific ground truth (for example the room type per pixel)."""


@dataclass
class Observation:
    """One sensor frame, as every world (simulator or robot) delivers it."""

    rgb: np.ndarray
    """(H, W, 3) uint8, RGB."""
    depth_m: np.ndarray
    """(H, W) float32, planar z in metres, 0 = invalid."""
    camera: CameraIntrinsics
    pose_world_from_cam: np.ndarray
    """(4, 4) float64, camera (OpenCV axes) to world (z up)."""
    stamp_s: float = 0.0
    """Capture time in seconds (simulated time in a simulator)."""
    truth: Truth | None = None
    """Ground truth, in simulators only."""

    @property
    def position_xy(self) -> np.ndarray:
        """(2,) the camera's position on the floor plane, world metres."""
        return self.pose_world_from_cam[:2, 3].copy()

    @property
    def yaw_rad(self) -> float:
        """Heading of the optical axis on the floor plane, radians, counter-clockwise from world x."""
        forward = self.pose_world_from_cam[:3, 2]
        return math.atan2(forward[1], forward[0])


class DeferredObservation(Observation):
    """An `Observation` whose ``rgb`` is made on its first read, by ``rgb_source()``, then kept.

    For a world that renders colour only when something looks at it: the embedded world's runs with
    oracle perception never read RGB, and its shading is a third of a frame's cost. Everything else is
    an `Observation`'s; assigning ``rgb`` replaces the source.
    """

    def __init__(self, rgb_source: Callable[[], np.ndarray], depth_m: np.ndarray, camera: CameraIntrinsics,
                 pose_world_from_cam: np.ndarray, stamp_s: float = 0.0, truth: Truth | None = None):
        self._rgb_source, self._rgb = rgb_source, None
        super().__init__(None, depth_m, camera, pose_world_from_cam, stamp_s, truth)

    @property
    def rgb(self) -> np.ndarray:
        if self._rgb is None:
            self._rgb, self._rgb_source = self._rgb_source(), None
        return self._rgb

    @rgb.setter
    def rgb(self, value: np.ndarray | None) -> None:
        if value is not None:  # the dataclass __init__ assigns None: the source stays
            self._rgb, self._rgb_source = value, None


class Action(enum.IntEnum):
    """Habitat's discrete ObjectNav actions, with Habitat's numbering."""

    STOP = 0
    MOVE_FORWARD = 1
    TURN_LEFT = 2
    TURN_RIGHT = 3


@dataclass(frozen=True)
class VelocityCommand:
    """A body-frame velocity held for ``duration_s`` (robots and the robot emulator).

    vx forward and vy left in m/s, wz counter-clockwise in rad/s. A world clamps it to its own
    limits; a robot stops at the end of ``duration_s`` (and sooner when its link or watchdog says so).
    """

    vx_mps: float
    vy_mps: float
    wz_radps: float
    duration_s: float

    def __post_init__(self) -> None:
        values = (self.vx_mps, self.vy_mps, self.wz_radps, self.duration_s)
        if not all(math.isfinite(v) for v in values) or self.duration_s < 0:
            raise ValueError(f"VelocityCommand needs finite numbers and duration_s >= 0, got {values}")


Command = Union[Action, VelocityCommand]


@dataclass
class Features:
    """What an encoder computes from one frame (paper Eq. 1-3)."""

    scene_score: float
    """sigma_scene: cosine of the text-aligned summary token with the goal embedding."""
    patch_scores: np.ndarray | None = None
    """(h, w) float32 per-patch cosine with the goal embedding, or None if the encoder has none."""
    shared: dict[str, Any] = field(default_factory=dict)
    """Features a detector may consume instead of re-encoding the image.

    Known keys: ``"sam3_vision"`` (SAM3 vision embeddings from the RADIO sam3 adaptor),
    ``"image_size"`` ((H, W) of the encoder input). A detector must work when its key is absent.
    """

    @property
    def patch_score(self) -> float | None:
        """sigma_patch = max over patches (Eq. 3), or None when there is no patch grid."""
        if self.patch_scores is None or self.patch_scores.size == 0:
            return None
        return float(np.max(self.patch_scores))


@dataclass
class Detection:
    """One instance from a detector prompted with the goal and its confusers."""

    mask: np.ndarray
    """(H, W) bool, at the observation's resolution."""
    goal_score: float
    """s_g in [0, 1]."""
    confuser_score: float
    """s_conf in [0, 1]: the highest score over the confuser prompts (0 when there are none)."""
    confuser_label: str | None = None
    """The confuser prompt that gave ``confuser_score``."""
    box_xyxy: tuple[float, float, float, float] | None = None
    """Pixel box, when the detector has one."""


@dataclass(frozen=True)
class EpisodeSpec:
    """One ObjectNav episode, in AECNav's world frame (z up)."""

    episode_id: str
    scene_id: str
    object_category: str
    start_position: tuple[float, float, float]
    """World metres; z is the floor height."""
    start_yaw_rad: float
    info: dict[str, Any] = field(default_factory=dict, hash=False, compare=False)
    """Backend-specific data (for example the geodesic distance from start to goal)."""


# --------------------------------------------------------------------------------------------
# Backends
# --------------------------------------------------------------------------------------------


class Backend(abc.ABC):
    """Common to every backend. Backends are context managers; ``close`` releases their resources."""

    def close(self) -> None:
        """Release models, sockets, renderers. Idempotent."""

    def __enter__(self):
        return self

    def __exit__(self, *exc) -> None:
        self.close()


class World(Backend):
    """A simulator or a robot: what the agent observes and where its commands go."""

    is_simulator: bool = True
    """False for real robots: they have no episode set and no ground-truth metrics."""

    @abc.abstractmethod
    def episodes(self) -> list[EpisodeSpec]:
        """The configured episode set, in a fixed order. Same settings, same list."""

    @abc.abstractmethod
    def reset(self, episode: EpisodeSpec, seed: int) -> Observation:
        """Start ``episode`` and return its first frame. ``seed`` seeds any noise of the world."""

    @abc.abstractmethod
    def act(self, command: Command) -> Observation:
        """Execute one command and return the next frame. STOP ends the episode."""

    def metrics(self) -> dict[str, Any]:
        """Episode metrics once it ended: success, spl, soft_spl, distance_to_goal (metres),
        path_length (metres) and anything else the world can score. Empty for robots."""
        return {}


class Robot(World):
    """A physical robot (kind ``robot``): a World without ground truth, with a link that can fail.

    The AECNav loop drives it exactly like a simulator (``reset``, ``act``); the members below are
    what a robot adds for the command that runs it (``aecnav robot ...``).
    """

    is_simulator = False

    def connect(self) -> dict[str, Any]:
        """Open the link (idempotent) and return what the robot reports about itself (camera, limits)."""
        return {}

    @abc.abstractmethod
    def stop_robot(self, timeout_s: float = 1.0) -> bool:
        """Command zero velocity now; True once the robot confirmed it. Safe to call at any time."""

    def health(self) -> dict[str, Any]:
        """Link health as plain data (connected, rtt_ms, frames_per_s, reconnects, ...); empty if unknown."""
        return {}


class Encoder(Backend):
    """Image -> scene score, patch scores and shared features (paper Sec. III-A)."""

    @abc.abstractmethod
    def reset(self, goal: str, confusers: list[str], seed: int) -> None:
        """A new episode: embed the goal text (and confusers) once and cache them."""

    @abc.abstractmethod
    def encode(self, obs: Observation) -> Features:
        """One forward pass over ``obs.rgb``. Real encoders must not read ``obs.truth``."""


class Detector(Backend):
    """Instances of the goal and its confusers (paper Sec. III-A/B)."""

    @abc.abstractmethod
    def reset(self, goal: str, confusers: list[str], seed: int) -> None:
        """A new episode: set the prompts (goal first, then up to three confusers)."""

    @abc.abstractmethod
    def detect(self, obs: Observation, features: Features) -> list[Detection]:
        """Detect in ``obs``; reuse ``features.shared`` when it carries what the detector needs."""

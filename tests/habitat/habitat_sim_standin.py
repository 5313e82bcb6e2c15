"""A STAND-IN for the habitat-sim calls the ``habitat`` backend makes. Not habitat-sim.

It implements only those calls, with the same names and conventions (y up, the agent looks along
-z, quaternions as [x, y, z, w] coefficients, actions ``move_forward`` / ``turn_left`` /
``turn_right`` whose amounts come from the agent's action space, no sliding, ``step()`` returning
the observations with a ``"collided"`` flag), over a toy scene: a
flat floor at ``floor_y`` bounded by |x|, |z| <= 6 m, split by a wall on x = 0 from z = -6 to
z = 3, so geodesic and Euclidean distances differ. Sensors: RGBA, a depth ramp from 0.1 to 8 m
across the columns, and a semantic image with a vertical band per object within 5 m in view.

Install it with :func:`install` (puts it in ``sys.modules`` as ``habitat_sim``); scenes are looked
up by the file name of ``scene_id`` in :data:`SCENES`.

What it is still for: the scoring logic on a scene whose geodesics are known in closed form
(around the wall's end), OVON's child categories and the HM3D object-id scheme, none of which an
exported house gives. Everything else runs on the real habitat-sim (``test_real_habitat.py``), and
``test_the_standin_moves_as_the_real_habitat_sim`` checks the calls faked here against it. Known
differences, which no test here relies on: a colliding step does not move at all (habitat-sim stops at
the wall), ``find_path`` does not snap to a navmesh, ``is_navigable`` ignores height, semantic objects
need no ``scene_dataset_config``.
"""

from __future__ import annotations

import enum
import math
import sys
import types
from dataclasses import dataclass, field

import numpy as np

__version__ = "standin-0.0"
HALF = 6.0
WALL_X, WALL_END_Z = 0.0, 3.0


@dataclass
class StandinObject:
    """A semantic object: ``id`` like habitat-sim's (``"<name>_<n>"``), the pixel value ``semantic_id``."""

    id: str
    semantic_id: int
    category_name: str
    position: tuple[float, float, float]

    @property
    def category(self):
        name = self.category_name
        return types.SimpleNamespace(name=lambda: name)


@dataclass
class StandinScene:
    floor_y: float = 0.0
    objects: list[StandinObject] = field(default_factory=list)


SCENES: dict[str, StandinScene] = {}
CALLS: dict[str, int] = {"Simulator": 0, "reconfigure": 0, "recompute_navmesh": 0, "find_path": 0, "close": 0}


# ------------------------------------------------------------------------------- quaternions
class Quat:
    """Stands in for numpy-quaternion's np.quaternion (w, x, y, z)."""

    def __init__(self, w: float, x: float, y: float, z: float):
        self.w, self.x, self.y, self.z = float(w), float(x), float(y), float(z)


def quat_from_coeffs(c) -> Quat:
    x, y, z, w = (float(v) for v in c)
    return Quat(w, x, y, z)


def quat_to_coeffs(q: Quat) -> np.ndarray:
    return np.array([q.x, q.y, q.z, q.w])


def _yaw_about_y(q: Quat) -> float:
    return 2.0 * math.atan2(q.y, q.w)


def _quat_about_y(theta: float) -> Quat:
    return Quat(math.cos(theta / 2), 0.0, math.sin(theta / 2), 0.0)


# ------------------------------------------------------------------------------- configuration
class SensorType(enum.Enum):
    COLOR = 1
    DEPTH = 2
    SEMANTIC = 3


class SensorSubType(enum.Enum):
    PINHOLE = 1


class CameraSensorSpec:
    def __init__(self):
        self.uuid, self.sensor_type, self.sensor_subtype = "", SensorType.COLOR, SensorSubType.PINHOLE
        self.resolution, self.position, self.hfov = [128, 128], [0.0, 1.5, 0.0], 90.0


class SimulatorConfiguration:
    def __init__(self):
        self.scene_id, self.scene_dataset_config_file = "", "default"
        self.gpu_device_id, self.allow_sliding, self.enable_physics = 0, True, False


class Configuration:
    def __init__(self, sim_cfg, agents):
        self.sim_cfg, self.agents = sim_cfg, agents


class AgentState:
    def __init__(self):
        self.position = np.zeros(3, np.float32)
        self.rotation = Quat(1, 0, 0, 0)


class _AgentModule(types.ModuleType):
    class AgentConfiguration:
        def __init__(self):
            self.height, self.radius, self.sensor_specifications, self.action_space = 1.5, 0.1, [], {}

    class ActuationSpec:
        def __init__(self, amount: float):
            self.amount = float(amount)

    class ActionSpec:
        def __init__(self, name: str, actuation):
            self.name, self.actuation = name, actuation


agent = _AgentModule("habitat_sim.agent")


class NavMeshSettings:
    def set_defaults(self):
        self.agent_radius, self.agent_height, self.agent_max_climb, self.agent_max_slope = 0.1, 1.5, 0.2, 45.0


nav = types.ModuleType("habitat_sim.nav")
nav.NavMeshSettings = NavMeshSettings


class MultiGoalShortestPath:
    def __init__(self):
        self.requested_start = np.zeros(3)
        self.requested_ends = np.zeros((0, 3))
        self.geodesic_distance = math.inf


# ------------------------------------------------------------------------------- geometry
def navigable(p) -> bool:
    return abs(p[0]) <= HALF and abs(p[2]) <= HALF


def _crosses_wall(a, b) -> bool:
    if (a[0] - WALL_X) * (b[0] - WALL_X) >= 0:
        return False
    t = (WALL_X - a[0]) / (b[0] - a[0])
    return a[2] + t * (b[2] - a[2]) <= WALL_END_Z


def geodesic(a, b) -> float:
    """Shortest floor path from a to b (x, z only) around the wall's end."""
    a2, b2 = np.array([a[0], a[2]]), np.array([b[0], b[2]])
    if not _crosses_wall(a, b):
        return float(np.linalg.norm(a2 - b2))
    corner = np.array([WALL_X, WALL_END_Z])
    return float(np.linalg.norm(a2 - corner) + np.linalg.norm(corner - b2))


class PathFinder:
    def __init__(self, sim):
        self._sim = sim

    def is_navigable(self, p) -> bool:
        return navigable(p)

    def find_path(self, path: MultiGoalShortestPath) -> bool:
        CALLS["find_path"] += 1
        ends = np.asarray(path.requested_ends, float).reshape(-1, 3)
        if not navigable(path.requested_start) or len(ends) == 0:
            path.geodesic_distance = math.inf
            return False
        path.geodesic_distance = min(geodesic(path.requested_start, e) for e in ends)
        return True


# ------------------------------------------------------------------------------- simulator
class _Agent:
    def __init__(self, sim):
        self._sim, self.state = sim, AgentState()

    def set_state(self, state, reset_sensors: bool = True):
        self.state = AgentState()
        self.state.position = np.asarray(state.position, np.float32).copy()
        self.state.rotation = state.rotation

    def get_state(self):
        out = AgentState()
        out.position, out.rotation = self.state.position.copy(), self.state.rotation
        return out


class Simulator:
    def __init__(self, cfg: Configuration):
        CALLS["Simulator"] += 1
        self.pathfinder = PathFinder(self)
        self._apply(cfg)

    def _apply(self, cfg):
        self.config = cfg
        name = str(cfg.sim_cfg.scene_id).replace("\\", "/").rsplit("/", 1)[-1]
        self.scene = SCENES.get(name, StandinScene())
        self.semantic_scene = types.SimpleNamespace(objects=list(self.scene.objects))
        self._agent = _Agent(self)

    def reconfigure(self, cfg):
        CALLS["reconfigure"] += 1
        self._apply(cfg)

    def initialize_agent(self, agent_id: int):
        assert agent_id == 0
        return self._agent

    def recompute_navmesh(self, pathfinder, settings) -> bool:
        CALLS["recompute_navmesh"] += 1
        return True

    def step(self, action: str) -> dict:
        spec = self.config.agents[0].action_space[action]
        st = self._agent.state
        theta = _yaw_about_y(st.rotation)
        if action == "move_forward":
            fwd = np.array([-math.sin(theta), 0.0, -math.cos(theta)])
            new = st.position + spec.actuation.amount * fwd
            collided = not navigable(new) or _crosses_wall(st.position, new)
            if not collided:
                st.position = new.astype(np.float32)
        else:
            sign = 1.0 if action == "turn_left" else -1.0
            st.rotation = _quat_about_y(theta + sign * math.radians(spec.actuation.amount))
            collided = False
        return {**self.get_sensor_observations(), "collided": collided}  # as habitat-sim's Simulator.step

    def get_sensor_observations(self) -> dict:
        out = {}
        for spec in self.config.agents[0].sensor_specifications:
            h, w = spec.resolution
            if spec.sensor_type == SensorType.COLOR:
                img = np.zeros((h, w, 4), np.uint8)
                img[..., 0], img[..., 3] = np.linspace(0, 255, w, dtype=np.uint8)[None], 255
                out[spec.uuid] = img
            elif spec.sensor_type == SensorType.DEPTH:
                out[spec.uuid] = np.tile(np.linspace(0.1, 8.0, w, dtype=np.float32), (h, 1))
            else:
                out[spec.uuid] = self._semantic(h, w, float(spec.hfov))
        return out

    def _semantic(self, h: int, w: int, hfov: float) -> np.ndarray:
        img = np.zeros((h, w), np.uint32)
        st = self._agent.state
        theta = _yaw_about_y(st.rotation)
        fx = (w / 2) / math.tan(math.radians(hfov) / 2)
        for obj in self.scene.objects:
            d = np.asarray(obj.position) - st.position
            fwd = -(d[0] * math.sin(theta) + d[2] * math.cos(theta))
            right = d[0] * math.cos(theta) - d[2] * math.sin(theta)
            if 0.1 < fwd < 5.0:
                u = int(round(w / 2 + fx * right / fwd))
                half = max(1, w // 16)
                lo, hi = max(0, u - half), min(w, u + half)
                if lo < hi:
                    img[h // 4: 3 * h // 4, lo:hi] = obj.semantic_id
        return img

    def close(self):
        CALLS["close"] += 1


utils = types.ModuleType("habitat_sim.utils")
common = types.ModuleType("habitat_sim.utils.common")
common.quat_from_coeffs, common.quat_to_coeffs = quat_from_coeffs, quat_to_coeffs
utils.common = common


def install(monkeypatch) -> types.ModuleType:
    """Put this stand-in in ``sys.modules`` as ``habitat_sim`` (and its submodules) for one test."""
    me = sys.modules[__name__]
    for k in CALLS:
        CALLS[k] = 0
    monkeypatch.setitem(sys.modules, "habitat_sim", me)
    monkeypatch.setitem(sys.modules, "habitat_sim.agent", agent)
    monkeypatch.setitem(sys.modules, "habitat_sim.nav", nav)
    monkeypatch.setitem(sys.modules, "habitat_sim.utils", utils)
    monkeypatch.setitem(sys.modules, "habitat_sim.utils.common", common)
    return me

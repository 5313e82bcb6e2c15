"""ProceduralWorld: the embedded default world (sim backend ``procedural``).

Frames. Houses live in their own *house frame* (house.py). Observations and goal positions are in
the *episode frame* of ``kinds.py``: origin on the floor under the start position, x along the start
heading, y to its left, z up; ``truth.extra["episode_from_house"]`` is the (4, 4) transform.
``EpisodeSpec.start_position`` / ``start_yaw_rad`` and the goal positions of the episode file are
in the house frame.

Actuation is noise-free (Habitat's default), so ``reset``'s seed changes nothing here; the oracle
perception backends take their own seed.

``Observation.truth`` (for metrics and the oracle backends only): ``instance_ids`` (H, W) int32
(0 = walls, floor, ceiling), ``categories`` (every instance of the house), and ``extra``:
``room_ids`` (H, W) int16 room of each hit point (-1 none), ``room_types`` {room id: type},
``room_id`` (the agent's room), ``goal_instance_ids`` (instances of the goal category that have view
points), ``episode_from_house`` (4, 4), ``scene_id`` (the house, so the oracle encoder can tie its
error to the surfaces of one house).

``metrics()``: success, spl, soft_spl, distance_to_goal (geodesic m to the nearest view point),
path_length (m), steps, collisions, geodesic_start_to_goal (m), stopped, stopped_near_category /
stopped_near_instance (nearest instance within 1 m of the stop position), goal_pixels_max (most goal
pixels seen in one frame, a 4x4-strided count scaled back), first_sighting_step (see below).
``goal_positions()`` and
``view_points()`` give the current goals in the episode frame, for drawing.
"""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np
from numba import njit

from aecnav_cli.datasets import ObjectNavSet, goals_key, read_objectnav, write_objectnav
from aecnav_cli.datasets.frames import level_camera_pose, planar_pose
from aecnav_cli.errors import AecnavError, ConfigError
from aecnav_cli.kinds import Action, CameraIntrinsics, Command, DeferredObservation, EpisodeSpec, Observation, Truth, VelocityCommand, World
from aecnav_plugins.sims.procedural import setcache
from aecnav_plugins.sims.procedural.episodegen import GeneratorRecord, build_set, generator_record
from aecnav_plugins.sims.procedural.framecache import FrameCache
from aecnav_plugins.sims.procedural.house import House, generate_house
from aecnav_plugins.sims.procedural.scene import Scene, scene_id_for
from aecnav_plugins.sims.procedural.settings import ProceduralSettings

_SCENE_RE = re.compile(r"seed(-?\d+)(?:-(hm3d))?/house(\d+)\.house\.json$")
VELOCITY_SUBSTEP_S = 0.05
NEAR_CATEGORY_M = 1.0
"""``stopped_near_category`` names the nearest instance within this distance of the stop position."""


class ProceduralWorld(World):
    """Seeded multi-room houses, a Habitat ObjectNav rig, Habitat ObjectNav scoring."""

    is_simulator = True

    def __init__(self, settings: ProceduralSettings | None = None):
        self.settings = settings or ProceduralSettings()
        s = self.settings
        self.camera = CameraIntrinsics.from_hfov(s.width, s.height, s.hfov_deg, s.depth_min, s.depth_max)
        self._scenes: dict[str, Scene] = {}
        self._houses: dict[str, House] = {}  # houses read with a set file, not built into a `Scene` yet
        self._file_goals: dict[str, dict[str, list]] = {}  # scene id -> the set file's goals per category, until built
        self._set: ObjectNavSet | None = None
        self._source: Path | None | bool = False  # False: not looked up yet (`_set_source`)
        self._generator: GeneratorRecord | None = None
        self._ep: dict[str, Any] | None = None
        self.frame_cache = FrameCache(int(s.frame_cache_mb * 2**20))
        """Frames by (scene, exact pose); ``hits`` / ``misses`` count its lookups."""

    # ---------------------------------------------------------------- scenes and episodes
    def scene(self, scene_id: str) -> Scene:
        """The loaded house of ``scene_id`` (a JSON spec beside the episode file, or regenerated from its seed)."""
        if scene_id not in self._scenes:
            s = self.settings
            source = self._set_source()
            if source is not None and self._set is None:
                self.episode_set()  # the file's generator record decides how its houses are regenerated
                if scene_id in self._scenes:
                    return self._scenes[scene_id]
            house = self._houses.pop(scene_id, None)
            if house is None and source is not None:
                spec = source.parent / "scenes" / Path(scene_id).name
                if spec.is_file():
                    house = House.load(spec)
            if house is None:
                m = _SCENE_RE.search(scene_id)
                if m is None:
                    raise ValueError(f"scene '{scene_id}' is not a procedural house (expected .../seed<N>/house<K>.house.json)")
                gen = self._generator
                house = generate_house(int(m.group(1)), int(m.group(3)), gen.min_rooms if gen else s.min_rooms,
                                       gen.max_rooms if gen else s.max_rooms,
                                       (gen.private_rooms if gen else s.private_rooms) == "leaf", layout=m.group(2) or "flat")
            scene = Scene(house, scene_id, s.nav_cell_m, s.agent_radius, s.agent_height, s.camera_height,
                          s.viewpoint_radius, s.render_threads, s.adaptive_rays, s.renderer)
            for category, goals in self._file_goals.pop(scene_id, {}).items():
                scene.set_goals(category, goals)
            self._scenes[scene_id] = scene
        return self._scenes[scene_id]

    def _set_source(self) -> Path | None:
        """The file the set is read from: ``episodes_file``, or the set cache's copy (`setcache`), or
        None (generate)."""
        if self._source is False:
            s = self.settings
            self._source = Path(s.episodes_file) if s.episodes_file else setcache.cached_set_file(s)
        return self._source

    def episode_set(self) -> ObjectNavSet:
        """The configured set: read from ``episodes_file``, or generated from ``seed`` (kept in memory,
        and on disk by `setcache`, which later runs read instead of generating)."""
        if self._set is None:
            s = self.settings
            source = self._set_source()
            if source is not None and not s.episodes_file:
                try:
                    self._read_set(source)
                    self._set = setcache.exact_starts(self._set, source)
                except (AecnavError, OSError, ValueError, KeyError, TypeError):  # unreadable (a disk error, a hand edit): generate anew
                    self._set, self._generator, self._scenes, self._source = None, None, {}, None
                    self._houses, self._file_goals = {}, {}
                    setcache.discard(source)
            if source is not None and s.episodes_file:
                self._read_set(source)
            if self._set is None:
                scenes = [self.scene(scene_id_for(s.seed, i, s.layout)) for i in range(s.num_scenes)]
                self._set = build_set(scenes, s)
                if not self._set.episodes:
                    self._set = None
                    present = sorted({c for sc in scenes for c in s.goal_categories if sc.goals(c)})
                    absent = [c for c in s.goal_categories if c not in present]
                    why = (f"goal_categories {absent} are in no house of the {s.num_scenes}" if not present
                           else f"no start qualifies for {present} in its {s.num_scenes}")
                    raise ConfigError(f"sim.goal_categories: {why} house(s) of set {s.seed}; add categories, raise "
                                      "sim.num_scenes, or relax sim.start_geodesic_min / sim.goal_outside_start_room")
                setcache.store(self)
        return self._set

    def _read_set(self, path: Path) -> None:
        """Read the set of ``path`` (an episode file, or the cache's copy), its houses' specs beside it, and its goals,
        which each house takes when it is first built (`scene`): a process that only lists the episodes (a run's
        parent) builds no mesh, renderer or navigation grid."""
        data = read_objectnav(path)
        self._generator = generator_record(data, path)  # checked before any house is built from it
        self._set = data
        for key, goals in self._set.goals_by_category.items():
            for e in self._set.episodes:
                if goals_key(e.scene_id, e.object_category) == key:
                    if e.scene_id not in self._scenes and e.scene_id not in self._houses:
                        spec = path.parent / "scenes" / Path(e.scene_id).name
                        if spec.is_file():  # read now: a spec that cannot be read fails here, where a cached set is discarded
                            self._houses[e.scene_id] = House.load(spec)
                        elif _SCENE_RE.search(e.scene_id) is None:  # and a house that cannot be regenerated
                            raise ValueError(f"scene '{e.scene_id}' is not a procedural house (expected .../seed<N>/house<K>.house.json)")
                    if e.scene_id in self._scenes:
                        self._scenes[e.scene_id].set_goals(e.object_category, goals)
                    else:
                        self._file_goals.setdefault(e.scene_id, {})[e.object_category] = goals
                    break

    def episodes(self) -> list[EpisodeSpec]:
        return list(self.episode_set().episodes)

    def write_episodes(self, path: str | Path, shards: bool = False) -> Path:
        """Write the set as Habitat ObjectNav json.gz, plus each house's JSON spec under ``scenes/`` beside it."""
        path = Path(path)
        data = self.episode_set()
        for scene_id in sorted({e.scene_id for e in data.episodes}):
            self.scene(scene_id).house.save(path.parent / "scenes" / Path(scene_id).name)
        return write_objectnav(path, data, shards=shards)

    # ---------------------------------------------------------------- episode
    def reset(self, episode: EpisodeSpec, seed: int) -> Observation:
        self.episode_set()  # first: a file's goals and generator settings apply to its scenes
        scene = self.scene(episode.scene_id)
        for sid, other in self._scenes.items():
            if sid != episode.scene_id:
                other.renderer.release_buffers()
        x, y = float(episode.start_position[0]), float(episode.start_position[1])
        if not scene.nav.is_navigable(np.array([x, y])):
            raise ValueError(f"episode {episode.episode_id}: start ({x:.2f}, {y:.2f}) is not navigable in {episode.scene_id}")
        goal_ids = [g.object_id for g in scene.goals(episode.object_category)]
        self._ep = {
            "spec": episode, "scene": scene, "xy": np.array([x, y]), "yaw": float(episode.start_yaw_rad), "steps": 0,
            "path": 0.0, "collisions": 0, "stopped": False, "t": 0.0, "goal_ids": goal_ids, "goal_px_max": 0,
            "goal_lut": self._goal_lut(scene, goal_ids), "first_sighting": None,
            "house_from_ep": planar_pose(x, y, 0.0, float(episode.start_yaw_rad)),  # the start pose
        }
        self._ep["ep_from_house"] = np.linalg.inv(self._ep["house_from_ep"])
        self._ep["start_geo"] = scene.geodesic(episode.object_category, self._ep["xy"])
        return self._observe()

    def _observe(self) -> Observation:
        ep, s = self._ep, self.settings
        scene: Scene = ep["scene"]
        T_house = level_camera_pose(ep["xy"][0], ep["xy"][1], s.camera_height, ep["yaw"])
        out = self.frame_cache.get(FrameCache.key(scene.scene_id, T_house), lambda: scene.renderer.render_deferred(self.camera, T_house))
        if ep["goal_ids"]:
            ep["goal_px_max"] = max(ep["goal_px_max"], _goal_pixels(out["instance_ids"], ep["goal_lut"], 4) * 16)
            if ep["first_sighting"] is None and self._sighted(out["instance_ids"], out["depth_m"], ep["goal_lut"]):
                ep["first_sighting"] = int(ep["steps"])
        extra = {"room_ids": out["room_ids"], "room_types": {r.id: r.type for r in scene.house.rooms},
                 "goal_instance_ids": list(ep["goal_ids"]), "episode_from_house": ep["ep_from_house"].copy(),
                 "room_id": int(scene.house.room_at(ep["xy"])), "scene_id": scene.scene_id}
        truth = Truth(out["instance_ids"], scene.categories, extra)
        # the colour is shaded when something reads obs.rgb (real perception, a recording), not for oracle runs
        return DeferredObservation(out["rgb"].array, out["depth_m"], self.camera, ep["ep_from_house"] @ T_house, ep["t"], truth)

    @staticmethod
    def _goal_lut(scene: Scene, goal_ids: list[int]) -> np.ndarray:
        """(max instance id + 1,) bool: which instance ids are goal instances."""
        lut = np.zeros(max([0, *scene.categories, *goal_ids]) + 1, bool)
        lut[goal_ids] = True
        return lut

    def _sighted(self, ids: np.ndarray, depth: np.ndarray, lut: np.ndarray) -> bool:
        """Whether a goal instance covers ``sighting_min_fraction`` of the frame inside the depth range (module docstring)."""
        s = self.settings
        need = max(1, int(math.ceil(s.sighting_min_fraction * ids.size)))
        # float32, as numpy compares a float32 image with a Python float
        return _goal_pixels_in_range(ids, depth, lut, np.float32(s.depth_max), need) >= need

    def _try_move(self, d_xy: np.ndarray) -> bool:
        ep = self._ep
        target = ep["xy"] + d_xy
        if ep["scene"].nav.segment_free(ep["xy"], target):
            ep["path"] += float(np.linalg.norm(d_xy))
            ep["xy"] = target
            return True
        return False

    def act(self, command: Command) -> Observation:
        ep, s = self._ep, self.settings
        if ep is None:
            raise RuntimeError("act() before reset(): start an episode first")
        if ep["stopped"]:
            return self._observe()
        ep["steps"] += 1
        if isinstance(command, VelocityCommand):
            n = max(1, int(math.ceil(command.duration_s / VELOCITY_SUBSTEP_S)))
            dt, hit = command.duration_s / n, False
            for _ in range(n):
                ep["yaw"] += command.wz_radps * dt
                c, si = math.cos(ep["yaw"]), math.sin(ep["yaw"])
                d = np.array([c * command.vx_mps - si * command.vy_mps, si * command.vx_mps + c * command.vy_mps]) * dt
                if np.any(d != 0) and not self._try_move(d):
                    hit = True  # blocked: no sliding, the rotation still happens
            ep["collisions"] += int(hit)
            ep["t"] += command.duration_s
        else:
            a = Action(int(command))
            if a == Action.MOVE_FORWARD:
                d = s.forward_step_m * np.array([math.cos(ep["yaw"]), math.sin(ep["yaw"])])
                if not self._try_move(d):
                    ep["collisions"] += 1
            elif a == Action.TURN_LEFT:
                ep["yaw"] += math.radians(s.turn_deg)
            elif a == Action.TURN_RIGHT:
                ep["yaw"] -= math.radians(s.turn_deg)
            else:
                ep["stopped"] = True
            ep["t"] += s.action_duration_s
        ep["yaw"] = math.remainder(ep["yaw"], 2 * math.pi)
        return self._observe()

    def metrics(self) -> dict[str, Any]:
        """Habitat's ObjectNav measures plus diagnostics (see the module docstring for frames)."""
        ep, s = self._ep, self.settings
        if ep is None:
            return {}
        scene: Scene = ep["scene"]
        cat = ep["spec"].object_category
        d_t = scene.geodesic(cat, ep["xy"])
        L, P = ep["start_geo"], ep["path"]
        success = bool(ep["stopped"] and d_t < s.success_distance)
        denom = max(L, P)
        spl = (L / denom if denom > 0 else 1.0) if success else 0.0
        soft = max(0.0, 1.0 - d_t / L) if L > 0 and math.isfinite(d_t) else float(success)
        soft_spl = soft * (L / denom if denom > 0 else 1.0)
        near_cat, near_id = scene.nearest_instance(ep["xy"], NEAR_CATEGORY_M) if ep["stopped"] else (None, None)
        return {
            "success": success, "spl": float(spl), "soft_spl": float(soft_spl), "distance_to_goal": float(d_t),
            "path_length": float(P), "steps": int(ep["steps"]), "collisions": int(ep["collisions"]),
            "geodesic_start_to_goal": float(L), "stopped": bool(ep["stopped"]), "stopped_near_category": near_cat,
            "stopped_near_instance": near_id, "goal_pixels_max": int(ep["goal_px_max"]),
            "first_sighting_step": ep["first_sighting"],
        }

    # ---------------------------------------------------------------- ground truth for drawing
    def goal_positions(self) -> np.ndarray:
        """(K, 3) centres of the current episode's goal instances, episode frame (the frame of the observations)."""
        ep = self._ep
        goals = ep["scene"].goals(ep["spec"].object_category)
        pts = np.array([g.position for g in goals], float).reshape(-1, 3)
        return pts @ ep["ep_from_house"][:3, :3].T + ep["ep_from_house"][:3, 3]

    def view_points(self) -> np.ndarray:
        """(V, 2) view points of the current episode's goals, episode frame."""
        ep = self._ep
        vps = [g.view_points for g in ep["scene"].goals(ep["spec"].object_category)]
        pts = np.concatenate(vps) if vps else np.zeros((0, 3))
        return (pts @ ep["ep_from_house"][:3, :3].T + ep["ep_from_house"][:3, 3])[:, :2]

    def geodesic_to_goal(self, xy: np.ndarray) -> float:
        """Geodesic metres from ``xy`` (episode frame) to the nearest view point of the current goal; inf if
        unreachable or off the house. Ground truth, for benchmarks that bound what a perfect prior could do."""
        ep = self._ep
        house_from_ep = ep["house_from_ep"]  # not inverted per call: the diagnostics ask every step
        p = house_from_ep[:2, :2] @ np.asarray(xy, float)[:2] + house_from_ep[:2, 3]
        return float(ep["scene"].geodesic(ep["spec"].object_category, p))

    def goal_room_hops(self, xy: np.ndarray) -> int | None:
        """Doors between the room at ``xy`` (episode frame) and the nearest room holding a goal instance (0 = in one);
        None off the rooms or when no goal room is reachable. Ground truth, for the benchmark bound of a perfect
        room-level prior (``benchmarks/semantic_headroom.py``)."""
        from aecnav_plugins.sims.procedural.housestats import room_hops

        ep = self._ep
        house = ep["scene"].house
        house_from_ep = ep["house_from_ep"]  # not inverted per call: the diagnostics ask every step
        p = house_from_ep[:2, :2] @ np.asarray(xy, float)[:2] + house_from_ep[:2, 3]
        room = int(house.room_at(p))
        goal_ids = set(ep["goal_ids"])
        goal_rooms = {i.room_id for i in house.instances if i.id in goal_ids}
        return None if room < 0 or not goal_rooms else room_hops(house, room, goal_rooms)

    def set_agent_pose(self, x: float, y: float, yaw: float) -> Observation:
        """Put the agent at (x, y, yaw) of the house frame (tests and tools; adds no path length)."""
        if not self._ep["scene"].nav.is_navigable(np.array([x, y])):
            raise ValueError(f"({x:.2f}, {y:.2f}) is not navigable")
        self._ep["xy"], self._ep["yaw"] = np.array([float(x), float(y)]), float(yaw)
        return self._observe()

    def agent_pose_house(self) -> tuple[float, float, float]:
        """(x, y, yaw) of the agent in the house frame."""
        return float(self._ep["xy"][0]), float(self._ep["xy"][1]), float(self._ep["yaw"])

    def close(self) -> None:
        self.frame_cache.clear()
        self._scenes.clear()
        self._ep = None


@njit(cache=True, nogil=True)
def _is_goal(lut, v):
    """Whether instance id ``v`` is a goal instance of ``lut`` ((K,) bool; an id past its end is not)."""
    return v < lut.shape[0] and lut[max(v, 0)]


@njit(cache=True, nogil=True)
def _goal_pixels(ids, lut, stride):
    """How many pixels of every ``stride``-th row and column of ``ids`` ((H, W) instance ids) show a goal instance."""
    n = 0
    for i in range(0, ids.shape[0], stride):
        for j in range(0, ids.shape[1], stride):
            if _is_goal(lut, ids[i, j]):
                n += 1
    return n


@njit(cache=True, nogil=True)
def _goal_pixels_in_range(ids, depth, lut, depth_max, need):
    """How many pixels show a goal instance with depth in (0, depth_max), counted only as far as ``need``."""
    n = 0
    for i in range(ids.shape[0]):
        for j in range(ids.shape[1]):
            if _is_goal(lut, ids[i, j]):
                d = depth[i, j]
                if d > 0 and d < depth_max:
                    n += 1
                    if n >= need:
                        return n
    return n

"""HabitatWorld: Habitat ObjectNav through habitat-sim (sim backend ``habitat``).

Episodes come from the official json.gz files (``aecnav_cli.datasets``), selected by
``settings.scenes`` / ``categories`` / ``episodes`` (``datasets/select.py``). One simulator is kept
and reconfigured when the scene changes. Actions are habitat-sim's ``move_forward`` /
``turn_left`` / ``turn_right``; STOP and the step limit are the world's, as in habitat-lab's task.
Scoring is ``measures.py`` on habitat-sim's navmesh geodesic (``MultiGoalShortestPath`` to every view
point of the goal instances, and of OVON's child categories). Observations are in the episode frame
of ``kinds.py`` (``observe.py``); ``truth`` is the semantic sensor, with every instance that counts as
this episode's goal (OVON: the child categories' too) named by the episode's category.

``metrics()``: success, spl, soft_spl, distance_to_goal (m), path_length (m), geodesic_start_to_goal (m),
stopped, steps, collisions (the ``"collided"`` flag of what ``Simulator.step()`` returns), habitat_sim (its version).
The embedded houses run here too, once exported (``aecnav sim export --format habitat``; ``dataset: aecnav_procedural``). ``goal_positions()`` / ``view_points()`` give the
current goals in the episode frame, for drawing.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from aecnav_cli.datasets.frames import habitat_quat_from_yaw, world_to_habitat
from aecnav_cli.datasets.layouts import BENCHMARKS, episode_file, scene_file
from aecnav_cli.datasets.objectnav import ObjectGoal, ObjectNavSet, read_objectnav
from aecnav_cli.datasets.select import select_episodes
from aecnav_cli.errors import EpisodeFileError
from aecnav_cli.kinds import Action, CameraIntrinsics, Command, EpisodeSpec, Observation, VelocityCommand, World
from aecnav_plugins.sims.habitat import _hsim, rig
from aecnav_plugins.sims.habitat.measures import ObjectNavMeasures
from aecnav_plugins.sims.habitat.observe import episode_from_world, semantic_categories, to_observation
from aecnav_plugins.sims.habitat.settings import HabitatSettings


class HabitatWorld(World):
    """Habitat ObjectNav with the paper's rig and habitat-lab's scoring."""

    is_simulator = True

    def __init__(self, settings: HabitatSettings | None = None):
        self.settings = settings or HabitatSettings()
        s = self.settings
        self.benchmark = BENCHMARKS[s.dataset]
        self.camera = CameraIntrinsics.from_hfov(s.width, s.height, s.hfov_deg, s.depth_min, s.depth_max)
        self._hsim: Any = None
        self._common: Any = None
        self._sim: Any = None
        self._agent: Any = None
        self._scene_key: tuple | None = None
        self._categories: dict[int, str] | None = None
        self._by_suffix: dict[int, int] = {}
        self._set: ObjectNavSet | None = None
        self._ep: dict[str, Any] | None = None

    # ---------------------------------------------------------------- files and episodes
    def episodes_path(self) -> Path:
        """The episode file: ``settings.episodes_file``, or the benchmark's split under ``data_root``."""
        s = self.settings
        if s.episodes_file:
            return Path(s.episodes_file)
        return episode_file(self.benchmark, s.split or self.benchmark.split, s.data_root)

    def scenes_dir(self) -> Path:
        s = self.settings
        return Path(s.scenes_dir) if s.scenes_dir else Path(s.data_root) / "data" / "scene_datasets"

    def episode_set(self) -> ObjectNavSet:
        """The whole episode file, read and checked once."""
        if self._set is None:
            self._set = read_objectnav(self.episodes_path())
        return self._set

    def episodes(self) -> list[EpisodeSpec]:
        s = self.settings
        return select_episodes(self.episode_set().episodes, s.episodes, s.scenes, s.goal_categories, where="sim")

    def goals(self, episode: EpisodeSpec) -> list[ObjectGoal]:
        """The goal instances that count for ``episode`` (with OVON's child categories)."""
        return self.episode_set().goals_for(episode, children=self.benchmark.children)

    # ---------------------------------------------------------------- simulator
    def _load(self) -> None:
        if self._hsim is None:
            self._hsim, self._common = _hsim.load()

    def _dataset_config(self, episode: EpisodeSpec) -> str | None:
        raw = episode.info.get("scene_dataset_config")
        if not raw or raw == "default":
            return None
        p = Path(raw)
        if not p.is_absolute():
            p = Path(self.settings.data_root) / (raw[2:] if raw.startswith("./") else raw)
        if not p.is_file():
            raise EpisodeFileError(f"episode {episode.episode_id}: scene_dataset_config {p} does not exist; download the "
                                   "scene dataset's config (docs/benchmarks.md) or fix sim.data_root")
        return str(p)

    def _open_scene(self, episode: EpisodeSpec) -> None:
        self._load()
        hsim, s = self._hsim, self.settings
        path = scene_file(episode.scene_id, self.scenes_dir())
        if not path.is_file():
            raise EpisodeFileError(f"episode {episode.episode_id}: scene file {path} does not exist; download the scenes "
                                   "(docs/benchmarks.md) or set sim.scenes_dir")
        key = (str(path), self._dataset_config(episode))
        if key == self._scene_key:
            return
        cfg = rig.configuration(hsim, s, key[0], key[1])
        if self._sim is None:
            self._sim = hsim.Simulator(cfg)
        else:
            self._sim.reconfigure(cfg)
        if s.recompute_navmesh and not rig.recompute_navmesh(hsim, self._sim, s):
            raise RuntimeError(f"habitat-sim could not recompute the navmesh of {path}; set sim.recompute_navmesh: false")
        self._agent = self._sim.initialize_agent(0)
        self._scene_key = key
        self._categories, self._by_suffix = (None, {})
        if s.semantic_sensor:
            names, self._by_suffix = semantic_categories(getattr(self._sim, "semantic_scene", None))
            base = Path(episode.scene_id).name + "_"
            for gkey, goals in self.episode_set().goals_by_category.items():
                if gkey.startswith(base):  # the dataset's goal instances carry its category names
                    for g in goals:
                        sem = self._semantic_id(g)
                        if sem is not None:
                            names[sem] = g.object_category or gkey[len(base):]
            self._categories = names

    def _semantic_id(self, goal: ObjectGoal) -> int | None:
        i = goal.instance_id
        return None if i is None else self._by_suffix.get(i, i)

    def _pose(self) -> tuple[np.ndarray, list[float]]:
        state = self._agent.get_state()
        return np.asarray(state.position, float), [float(v) for v in self._common.quat_to_coeffs(state.rotation)]

    def _geodesic(self, position: np.ndarray, targets: np.ndarray) -> float:
        """habitat-lab's ``HabitatSim.geodesic_distance`` to the nearest of ``targets`` (V, 3), Habitat frame."""
        return rig.multi_goal_geodesic(self._hsim, self._sim.pathfinder, position, targets)

    # ---------------------------------------------------------------- episode
    def reset(self, episode: EpisodeSpec, seed: int) -> Observation:
        """Start ``episode`` (actuation is noise-free, as habitat-lab's ObjectNav, so ``seed`` changes nothing)."""
        self._open_scene(episode)
        hsim, s = self._hsim, self.settings
        state = hsim.AgentState()
        state.position = np.asarray(world_to_habitat(episode.start_position), np.float32)
        state.rotation = self._common.quat_from_coeffs(habitat_quat_from_yaw(episode.start_yaw_rad))
        self._agent.set_state(state)
        goals = self.goals(episode)
        # habitat-lab's DistanceToGoal (distance_to: VIEW_POINTS) measures to view points only: a goal without
        # any adds no target (it cannot be reached by stopping near its centre)
        targets = [world_to_habitat(g.view_points) for g in goals if len(g.view_points)]
        targets_h = np.concatenate(targets).astype(np.float32) if targets else np.zeros((0, 3), np.float32)
        measures = ObjectNavMeasures(lambda p: self._geodesic(p, targets_h), s.resolved_success_distance())
        pos, rot = self._pose()
        measures.reset(pos)
        goal_ids = sorted({i for i in (self._semantic_id(g) for g in goals) if i is not None})
        categories = None
        if self._categories is not None:  # OVON: a child category's instances are this episode's goal too
            categories = {**self._categories, **{i: episode.object_category for i in goal_ids}}
        self._ep = {"spec": episode, "measures": measures, "steps": 0, "collisions": 0, "ended": False, "t": 0.0,
                    "ep_from_world": episode_from_world(pos, rot), "goals": goals, "goal_ids": goal_ids,
                    "categories": categories}
        return self._observe(self._sim.get_sensor_observations())

    def _observe(self, raw: dict) -> Observation:
        ep = self._ep
        pos, rot = self._pose()
        self._last = to_observation(raw, pos, rot, self.camera, self.settings.camera_height, ep["ep_from_world"], ep["t"],
                                    ep["categories"], {"goal_instance_ids": list(ep["goal_ids"])})
        return self._last

    def act(self, command: Command) -> Observation:
        ep, s = self._ep, self.settings
        if ep is None:
            raise RuntimeError("act() before reset(): start an episode first")
        if isinstance(command, VelocityCommand):
            raise ValueError("the habitat backend takes discrete actions (STOP, MOVE_FORWARD, TURN_LEFT, TURN_RIGHT), "
                             "not velocity commands")
        if ep["ended"]:
            return self._last
        action = Action(int(command))
        ep["steps"] += 1
        ep["t"] += s.action_duration_s
        if action == Action.STOP:
            raw = self._sim.get_sensor_observations()
            ep["measures"].step(self._pose()[0], stop=True)
            ep["ended"] = True
        else:
            raw = self._sim.step(rig.ACTION_NAMES[action])
            ep["collisions"] += int(bool(raw.get("collided", False)))  # habitat-sim reports it in what step() returns
            ep["measures"].step(self._pose()[0])
        if ep["steps"] >= s.max_episode_steps:
            ep["ended"] = True  # habitat-lab's max_episode_steps: over, and not a STOP
        return self._observe(raw)

    def metrics(self) -> dict[str, Any]:
        ep = self._ep
        if ep is None:
            return {}
        return {**ep["measures"].as_dict(), "steps": int(ep["steps"]), "collisions": int(ep["collisions"]),
                "habitat_sim": _hsim.version(self._hsim)}

    # ---------------------------------------------------------------- ground truth for drawing
    def _to_episode(self, pts_world: np.ndarray) -> np.ndarray:
        T = self._ep["ep_from_world"]
        return pts_world @ T[:3, :3].T + T[:3, 3]

    def goal_positions(self) -> np.ndarray:
        """(K, 3) centres of the current episode's goal instances, episode frame."""
        pts = np.array([g.position for g in self._ep["goals"]], float).reshape(-1, 3)
        return self._to_episode(pts)

    def view_points(self) -> np.ndarray:
        """(V, 2) view points of the current episode's goals, episode frame."""
        vps = [g.view_points for g in self._ep["goals"]]
        pts = np.concatenate(vps) if vps else np.zeros((0, 3))
        return self._to_episode(pts)[:, :2]

    def close(self) -> None:
        if self._sim is not None:
            try:
                self._sim.close()
            finally:
                self._sim, self._agent, self._scene_key = None, None, None
        self._ep = None

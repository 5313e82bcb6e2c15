"""The paper's ObjectNav rig as a habitat-sim Configuration (habitat-lab objectnav_hm3d.yaml @v0.2.4).

640x480 RGB-D (and semantic) pinhole sensors, HFOV 79 deg, at [0, 0.88, 0] on the agent; agent
height 0.88 m, radius 0.18 m; move_forward 0.25 m, turn_left / turn_right 30 deg; no sliding.
Depth range and normalisation are applied in ``observe.py`` (habitat-sim returns raw metres).
Only habitat-sim calls are used; ``hsim`` is the imported module (or the tests' stand-in).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from aecnav_cli.kinds import Action
from aecnav_plugins.sims.habitat.settings import HabitatSettings

ACTION_NAMES = {Action.MOVE_FORWARD: "move_forward", Action.TURN_LEFT: "turn_left", Action.TURN_RIGHT: "turn_right"}
"""habitat-sim action names of the discrete actions (STOP is handled by the world, not the simulator)."""
SENSORS = (("rgb", "COLOR"), ("depth", "DEPTH"), ("semantic", "SEMANTIC"))
NAVMESH_MAX_CLIMB_M = 0.2
NAVMESH_MAX_SLOPE_DEG = 45.0
"""habitat-lab's navmesh defaults for the ObjectNav agent (habitat_simulator.py, default_agent_navmesh)."""


def sensor_specs(hsim: Any, s: HabitatSettings) -> list:
    """RGB, depth and (when ``s.semantic_sensor``) semantic pinhole sensors, all alike but for type."""
    specs = []
    for uuid, kind in SENSORS:
        if uuid == "semantic" and not s.semantic_sensor:
            continue
        spec = hsim.CameraSensorSpec()
        spec.uuid = uuid
        spec.sensor_type = getattr(hsim.SensorType, kind)
        spec.sensor_subtype = hsim.SensorSubType.PINHOLE
        spec.resolution = [s.height, s.width]
        spec.position = [0.0, s.camera_height, 0.0]
        spec.hfov = s.hfov_deg
        specs.append(spec)
    return specs


def configuration(hsim: Any, s: HabitatSettings, scene_path: str, scene_dataset_config: str | None = None) -> Any:
    """The ``habitat_sim.Configuration`` of one scene with the ObjectNav agent."""
    sim_cfg = hsim.SimulatorConfiguration()
    sim_cfg.scene_id = scene_path
    if scene_dataset_config and scene_dataset_config != "default":
        sim_cfg.scene_dataset_config_file = scene_dataset_config
    sim_cfg.gpu_device_id = s.resolved_gpu_device_id()
    sim_cfg.allow_sliding = s.allow_sliding
    sim_cfg.enable_physics = False
    agent = hsim.agent.AgentConfiguration()
    agent.height = s.agent_height
    agent.radius = s.agent_radius
    agent.sensor_specifications = sensor_specs(hsim, s)
    amounts = {"move_forward": s.forward_step_m, "turn_left": s.turn_deg, "turn_right": s.turn_deg}
    agent.action_space = {name: hsim.agent.ActionSpec(name, hsim.agent.ActuationSpec(amount=amounts[name]))
                          for name in ACTION_NAMES.values()}
    return hsim.Configuration(sim_cfg, [agent])


def recompute_navmesh(hsim: Any, sim: Any, s: HabitatSettings) -> bool:
    """Rebuild ``sim``'s navmesh for the configured agent, as habitat-lab >= 0.2.5 does; True on success."""
    nm = hsim.nav.NavMeshSettings()
    nm.set_defaults()
    nm.agent_radius, nm.agent_height = s.agent_radius, s.agent_height
    nm.agent_max_climb, nm.agent_max_slope = NAVMESH_MAX_CLIMB_M, NAVMESH_MAX_SLOPE_DEG
    return bool(sim.recompute_navmesh(sim.pathfinder, nm))


def multi_goal_geodesic(hsim: Any, pathfinder: Any, start_h: Any, ends_h: Any) -> float:
    """habitat-lab's ``HabitatSim.geodesic_distance``: navmesh metres from ``start_h`` (3,) to the nearest of
    ``ends_h`` (K, 3), Habitat frame; inf when there is no end or no path."""
    if len(ends_h) == 0:
        return math.inf
    path = hsim.MultiGoalShortestPath()
    path.requested_start = np.asarray(start_h, np.float32)
    path.requested_ends = np.asarray(ends_h, np.float32)
    found = pathfinder.find_path(path)
    d = float(path.geodesic_distance)
    return d if found and math.isfinite(d) else math.inf

"""Baking a navmesh for an exported house with habitat-sim (recast), and its geodesics.

Used by ``aecnav sim export --format habitat`` (``plugins/sims/procedural/habitat_export.py``) and by
``benchmarks/sim_agreement.py``. The agent is the ObjectNav one (radius, height of the procedural
settings); the climb is the embedded world's (``navgrid.CLIMB_M``, 5 cm; habitat-lab's default is
20 cm) and the voxels are 5 cm both ways (the embedded grid's cell; habitat-sim's default is 5 cm
wide, 20 cm high, which floats the agent up to 0.2 m above the floor), so the navmesh models the
same walkable floor as the embedded grid. No renderer is created: this runs in a second or two.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from aecnav_plugins.sims.habitat import _hsim

NAVMESH_CELL_M = 0.05
NAVMESH_MAX_SLOPE_DEG = 45.0


def navmesh_settings(hsim: Any, agent_radius: float, agent_height: float, max_climb: float) -> Any:
    nm = hsim.nav.NavMeshSettings()
    nm.set_defaults()
    nm.agent_radius, nm.agent_height = float(agent_radius), float(agent_height)
    nm.agent_max_climb, nm.agent_max_slope = float(max_climb), NAVMESH_MAX_SLOPE_DEG
    nm.cell_size, nm.cell_height = NAVMESH_CELL_M, NAVMESH_CELL_M
    return nm


class NavmeshBaker:
    """A renderer-less habitat-sim on one exported stage, its navmesh recomputed for the agent."""

    def __init__(self, glb: str | Path, scene_dataset_config: str | Path | None, settings: Any):
        from aecnav_plugins.sims.procedural.navgrid import CLIMB_M

        hsim, _ = _hsim.load()
        self._hsim = hsim
        sim_cfg = hsim.SimulatorConfiguration()
        sim_cfg.scene_id = str(glb)
        if scene_dataset_config:
            sim_cfg.scene_dataset_config_file = str(scene_dataset_config)
        sim_cfg.create_renderer = False
        sim_cfg.enable_physics = False
        sim_cfg.load_semantic_mesh = False
        agent = hsim.agent.AgentConfiguration()
        agent.sensor_specifications = []
        self.sim = hsim.Simulator(hsim.Configuration(sim_cfg, [agent]))
        nm = navmesh_settings(hsim, settings.agent_radius, settings.agent_height, CLIMB_M)
        if not self.sim.recompute_navmesh(self.sim.pathfinder, nm):
            raise RuntimeError(f"habitat-sim could not build a navmesh for {glb}")

    def save(self, path: str | Path) -> Path:
        self.sim.pathfinder.save_nav_mesh(str(path))
        return Path(path)

    def geodesic(self, start_h: np.ndarray, ends_h: np.ndarray) -> float:
        """Navmesh metres from ``start_h`` (3,) to the nearest of ``ends_h`` (K, 3), Habitat frame; inf if none."""
        from aecnav_plugins.sims.habitat.rig import multi_goal_geodesic

        return multi_goal_geodesic(self._hsim, self.sim.pathfinder, start_h, ends_h)

    def close(self) -> None:
        self.sim.close()

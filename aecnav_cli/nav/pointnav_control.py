"""``nav.control.type: pointnav``: VLFM's PointNav policy drives to the waypoints of the grid path (the paper's controller).

Everything but the choice of the action is the grid follower's (``control.py``): the initial spin,
the plan to the goal point (frontier or target), ``blocked``, the collision overlay and the stuck
recovery. Once it has a plan, the policy's goal is the path point ``pointnav_waypoint_m`` ahead
(the end when nearer), as (rho metres, theta radians left-positive) in the robot frame, and it acts
on the step's depth. Its recurrent state starts over when the goal point (not the waypoint) moves by
more than 0.1 m, VLFM's rule. The policy's STOP (it thinks it is there) becomes the grid follower's
action: the controller never stops, the agent does. Imports torch.
"""

from __future__ import annotations

import math

import numpy as np

from aecnav_cli.kinds import Action
from aecnav_cli.nav.control import Controller, wrap
from aecnav_cli.nav.explore import path_length_cells
from aecnav_cli.nav.maps import TopDownMaps
from aecnav_cli.nav.params import ControlConfig, MapConfig

GOAL_MOVED_M = 0.1
"""VLFM resets the policy's memory when its goal moves by more than this."""


class PointNavFollower(Controller):
    """The grid follower's plan, VLFM's PointNav policy's actions. ``policy_steps`` counts the actions the policy chose."""

    def __init__(self, cfg: ControlConfig, map_cfg: MapConfig, policy=None):
        from aecnav_cli.nav.pointnav_policy import PointNavController, load_pointnav

        if policy is None:
            policy, _ = load_pointnav(cfg.pointnav_weights)
        self.policy = PointNavController(policy)
        self._depth: np.ndarray | None = None
        super().__init__(cfg, map_cfg)

    def reset(self) -> None:
        super().reset()
        self.policy.reset()
        self._goal: np.ndarray | None = None
        self.policy_steps = 0
        self.last_waypoint: np.ndarray | None = None
        """(2,) world metres: the policy's goal on the last step it acted, or None."""

    def observe(self, obs) -> None:
        self._depth = obs.depth_m

    def toward(self, goal_xy, maps: TopDownMaps, agent_xy, agent_yaw_rad: float) -> Action:
        recovering = bool(self._recovery)
        grid = super().toward(goal_xy, maps, agent_xy, agent_yaw_rad)
        if goal_xy is None or self.blocked or self.path_cells is None or recovering or self._escape_yaw is not None \
                or self._depth is None or self.spinning():
            return grid  # the grid follower's own moves: spin, look around, recover
        goal = np.asarray(goal_xy, float)
        if self._goal is None or float(np.hypot(*(goal - self._goal))) > GOAL_MOVED_M:
            self.policy.reset()
        self._goal = goal
        wp = self._waypoint(maps, np.asarray(agent_xy, float))
        d = wp - np.asarray(agent_xy, float)
        rho, theta = float(np.hypot(*d)), wrap(math.atan2(d[1], d[0]) - agent_yaw_rad)
        action = self.policy.act(self._depth, rho, theta)
        self.last_waypoint = wp
        if action == Action.STOP:
            return grid
        self.policy_steps += 1
        self._history[-1] = (self._history[-1][0], action)  # the stuck test counts the action taken
        self._last = (self._last[0], self._last[1], action)
        return action

    def _waypoint(self, maps: TopDownMaps, agent_xy: np.ndarray) -> np.ndarray:
        """The path point ``pointnav_waypoint_m`` along the plan from its point nearest the agent (world metres)."""
        plan = self.path_cells
        xy = maps.cell_to_world(plan)
        s = path_length_cells(plan) * self.map_cfg.cell_size
        i0 = int(np.argmin(np.hypot(*(xy - agent_xy).T)))
        j = min(int(np.searchsorted(s, s[i0] + self.cfg.pointnav_waypoint_m)), len(plan) - 1)
        return xy[j]

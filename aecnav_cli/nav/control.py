"""Getting there: the initial spin and path following with Habitat's discrete actions (METHOD.md Sec. 5).

Each call plans a shortest path on the navigable grid (minus a controller-owned overlay of cells
found blocked by collisions) to the goal, or to the reachable cell nearest it when the goal itself is
not navigable (an object), and turns toward a look-ahead point on the path or moves forward. It never
returns STOP: stopping is the agent's decision.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

from aecnav_cli.kinds import Action
from aecnav_cli.nav._grid_paths import paths_from
from aecnav_cli.nav.explore import path_length_cells
from aecnav_cli.nav.maps import TopDownMaps, disk_kernel
from aecnav_cli.nav.params import ControlConfig, MapConfig

GOAL_REACH_M = 1.0
"""The goal counts as reachable when a reachable cell lies this close to it; else ``blocked``."""
ARRIVED_M = 0.2
"""Closer than this to the planned end cell the agent has arrived and only turns to face the goal."""
BUMP_M = 0.02
"""A MOVE_FORWARD that moved the agent less than this hit something: the cells ahead are blocked."""
RECOVERY = (Action.TURN_RIGHT, Action.TURN_RIGHT, Action.TURN_RIGHT, Action.MOVE_FORWARD)
"""What the controller does once it is stuck without a collision to explain it (after re-planning)."""


def wrap(a: float) -> float:
    """An angle wrapped to (-pi, pi]."""
    return math.atan2(math.sin(a), math.cos(a))


class Controller:
    """Discrete-action path follower with the initial 360 deg turn and stuck recovery.

    Collisions (a MOVE_FORWARD that did not move the agent) block the cells ahead in ``overlay`` and
    are remembered per spot: the next forward move from there tries the nearest heading on the
    turn grid that has not failed yet, so a wedged agent probes its way out.

    Attributes:
        path_cells: (P, 2) int global (row, col) of the current plan, agent first, or None.
        blocked: True when the last goal was unreachable (the agent should pick another goal).
        arrived: True when the last call found the agent at the end of its path: no reachable cell
            lies nearer the goal (the agent only turns to face it).
        overlay: (N, N) bool, cells found blocked by collisions; planning avoids them.
    """

    def __init__(self, cfg: ControlConfig | None = None, map_cfg: MapConfig | None = None):
        self.cfg = cfg or ControlConfig()
        self.map_cfg = map_cfg or MapConfig()
        n = self.map_cfg.size_cells
        self.overlay = np.zeros((n, n), bool)
        self._bump_disk = disk_kernel(self.map_cfg.agent_radius / self.map_cfg.cell_size).astype(bool)
        self.reset()

    @property
    def spin_steps(self) -> int:
        """Turns of the initial full circle (12 at 30 deg)."""
        return int(round(360.0 / self.cfg.turn_deg)) if self.cfg.initial_spin else 0

    def reset(self) -> None:
        """A new episode: the spin starts over, the overlay and the history are cleared."""
        self.overlay.fill(False)
        self.path_cells: np.ndarray | None = None
        self.blocked = False
        self.arrived = False
        self.stuck_count = 0
        self._spun = 0
        self._history: deque = deque(maxlen=self.cfg.stuck_steps)
        self._last: tuple[np.ndarray, float, Action] | None = None
        self._recovery: list[Action] = []
        self._bump_yaws: list[float] = []  # headings whose MOVE_FORWARD failed at the current spot
        self._escape_yaw: float | None = None  # a heading to turn to and try after a bump

    def observe(self, obs) -> None:
        """The frame of this step, before ``toward`` (the grid follower needs none; ``type: pointnav`` reads its depth)."""

    def spinning(self) -> bool:
        """True while the initial 360 deg turn is in progress."""
        return self._spun < self.spin_steps

    # ---------------------------------------------------------------------------------------
    def toward(self, goal_xy: np.ndarray | None, maps: TopDownMaps, agent_xy, agent_yaw_rad: float) -> Action:
        """The next action toward ``goal_xy`` ((2,) world metres; None = no goal: look around).

        agent_xy: (2,) world metres; agent_yaw_rad: heading, counter-clockwise from world x.
        Sets ``path_cells`` and ``blocked``. Never returns STOP.
        """
        agent_xy = np.asarray(agent_xy, dtype=np.float64)
        if self.spinning():
            self._spun += 1
            self._remember(agent_xy, agent_yaw_rad, Action.TURN_LEFT)
            return Action.TURN_LEFT
        self._check_bump(agent_xy, agent_yaw_rad, maps)
        self.arrived = False
        if goal_xy is None:
            self.path_cells, self.blocked = None, True
            return self._remember(agent_xy, agent_yaw_rad, Action.TURN_LEFT)
        if self._stuck():
            # re-plan around the cells ahead (blocked in the overlay), after turning away
            self.stuck_count += 1
            self._history.clear()
            self._recovery = list(RECOVERY)
            self._paint(maps.world_to_cell(agent_xy + self._ahead_m() * np.array([math.cos(agent_yaw_rad), math.sin(agent_yaw_rad)])))
        plan = self._plan(np.asarray(goal_xy, dtype=np.float64), maps, agent_xy)
        if self._recovery:
            return self._remember(agent_xy, agent_yaw_rad, self._recovery.pop(0))
        if plan is None:
            return self._remember(agent_xy, agent_yaw_rad, Action.TURN_LEFT)
        path_xy = maps.cell_to_world(plan)
        end_xy = path_xy[-1]
        if np.hypot(*(end_xy - agent_xy)) < ARRIVED_M:
            # arrived: face the goal itself (an object beyond the last free cell), else look around
            self.arrived = True
            to_goal = np.asarray(goal_xy, dtype=np.float64) - agent_xy
            if np.hypot(*to_goal) < ARRIVED_M:
                return self._remember(agent_xy, agent_yaw_rad, Action.TURN_LEFT)
            return self._remember(agent_xy, agent_yaw_rad, self._turn_to(math.atan2(to_goal[1], to_goal[0]), agent_yaw_rad, Action.TURN_LEFT))
        aim = self._aim(plan, path_xy, agent_xy, maps)
        d = aim - agent_xy
        bearing = math.atan2(d[1], d[0])
        action = self._turn_to(bearing, agent_yaw_rad, Action.MOVE_FORWARD)
        if self._escape_yaw is None and action == Action.MOVE_FORWARD and self._bumped(agent_yaw_rad):
            self._escape_yaw = self._escape_heading(bearing, agent_yaw_rad)
        if self._escape_yaw is not None:
            action = self._turn_to(self._escape_yaw, agent_yaw_rad, Action.MOVE_FORWARD)
            if action == Action.MOVE_FORWARD:
                self._escape_yaw = None
        return self._remember(agent_xy, agent_yaw_rad, action)

    def face(self, point_xy: np.ndarray, agent_xy, agent_yaw_rad: float, replaces_last: bool = False) -> Action | None:
        """The turn toward ``point_xy`` ((2,) world metres), or None when the heading is within half a
        turn of it (or the agent stands on it). The turn is remembered as the step's action, in place
        of this step's ``toward`` action when ``replaces_last``, so stuck and bump checks see it."""
        agent_xy = np.asarray(agent_xy, dtype=np.float64)
        d = np.asarray(point_xy, dtype=np.float64)[:2] - agent_xy
        if np.hypot(*d) < 1e-6:
            return None
        action = self._turn_to(math.atan2(d[1], d[0]), agent_yaw_rad, Action.STOP)
        if action == Action.STOP:
            return None
        if replaces_last and self._history:
            self._history.pop()
        return self._remember(agent_xy, agent_yaw_rad, action)

    def _bumped(self, yaw: float) -> bool:
        """Whether moving forward along ``yaw`` already failed at the current spot."""
        half = math.radians(self.cfg.turn_deg) / 2.0
        return any(abs(wrap(yaw - b)) < half for b in self._bump_yaws)

    def _escape_heading(self, bearing: float, yaw: float) -> float | None:
        """The turn-grid heading closest to ``bearing`` that has not bumped here (None: all did)."""
        step = math.radians(self.cfg.turn_deg)
        n = max(int(round(2 * math.pi / step)), 1)
        options = [yaw + k * step for k in range(1, n)]
        options = [h for h in options if not self._bumped(h)]
        if not options:
            self._bump_yaws = []  # every direction failed: start probing afresh
            return None
        return min(options, key=lambda h: abs(wrap(h - bearing)))

    # ---------------------------------------------------------------------------------------
    def _turn_to(self, bearing: float, yaw: float, otherwise: Action) -> Action:
        """Turn toward ``bearing`` if the heading error exceeds half a turn, else ``otherwise``."""
        err = wrap(bearing - yaw)
        if abs(err) > math.radians(self.cfg.turn_deg) / 2.0:
            return Action.TURN_LEFT if err > 0 else Action.TURN_RIGHT
        return otherwise

    def _aim(self, plan: np.ndarray, path_xy: np.ndarray, agent_xy: np.ndarray, maps: TopDownMaps) -> np.ndarray:
        """The farthest path point at most ``lookahead`` along the path that the agent sees in a
        straight navigable line (so cutting a corner never leaves the navigable map)."""
        cs = self.map_cfg.cell_size
        s = path_length_cells(plan) * cs
        i0 = int(np.argmin(np.hypot(*(path_xy - agent_xy).T)))
        j = min(int(np.searchsorted(s, s[i0] + self.cfg.lookahead)), len(plan) - 1)
        for k in range(j, i0, -1):
            n = int(np.ceil(np.hypot(*(path_xy[k] - agent_xy)) / (0.5 * cs))) + 1
            pts = maps.world_to_cell(agent_xy + np.linspace(0.0, 1.0, n)[:, None] * (path_xy[k] - agent_xy))[1:]
            # (the agent's own cell may be off the navigable map; the cells it drives over may not)
            if (maps.navigable[pts[:, 0], pts[:, 1]] & ~self.overlay[pts[:, 0], pts[:, 1]]).all():
                return path_xy[k]
        return path_xy[min(i0 + 1, len(plan) - 1)]

    def _plan(self, goal_xy: np.ndarray, maps: TopDownMaps, agent_xy: np.ndarray) -> np.ndarray | None:
        """Shortest path (global cells) to the reachable cell nearest the goal; sets ``blocked``."""
        self.path_cells, self.blocked = None, True
        end = self._reach(goal_xy, maps, agent_xy, self.overlay)
        if end is None and self.overlay.any() and self._reach(goal_xy, maps, agent_xy, None) is not None:
            # the collision memory walls the agent in (blobs painted at a door): forget it
            self.overlay.fill(False)
            end = self._reach(goal_xy, maps, agent_xy, self.overlay)
        if end is None:
            return None
        self.blocked = False
        self.path_cells = end[0].path_to(end[1])
        return self.path_cells

    def _reach(self, goal_xy, maps: TopDownMaps, agent_xy, overlay):
        """(path field, crop end cell) of the reachable cell nearest the goal, or None."""
        cs = self.map_cfg.cell_size
        field = paths_from(maps, agent_xy, overlay, need=maps.world_to_cell(goal_xy))
        if field is None:
            return None
        goal_rc = maps.world_to_cell(goal_xy) - field.origin
        end = field.nearest_reached(goal_rc, int(math.ceil(GOAL_REACH_M / cs)))
        if end is None or np.hypot(*(end - goal_rc)) * cs > GOAL_REACH_M:
            return None
        return field, end

    def _remember(self, xy: np.ndarray, yaw: float, action: Action) -> Action:
        self._history.append((xy.copy(), action))
        self._last = (xy.copy(), yaw, action)
        return action

    def _check_bump(self, xy: np.ndarray, yaw: float, maps: TopDownMaps) -> None:
        """After a MOVE_FORWARD that went nowhere, block the cells just ahead in the overlay."""
        if self._last is None or self._last[2] != Action.MOVE_FORWARD:
            return
        prev_xy, prev_yaw, _ = self._last
        if np.hypot(*(xy - prev_xy)) >= BUMP_M:
            self._bump_yaws = []  # it moved: the headings that failed elsewhere do not matter here
            return
        self._bump_yaws.append(prev_yaw)
        ahead = prev_xy + self._ahead_m() * np.array([math.cos(prev_yaw), math.sin(prev_yaw)])
        self._paint(maps.world_to_cell(ahead))

    def _ahead_m(self) -> float:
        """Where the unseen obstacle ahead is assumed: just beyond the agent's radius (its own cell
        stays outside the painted disk)."""
        return self.map_cfg.agent_radius + self.map_cfg.cell_size

    def _paint(self, rc: np.ndarray) -> None:
        """Mark an agent-radius disk around cell ``rc`` (global) in the overlay."""
        n = self.map_cfg.size_cells
        k = self._bump_disk.shape[0] // 2
        r, c = int(rc[0]), int(rc[1])
        r0, r1, c0, c1 = max(r - k, 0), min(r + k + 1, n), max(c - k, 0), min(c + k + 1, n)
        if r0 < r1 and c0 < c1:
            self.overlay[r0:r1, c0:c1] |= self._bump_disk[r0 - (r - k) : r1 - (r - k), c0 - (c - k) : c1 - (c - k)]

    def _stuck(self) -> bool:
        """No progress over stuck_steps actions of which at least half were MOVE_FORWARD."""
        h = self._history
        if len(h) < self.cfg.stuck_steps:
            return False
        forwards = sum(a == Action.MOVE_FORWARD for _, a in h)
        if forwards * 2 < len(h):
            return False
        pts = np.array([p for p, _ in h])
        return float(np.max(np.hypot(*(pts - pts[0]).T))) < self.cfg.stuck_progress


def make_controller(cfg: ControlConfig, map_cfg: MapConfig) -> Controller:
    """The controller ``cfg.type`` names: the grid follower, or VLFM's PointNav policy on its waypoints (imports torch)."""
    if cfg.type == "pointnav":
        from aecnav_cli.nav.pointnav_control import PointNavFollower

        return PointNavFollower(cfg, map_cfg)
    return Controller(cfg, map_cfg)

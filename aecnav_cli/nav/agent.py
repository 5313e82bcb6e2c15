"""The AECNav agent: one step of the loop of paper Sec. III, each stage timed (Table VII).

    features   = encoder.encode(obs)                            # Sec. III-A, once per frame
    detections = detector.detect(obs, features) if gate.is_open(features) else []
    maps.integrate(depth, camera, pose, features.scene_score)   # occupancy, explored, value map
    evidence.update(detections, obs, gate_open)                 # Sec. III-B, log-odds beliefs
    target     = evidence.committed()
    STOP if evidence.should_stop(agent_xy)
    goal       = target's nearest point if target else best frontier (Sec. III-C, Eq. 8)
    action     = controller.toward(goal)

The agent never reads ``obs.truth``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from aecnav_cli.kinds import Action, Detector, Encoder, Observation
from aecnav_cli.nav.confusers import ConfuserTable, load_confusers
from aecnav_cli.nav.control import make_controller
from aecnav_cli.nav.evidence import Cluster, Evidence
from aecnav_cli.nav.explore import Explorer
from aecnav_cli.nav.maps import TopDownMaps
from aecnav_cli.nav.params import NavConfig
from aecnav_cli.nav.perception import Gate, perceive
from aecnav_cli.nav.timing import StageTimer

STAGES = ("perception", "evidence", "mapping", "planning", "scheduling")
"""The per-step timers: the neural networks, belief update, maps, explorer + path planning, decisions."""

_FRONTIER_RETRIES = 3  # frontiers tried per step when the controller reports one unreachable
_MAX_FACE_TURNS = 6  # turns in a row toward a committed cluster before STOP: 6 x 30 deg face any bearing


class Agent:
    """Evidence-gated perception, evidence consolidation and active evidence acquisition in one loop."""

    def __init__(self, nav: NavConfig, encoder: Encoder, detector: Detector, confusers: ConfuserTable | None = None):
        self.nav = nav
        self.encoder = encoder
        self.detector = detector
        self.confuser_table = confusers
        self.gate = Gate(nav.gate)
        self.evidence = Evidence(nav.evidence)
        self.maps = TopDownMaps(nav.map)
        self.explorer = Explorer(nav.explore, nav.map)
        self.controller = make_controller(nav.control, nav.map)
        self.timer = StageTimer(STAGES)
        self.goal = ""
        self.confusers: list[str] = []
        self.steps = 0
        self.last_reason = ""
        """Why the last action was chosen ("initial spin", "explore", "approach cluster 3", "target reached", "no frontiers")."""
        self._snapshot: dict[str, Any] = {}
        self._face_turns = 0
        self.last_features = None
        self.last_detections: list = []

    @property
    def timings_ms(self) -> dict[str, list[float]]:
        """Stage -> milliseconds per step, stages as in ``STAGES``."""
        return self.timer.ms

    def reset(self, goal: str, seed: int) -> None:
        """A new episode for ``goal``: look up its confusers, prompt the backends, clear every map and belief."""
        if self.confuser_table is None:
            self.confuser_table = load_confusers()
        self.goal = goal
        self.confusers = self.confuser_table.lookup(goal)
        self.encoder.reset(goal, list(self.confusers), seed)
        self.detector.reset(goal, list(self.confusers), seed)
        self.gate.reset()
        self.evidence.reset(goal)
        self.maps.reset()
        self.explorer.reset()
        self.controller.reset()
        self.timer.reset()
        self.steps = 0
        self.last_reason = ""
        self._face_turns = 0
        self._snapshot = {}

    def step(self, obs: Observation) -> Action:
        """One decision from one RGB-D frame."""
        t = self.timer
        with t.stage("perception"):  # one encoder pass; the detector only when the gate opens
            seen = perceive(obs, self.encoder, self.detector, self.gate)
        features, detections, gate_open = seen.features, seen.detections, seen.gate_open
        self.last_features, self.last_detections = features, detections  # what this step saw, for recordings
        with t.stage("mapping"):
            self.maps.integrate(obs.depth_m, obs.camera, obs.pose_world_from_cam, features.scene_score)
        with t.stage("evidence"):
            self.evidence.update(detections, obs, gate_open)

        xy, yaw = obs.position_xy, obs.yaw_rad
        observe = getattr(self.controller, "observe", None)  # (tests swap in controllers without it)
        if observe is not None:
            observe(obs)  # the frame, for a controller that acts on it (nav.control.type: pointnav)
        with t.stage("scheduling"):
            target = self.evidence.committed()
            stop = self.evidence.should_stop(xy)
        goal_xy, frontier_xy, planned = None, None, False
        if stop:
            action, self.last_reason = Action.STOP, f"target reached (cluster {target.id})"
        else:
            stuck_before = getattr(self.controller, "stuck_count", 0)
            with t.stage("planning"):
                action, goal_xy, frontier_xy = self._navigate(target, xy, yaw)
            planned = True
            if getattr(self.controller, "stuck_count", 0) > stuck_before:
                self.last_reason += " (stuck: recovering)"
            elif self._at_reach_end(target, xy):
                stop = True
                action, self.last_reason = Action.STOP, f"target reached (cluster {target.id}, nearest reachable)"
        if not stop:
            self._face_turns = 0
        elif self.nav.evidence.look_at_target and self._face_turns < _MAX_FACE_TURNS:
            # face the cluster before STOP, so that the last frames' evidence comes from views of it
            face = getattr(self.controller, "face", None)  # (tests swap in controllers without it)
            turn = None if face is None else face(target.approach_points_w[:, :2].mean(axis=0), xy, yaw, replaces_last=planned)
            if turn is not None:
                self._face_turns += 1
                action, self.last_reason = turn, f"face cluster {target.id}"
        t.end_step()
        self.steps += 1
        self._record(action, features, gate_open, len(detections), goal_xy, frontier_xy)
        return action

    def _at_reach_end(self, target: Cluster | None, xy: np.ndarray) -> bool:
        """The stop rule with ``reach_stop_m`` for its distance: the approach to ``target`` ended at
        the reachable cell nearest it (the controller arrived) within reach_stop_m of it."""
        cfg = self.nav.evidence
        if target is None or cfg.reach_stop_m <= 0 or not self.last_reason.startswith("approach cluster"):
            return False
        if not getattr(self.controller, "arrived", False) or target.distance_xy(xy) > cfg.reach_stop_m:
            return False
        return self.evidence.window_holds(target)

    def _navigate(self, target: Cluster | None, xy: np.ndarray, yaw: float):
        """The goal point and the action toward it: the committed cluster, else the best frontier."""
        if self.controller.spinning():
            self.last_reason = "initial spin"
            return self.controller.toward(None, self.maps, xy, yaw), None, None
        if target is not None:
            goal_xy = target.nearest_point_xy(xy)
            action = self.controller.toward(goal_xy, self.maps, xy, yaw)
            if not self.controller.blocked:
                self.last_reason = f"approach cluster {target.id}"
                return action, goal_xy, None
            # the committed cluster cannot be reached from here: explore until it can
        for _ in range(_FRONTIER_RETRIES):
            # plan around the cells the controller found blocked by collisions, as it does itself
            frontier = self.explorer.best_frontier(self.maps, xy, yaw, blocked=getattr(self.controller, "overlay", None))
            if frontier is None:
                self.last_reason = "no frontiers" + (" (target unreachable)" if target is not None else "")
                return Action.STOP, None, None
            goal_xy = self.maps.cell_to_world(frontier.target_cell)
            action = self.controller.toward(goal_xy, self.maps, xy, yaw)
            if not self.controller.blocked:
                self.last_reason = "explore" + (" (target unreachable)" if target is not None else "")
                return action, goal_xy, goal_xy
            self.explorer.exclude(frontier.target_cell)
        self.last_reason = "explore (frontiers unreachable)"
        return action, goal_xy, goal_xy

    def _record(self, action: Action, features, gate_open: bool, n_det: int, goal_xy, frontier_xy) -> None:
        committed = self.evidence.committed()
        self._snapshot = {
            "step": self.steps,
            "action": action.name,
            "reason": self.last_reason,
            "gate_open": bool(gate_open),
            "patch_score": features.patch_score,
            "scene_score": float(features.scene_score),
            "detections": n_det,
            "clusters": [
                {
                    "id": c.id,
                    "centroid": [float(v) for v in c.centroid],
                    "belief": float(c.belief),
                    "score": float(self.evidence.score(c)),
                    "n_obs": c.n_obs,
                    "label": c.best_label,
                    "committed": committed is not None and c.id == committed.id,
                }
                for c in self.evidence.clusters
            ],
            "goal_xy": None if goal_xy is None else [float(v) for v in goal_xy],
            "frontier_target_xy": None if frontier_xy is None else [float(v) for v in frontier_xy],
        }

    def snapshot(self) -> dict[str, Any]:
        """Plain data about the last step, for recordings and logs."""
        return dict(self._snapshot)

    def stats(self) -> dict[str, Any]:
        """Episode counters for the result line: gate calls and skips, clusters, discarded detections."""
        return {
            "gate_calls": self.gate.calls,
            "gate_skips": self.gate.skips,
            "gate_skip_rate": self.gate.skip_rate,
            "clusters": len(self.evidence.clusters),
            "detections_dropped": self.evidence.n_dropped,
            "confusers": list(self.confusers),
        }

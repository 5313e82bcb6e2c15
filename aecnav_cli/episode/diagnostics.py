"""Per-episode diagnostics: what the agent committed to, what the truth was, and where it ended.

An :class:`EpisodeDiagnostics` is a step observer (:mod:`aecnav_cli.episode.observers`) the runner
adds to every episode; its :meth:`EpisodeDiagnostics.result` goes into the episode's result line as
``diagnostics`` (a few KB: series are subsampled, histories capped). ``aecnav failures DIR``
(:mod:`aecnav_cli.bench.failures`) reads it; docs/failures.md explains the fields.

Ground truth comes from the world (``obs.truth``, ``view_points()``, ``goal_positions()``,
``geodesic_to_goal()``, each only where the world has it): a cluster's true instance is the majority
instance under the masks of the detections that joined it. The agent is read through its public
attributes (``evidence.clusters``, ``evidence.committed()``, ``evidence.last_assignments``,
``last_detections``), every one optional, so a stand-in agent gets the fields it can give. Nothing
here reads a clock: two runs of one episode give the same diagnostics.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from aecnav_cli.kinds import Action

VERSION = 1
"""Bumped when a field changes meaning; the failure report reads what it knows."""
SERIES_STRIDE_STEPS = 10
"""Distance to the goal is kept every this many steps (and at the last step); goal-in-view per window of as many."""
NEAR_GOAL_M = 0.25
"""An episode "at the goal" ends within this distance of a view point of its goal (issue 31's check)."""
MAX_BELIEF_POINTS = 40
"""A cluster's belief history keeps at most this many (step, belief) points (the first, the last and the peak always)."""
MAX_GOAL_CLUSTERS = 3
"""Clusters on a goal instance kept, highest peak belief first."""
MAX_COMMITMENTS = 20
"""Changes of the committed cluster kept, the first ones."""
GOAL_SHARE = 0.5
"""A cluster is on the goal when its majority instance is a goal instance or this share of its pixels is."""
MIXED_SHARE = 0.2
"""A cluster with at least this share of its pixels on a goal instance counts among the goal's clusters."""
_TRUTH_STRIDE = 4  # truth images are read every 4th pixel in each direction (counts are scaled back)
_BELIEF_EPS = 1e-6  # a belief that moved less than this is not a new history point


def _norm(category: Any) -> str:
    return str(category).strip().lower().replace("_", " ")


def _r(x: float, nd: int = 3) -> float | None:
    return None if x is None or not math.isfinite(float(x)) else round(float(x), nd)


class EpisodeDiagnostics:
    """Watches one episode (built after ``world.reset``); :meth:`result` gives its ``diagnostics`` record."""

    def __init__(self, world: Any, goal_category: str) -> None:
        self.goal = str(goal_category)
        self.view_points_xy = _call(world, "view_points", (0, 2))[:, :2]
        self.goal_centres = _call(world, "goal_positions", (0, 3))[:, :2]
        self._geodesic = getattr(world, "geodesic_to_goal", None)
        self._goal_ids: np.ndarray | None = None
        self._goal_lut = np.zeros(1, bool)  # goal instance id -> True, for the per-step pixel count
        self._categories: dict[int, str] = {}
        self.distance_m: list[float] = []
        self.goal_px: list[int] = []
        self.has_truth = False
        self.beliefs: dict[int, list[tuple[int, float]]] = {}
        self.votes: dict[int, dict[int, int]] = {}
        self.commitments: list[tuple[int, int | None]] = []
        self._committed_steps: dict[int, list[int]] = {}  # id -> [first step, last step] committed
        self._last: dict[str, Any] | None = None
        self._clusters: dict[int, Any] = {}
        self.cluster_m: list[float] = []  # per step, top-down metres to the committed cluster's nearest point (nan: none)
        self.confident: list[bool] = []  # per step, the stop rule's belief test held for the committed cluster
        self.near: list[bool] = []  # per step, the stop rule's distance test held (stop_distance, or reach_stop_m at a path's end)
        self._reach_stop_m = 0.0
        self._stop_cfg: tuple[float, int] | None = None  # (stop_distance, stop_hits) of the agent's evidence settings

    # -- the observer ------------------------------------------------------------------------

    def add_step(self, step: int, obs: Any, agent: Any, action: Any, stage_ms: Any = None,
                 goal_positions_xy: Any = None) -> None:
        """Fold one step in: distance to the goal, goal pixels, beliefs, detections' true instances."""
        truth = getattr(obs, "truth", None)
        xy = np.asarray(obs.position_xy, float)
        self.distance_m.append(self._distance(xy))
        self.goal_px.append(self._goal_pixels(truth) if truth is not None else 0)
        evidence = getattr(agent, "evidence", None)
        clusters = list(getattr(evidence, "clusters", None) or [])
        for c in clusters:
            cid, belief = int(c.id), float(getattr(c, "belief", 0.0))
            hist = self.beliefs.setdefault(cid, [])
            if not hist or abs(hist[-1][1] - belief) > _BELIEF_EPS:
                hist.append((step, belief))
            self._clusters[cid] = c
        if truth is not None:
            self._vote(truth, getattr(agent, "last_detections", None) or [],
                       getattr(evidence, "last_assignments", None) or [])
        committed = evidence.committed() if evidence is not None and hasattr(evidence, "committed") else None
        cid = getattr(committed, "id", None)
        cid = int(cid) if isinstance(cid, (int, np.integer)) else None
        if (self.commitments[-1][1] if self.commitments else None) != cid:
            self.commitments.append((step, cid))
        if cid is not None:
            span = self._committed_steps.setdefault(cid, [step, step])
            span[1] = step
        self._stop_rule(evidence, committed, xy, getattr(agent, "controller", None))
        self._last = {"step": step, "obs": obs, "stop": action == Action.STOP, "committed": cid,
                      "cluster": committed if cid is not None else None, "xy": xy}

    def close(self) -> None:
        """Nothing to release (the record is built by :meth:`result`)."""

    # -- per step ----------------------------------------------------------------------------

    def _stop_rule(self, evidence: Any, committed: Any, xy: np.ndarray, controller: Any) -> None:
        """The two tests of the stop rule for the committed cluster: its distance (within stop_distance, or
        within reach_stop_m where the path to it ended), and its window of confident frames."""
        cfg = getattr(evidence, "cfg", None)
        if self._stop_cfg is None and cfg is not None and hasattr(cfg, "stop_distance"):
            self._stop_cfg = (float(cfg.stop_distance), int(getattr(cfg, "stop_hits", 1)))
            self._reach_stop_m = float(getattr(cfg, "reach_stop_m", 0.0) or 0.0)
        dist = getattr(committed, "distance_xy", None)
        if dist is None or self._stop_cfg is None:
            self.cluster_m.append(math.nan)
            self.near.append(False)
            self.confident.append(False)
            return
        d = float(dist(xy))
        arrived = bool(getattr(controller, "arrived", False))
        self.cluster_m.append(d)
        self.near.append(d <= self._stop_cfg[0] or (self._reach_stop_m > 0 and arrived and d <= self._reach_stop_m))
        self.confident.append(sum(getattr(committed, "history", ()) or ()) >= self._stop_cfg[1])

    def _distance(self, xy: np.ndarray) -> float:
        """Geodesic metres to the nearest goal view point where the world gives it, else straight-line."""
        if self._geodesic is not None:
            try:
                return float(self._geodesic(xy))
            except Exception:  # a world that cannot answer here: fall back to the view points
                self._geodesic = None
        if len(self.view_points_xy):
            return float(np.min(np.linalg.norm(self.view_points_xy - xy[:2], axis=1)))
        return math.nan

    def _goal_pixels(self, truth: Any) -> int:
        self.has_truth = True
        if self._goal_ids is None:
            self._categories = {int(k): str(v) for k, v in truth.categories.items()}
            listed = (getattr(truth, "extra", None) or {}).get("goal_instance_ids")
            key = _norm(self.goal)
            ids = listed if listed else [i for i, c in self._categories.items() if _norm(c) == key]
            self._goal_ids = np.asarray(sorted(int(i) for i in ids), dtype=np.int64)
            # the last entry (False) stands for every id above the goals' and every one below zero
            self._goal_lut = np.zeros(int(self._goal_ids.max(initial=-1)) + 2, bool)
            self._goal_lut[self._goal_ids[self._goal_ids >= 0]] = True
        if not len(self._goal_ids):
            return 0
        sub = truth.instance_ids[::_TRUTH_STRIDE, ::_TRUTH_STRIDE]
        # a table lookup, not np.isin (which sorts the frame every step)
        return int(np.count_nonzero(self._goal_lut[np.clip(sub, -1, len(self._goal_lut) - 1)])) * _TRUTH_STRIDE * _TRUTH_STRIDE

    def _vote(self, truth: Any, detections: list, assignments: list) -> None:
        """Each detection that joined a cluster votes, per pixel under its mask, for the instance there."""
        ids = truth.instance_ids[::_TRUTH_STRIDE, ::_TRUTH_STRIDE]
        for det, cid in zip(detections, assignments):
            if cid is None:
                continue
            mask = np.asarray(det.mask)[::_TRUTH_STRIDE, ::_TRUTH_STRIDE]
            if mask.shape != ids.shape:
                continue
            under = ids[mask]
            if not under.size:
                continue
            inst, n = np.unique(under, return_counts=True)
            box = self.votes.setdefault(int(cid), {})
            for i, k in zip(inst.tolist(), n.tolist()):
                box[int(i)] = box.get(int(i), 0) + int(k)

    # -- the record --------------------------------------------------------------------------

    def truth_of(self, cid: int) -> dict[str, Any]:
        """What a cluster sits on, from the pixels under its detections' masks (background left out):
        the majority instance, its category and share, the share on goal instances (``goal_share``) and
        ``on_goal`` (the majority instance is a goal, or at least half the pixels are)."""
        box = {i: n for i, n in self.votes.get(cid, {}).items() if i > 0}
        if not box:
            return {"instance": None, "category": None, "share": None, "goal_share": None, "on_goal": None}
        inst = max(sorted(box), key=box.get)
        goal_ids = set(self._goal_ids.tolist()) if self._goal_ids is not None else set()
        total = sum(box.values())
        goal_share = sum(n for i, n in box.items() if i in goal_ids) / total
        return {"instance": inst, "category": self._categories.get(inst), "share": _r(box[inst] / total, 2),
                "goal_share": _r(goal_share, 2), "on_goal": inst in goal_ids or goal_share >= GOAL_SHARE}

    def _cluster_record(self, cid: int) -> dict[str, Any]:
        c = self._clusters.get(cid)
        hist = self.beliefs.get(cid, [])
        beliefs = np.array([b for _, b in hist]) if hist else np.zeros(0)
        peak = int(np.argmax(beliefs)) if len(beliefs) else None
        span = self._committed_steps.get(cid)
        rec = {
            "id": cid, **self.truth_of(cid),
            "label": getattr(c, "best_label", None),
            "belief_final": _r(beliefs[-1]) if len(beliefs) else None,
            "belief_max": _r(beliefs[peak]) if peak is not None else None,
            "belief_max_step": hist[peak][0] if peak is not None else None,
            "first_step": hist[0][0] if hist else None,
            "committed_steps": list(span) if span else None,
            "belief_history": _subsample(hist, peak),
            "evidence": {k: int(getattr(c, k, 0)) for k in ("n_obs", "n_goal", "n_confuser", "n_miss")} if c is not None else None,
        }
        return rec

    def result(self) -> dict[str, Any]:
        """The ``diagnostics`` record of the episode (plain data, deterministic)."""
        n = len(self.distance_m)
        d = np.asarray(self.distance_m, float)
        px = np.asarray(self.goal_px, np.int64)
        idx = sorted(set(range(0, n, SERIES_STRIDE_STEPS)) | ({n - 1} if n else set()))
        windows = [int((px[i:i + SERIES_STRIDE_STEPS] > 0).sum()) for i in range(0, n, SERIES_STRIDE_STEPS)]
        near = np.isfinite(d) & (d <= NEAR_GOAL_M)
        tail = 0  # the final run of steps within NEAR_GOAL_M
        while tail < n and near[n - 1 - tail]:
            tail += 1
        ever = [cid for _, cid in self.commitments if cid is not None]
        last_committed = ever[-1] if ever else None
        goal_clusters = [cid for cid in self.beliefs if (self.truth_of(cid)["goal_share"] or 0.0) >= MIXED_SHARE]
        goal_clusters.sort(key=lambda cid: (-max(b for _, b in self.beliefs[cid]), cid))
        return {
            "version": VERSION,
            "truth": self.has_truth,
            "goal_instances": self._goal_ids.tolist() if self._goal_ids is not None else None,
            "distance_kind": "geodesic" if self._geodesic is not None else ("straight" if len(self.view_points_xy) else None),
            "distance_m": {"stride": SERIES_STRIDE_STEPS, "steps": idx, "values": [_r(d[i], 2) for i in idx]},
            "goal_in_view": {"window": SERIES_STRIDE_STEPS, "frames": windows, "frames_total": int((px > 0).sum()),
                             "first_step": int(np.argmax(px > 0)) if (px > 0).any() else None,
                             "max_px": int(px.max()) if n else 0},
            "near_goal": {
                "radius_m": NEAR_GOAL_M, "steps": int(near.sum()),
                "first_step": int(np.argmax(near)) if near.any() else None,
                "final_run_steps": tail,
                "final_run_goal_in_view": int((px[n - tail:] > 0).sum()) if tail else 0,
                "final_run_min_m": _r(d[n - tail:].min(), 3) if tail else None,
            },
            "clusters_total": len(self.beliefs),
            "commitments": [[s, c] for s, c in self.commitments[:MAX_COMMITMENTS]],
            "committed": self._cluster_record(last_committed) if last_committed is not None else None,
            "committed_at_end": self._last["committed"] if self._last else None,
            "goal_clusters": [self._cluster_record(cid) for cid in goal_clusters[:MAX_GOAL_CLUSTERS]],
            "goal_clusters_total": len(goal_clusters),
            "stop_rule": self._stop_rule_record(n - tail),
            "final": self._final_view(),
        }

    def _stop_rule_record(self, run_start: int) -> dict[str, Any] | None:
        """Which test of the stop rule held while committed, over the episode and over the final run near the goal."""
        if self._stop_cfg is None:
            return None
        stop_m, hits = self._stop_cfg
        dc = np.asarray(self.cluster_m, float)
        conf = np.asarray(self.confident, bool)
        committed = np.isfinite(dc)
        near = committed & np.asarray(self.near, bool)

        def counts(sl: slice) -> dict[str, Any]:
            c, nr, cf = committed[sl], near[sl], conf[sl]
            return {"committed": int(c.sum()), "near_and_confident": int((nr & cf).sum()),
                    "confident_but_far": int((c & cf & ~nr).sum()), "near_not_confident": int((nr & ~cf).sum()),
                    "min_cluster_m": _r(dc[sl][c].min()) if c.any() else None}

        return {"stop_distance_m": stop_m, "reach_stop_m": self._reach_stop_m, "stop_hits": hits,
                "episode": counts(slice(0, len(dc))),
                "final_run": counts(slice(run_start, len(dc))) if run_start < len(dc) else None,
                "final_cluster_m": _r(dc[-1]) if len(dc) and math.isfinite(dc[-1]) else None}

    def _final_view(self) -> dict[str, Any] | None:
        """Where the episode ended: pose, the nearest view point and goal, what the last frame showed."""
        if self._last is None:
            return None
        obs = self._last["obs"]
        xy = np.asarray(obs.position_xy, float)
        yaw = float(obs.yaw_rad)
        out: dict[str, Any] = {"step": self._last["step"], "stopped": bool(self._last["stop"]),
                               "xy": [_r(v) for v in xy], "yaw_deg": _r(math.degrees(yaw), 1)}
        if len(self.view_points_xy):
            dv = np.linalg.norm(self.view_points_xy - xy, axis=1)
            k = int(np.argmin(dv))
            out["view_point_xy"] = [_r(v) for v in self.view_points_xy[k]]
            out["view_point_m"] = _r(dv[k])
        if len(self.goal_centres):
            dg = np.linalg.norm(self.goal_centres - xy, axis=1)
            k = int(np.argmin(dg))
            to = self.goal_centres[k] - xy
            bearing = math.remainder(math.atan2(to[1], to[0]) - yaw, 2 * math.pi)
            hfov = math.radians(obs.camera.hfov_deg) if hasattr(obs.camera, "hfov_deg") else math.nan
            out.update(goal_centre_m=_r(dg[k]), goal_bearing_deg=_r(math.degrees(bearing), 1),
                       facing_goal=bool(abs(bearing) <= hfov / 2) if math.isfinite(hfov) else None)
        out["goal_px"] = self.goal_px[-1] if self.goal_px else 0
        truth = getattr(obs, "truth", None)
        out["nearest_in_view"], out["cluster_point"], out["goal_seen_m"] = None, None, None
        if truth is not None:
            pts_xy, inst = _frame_instances(obs, truth)
            out["nearest_in_view"] = _nearest_in_view(pts_xy, inst, xy, self._categories)
            goal_ids = set(self._goal_ids.tolist()) if self._goal_ids is not None else set()
            on_goal_px = np.isin(inst, list(goal_ids)) if goal_ids else np.zeros(len(inst), bool)
            out["goal_seen_m"] = _r(np.linalg.norm(pts_xy[on_goal_px] - xy, axis=1).min()) if on_goal_px.any() else None
            cp_rec = _nearest_cluster_point(self._last["cluster"], self._last["xy"], self._stop_cfg)
            if cp_rec is not None:
                cp = np.asarray(cp_rec["xy"], float)
                out["cluster_point"] = {**cp_rec, "xy": [_r(v) for v in cp], "agent_m": _r(np.linalg.norm(cp - xy))}
                if len(inst):
                    dcp = np.linalg.norm(pts_xy - cp, axis=1)
                    j = int(np.argmin(dcp))
                    out["cluster_point"].update(instance=int(inst[j]), category=self._categories.get(int(inst[j])),
                                                on_goal=int(inst[j]) in goal_ids, instance_m=_r(dcp[j]))
        return out


def _nearest_cluster_point(cluster: Any, xy: np.ndarray, stop_cfg: tuple[float, int] | None) -> dict[str, Any] | None:
    """The cluster's point nearest to ``xy`` top-down (what the stop distance is measured to): its xy, its height
    ``z_m`` (a point near 0 lies on the floor) and how many of the cluster's points lie within the stop distance."""
    pts = getattr(cluster, "approach_points_w", None)  # the points the stop distance is measured to
    if pts is None:
        pts = getattr(cluster, "points_w", None)
    if pts is None or not len(pts):
        return None
    pts = np.asarray(pts, float)
    d = np.linalg.norm(pts[:, :2] - xy[:2], axis=1)
    i = int(np.argmin(d))
    within = int((d <= stop_cfg[0]).sum()) if stop_cfg is not None else None
    return {"xy": pts[i, :2].copy(), "z_m": _r(pts[i, 2]) if pts.shape[1] > 2 else None,
            "points_within_stop": within, "points": int(len(pts))}


def _frame_instances(obs: Any, truth: Any) -> tuple[np.ndarray, np.ndarray]:
    """((N, 2) top-down world points, (N,) instance ids) of the frame's object pixels (every 4th, valid depth)."""
    s = _TRUTH_STRIDE
    ids = truth.instance_ids[::s, ::s]
    z = np.asarray(obs.depth_m)[::s, ::s].astype(np.float64)
    rows, cols = np.nonzero((ids > 0) & (z > 0))
    if not len(rows):
        return np.zeros((0, 2)), np.zeros(0, np.int64)
    cam = obs.camera
    zz = z[rows, cols]
    pts_c = np.stack([(cols * s - cam.cx) * zz / cam.fx, (rows * s - cam.cy) * zz / cam.fy, zz], axis=1)
    pose = obs.pose_world_from_cam
    pts = pts_c @ pose[:3, :3].T + pose[:3, 3]
    return pts[:, :2], ids[rows, cols].astype(np.int64)


def _nearest_in_view(pts_xy: np.ndarray, inst: np.ndarray, xy: np.ndarray, categories: dict[int, str],
                     k: int = 3) -> list[dict[str, Any]]:
    """The ``k`` instances of the frame nearest to ``xy`` (top-down metres to their nearest seen point)."""
    if not len(inst):
        return []
    dist = np.linalg.norm(pts_xy - xy[:2], axis=1)
    order = np.lexsort((dist, inst))  # per instance, its nearest point first
    first = np.ones(len(order), bool)
    first[1:] = inst[order][1:] != inst[order][:-1]
    near_inst, near_d = inst[order][first], dist[order][first]
    best = np.argsort(near_d, kind="stable")[:k]
    return [{"instance": int(near_inst[i]), "category": categories.get(int(near_inst[i])), "distance_m": _r(near_d[i])}
            for i in best]


def _subsample(hist: list[tuple[int, float]], peak: int | None) -> list[list[float]]:
    """At most MAX_BELIEF_POINTS of ``hist``, evenly spread, the first, the peak and the last kept."""
    if len(hist) <= MAX_BELIEF_POINTS:
        keep = range(len(hist))
    else:
        keep = set(np.linspace(0, len(hist) - 1, MAX_BELIEF_POINTS - 1).round().astype(int).tolist())
        keep = sorted(keep | ({peak} if peak is not None else set()))
    return [[int(hist[i][0]), _r(hist[i][1])] for i in keep]


def _call(world: Any, name: str, empty_shape: tuple[int, int]) -> np.ndarray:
    """``world.name()`` as a float array, empty when the world has no such method (a robot) or it fails."""
    fn = getattr(world, name, None)
    if fn is None:
        return np.zeros(empty_shape)
    try:
        arr = np.asarray(fn(), float)
    except Exception:  # a world that cannot say: no ground truth for this field
        return np.zeros(empty_shape)
    if not arr.size:
        return np.zeros(empty_shape)
    return arr.reshape(len(arr), -1) if arr.ndim != 1 else arr.reshape(1, -1)
